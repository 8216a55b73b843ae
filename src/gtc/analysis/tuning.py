"""The paper's Sec. 3.2 as numbers: effective gains, contact stiffness and its
design, certificates, convergence rates, static deflection.

    gtc.tuning.effective_gains(robot, ctrl, q, qd)       Table 1: (P, D) at a state
    gtc.tuning.contact_stiffness(K, H, Omega)            K_eff = K + H Omega         (13)-(14)
    gtc.tuning.design_stiffness(K_eff, H, Omega)         K = K_eff - H Omega          (22), checked
    gtc.tuning.inertia_stiffness(robot, alpha, K, q)     alpha^2 M(q) + K             (Remark 3)
    gtc.tuning.shift_stiffness(K, Omega, Omega_new)      keep Gamma = K Omega          (Sec. 3.2)
    gtc.tuning.inertia_scaled(alpha)                     Omega = alpha, H = alpha M: decay 2 alpha (27)-(32)
    gtc.tuning.convergence_rate(robot, K, Omega, H)      c with V(t) <= V(0) e^{-c t}  (17)-(21)
    gtc.tuning.static_deflection(K, H, Omega, tau_ext)   K_eff^-1 tau_ext             (Exp. 2)
    gtc.tuning.sampled_data_margin(robot, H, Omega, dt, K=K)  the 1 kHz loop per joint: ratio < 2, radius < 1
    gtc.tuning.sampled_data_margin(..., plant="elastic", elastic=gtc.ElasticJoints.lwr4plus())
                                                         the same on elastic joints behind a torque loop
    gtc.tuning.SAMPLED_DATA_WORK_LIMIT                   the most work a check may take (its cost grows
                                                         with delay_ticks and samples): refused above it

The sampled-data check is computed in gtc.simulation.sampled_data (simulate's pre-run
check uses it from there, without climbing to this layer); its names are re-exported here.

Gains are given as for the controllers: K and Omega diagonals (scalar or
(nv,)), H a diagonal, a full matrix, or gtc.InertiaScaled. Matrices are
(nv, nv) numpy arrays, units Nm/rad (stiffness), Nms/rad (damping).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import _checks
from ..control.joint import GTC, InertiaScaled, _diagonal
from ..models.robot import Robot
# the sampled-data check lives one layer down, where simulate's pre-run check uses it too;
# its names are gtc.tuning's as before
from ..simulation.sampled_data import (SAMPLED_DATA_WORK_LIMIT, ElasticJointLoop, ElasticSampledDataCheck,  # noqa: F401
                                       SampledDataCheck, _elastic_work, _expm, _finite_diagonal, _H_matrix, _largest,
                                       _overflow, _refuse_work, _rigid_work, _seed, _zoh_radii, _zoh_radius,
                                       elastic_joint_loop, elastic_sampled_data_margin, sampled_data_margin)


def _size(**gains) -> int:
    """The number of joints a set of named gains (scalars, (n,), (n, n)) describes;
    ValueError naming them when their sizes disagree."""
    sizes = {}
    for name, g in gains.items():
        if isinstance(g, InertiaScaled):
            continue
        a = _checks.real_array(name, g, "a scalar, (nv,) or (nv, nv) of numbers")
        if a.ndim > 0:
            sizes[name] = a.shape
    if len({shape[0] for shape in sizes.values()}) > 1:
        given = ", ".join(f"{name} {shape}" for name, shape in sizes.items())
        raise ValueError(f"{', '.join(sizes)}: expected scalars or arrays of one size (nv,), got {given}")
    return next(iter(sizes.values()))[0] if sizes else 1




def _gains_of(ctrl_or_gains, n):
    if isinstance(ctrl_or_gains, GTC):
        return ctrl_or_gains.K, ctrl_or_gains.Omega, ctrl_or_gains.H
    K, Omega, H = ctrl_or_gains
    return _diagonal("K", K, n), _diagonal("Omega", Omega, n), H


@dataclass(frozen=True)
class EffectiveGains:
    """Table 1 at a state: tau = (+ part) + P q_err + D qd_err."""

    P: np.ndarray  # effective P-gain (negative definite for a restoring law) [Nm/rad]
    D: np.ndarray  # effective D-gain [Nms/rad]
    law: str  # "pd_plus", "slotine_li" or "gtc"


def effective_gains(robot: Robot, ctrl, q, qd, *, t: Optional[float] = None) -> EffectiveGains:
    """The effective P- and D-gain matrices of Table 1 at (q, qd):
    PD+: P = -K, D = -D; SLC (K = 0) and GTC: P = -C(q, qd) Omega - H Omega - K,
    D = -M(q) Omega - H. ctrl: a gtc controller or a tuple (K, Omega, H)."""
    n = robot.nv
    K, Omega, H = _gains_of(ctrl, n)
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    beta = 0.0
    if isinstance(H, InertiaScaled) and callable(H.beta):
        if t is None:
            raise ValueError("t: required when beta is a function of time")
        beta = float(H.beta(t))
    Hm = _H_matrix(robot, H, q, beta)
    if np.all(Omega == 0):
        return EffectiveGains(-np.diag(K), -Hm, "pd_plus")
    M, C = robot.mass_matrix(q), robot.coriolis_matrix(q, qd)
    Om = np.diag(Omega)
    law = "slotine_li" if np.all(K == 0) else "gtc"
    return EffectiveGains(-C @ Om - Hm @ Om - np.diag(K), -M @ Om - Hm, law)


def contact_stiffness(K, H, Omega) -> np.ndarray:
    """K_eff = K + H Omega, the static contact stiffness of (13)-(14) [Nm/rad], (nv, nv).
    H constant (diagonal or full); for H = alpha M use inertia_stiffness."""
    if isinstance(H, InertiaScaled):
        raise ValueError("H: an inertia-scaled H gives a configuration-dependent stiffness: use inertia_stiffness(robot, alpha, K, q)")
    return _contact_stiffness(K, H, Omega, _size(K=K, H=H, Omega=Omega))


def _contact_stiffness(K, H, Omega, n: int) -> np.ndarray:
    """K + H Omega for n joints, each gain checked (finite) and the sum (no overflow)."""
    Hm = _checks.finite("H", _checks.real_array("H", H, "a scalar, (nv,) or (nv, nv) of numbers"))
    if Hm.ndim == 2 and Hm.shape != (n, n):
        raise ValueError(f"H: expected shape ({n}, {n}), got {Hm.shape}")
    Hm = np.diag(_diagonal("H", Hm, n)) if Hm.ndim < 2 else Hm
    Kd, Om = _finite_diagonal("K", K, n), _finite_diagonal("Omega", Omega, n)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused just below
        Ke = np.diag(Kd) + Hm @ np.diag(Om)
    return _overflow("K + H Omega", Ke, K=Kd, H=Hm, Omega=Om)


@dataclass(frozen=True)
class StiffnessDesign:
    K: np.ndarray  # (nv,) the stiffness gain to set [Nm/rad]
    gamma: np.ndarray  # (nv,) K / (H Omega)
    certificate: str  # "proposition_1", "sliding_variable" or "gamma"


def design_stiffness(K_eff, H, Omega) -> StiffnessDesign:
    """K = K_eff - H Omega (eq. 22) for a desired diagonal contact stiffness K_eff,
    with its certificate: K > 0 (Prop. 1), K = 0 (Slotine-Li), or gamma = K / (H Omega)
    > -1 (eq. 26, H constant and diagonal), i.e. K_eff > 0. Refuses K_eff <= 0."""
    if isinstance(H, InertiaScaled) or np.ndim(H) == 2:
        raise ValueError("H: the design of eq. (22) needs a constant diagonal H (scalar or (nv,))")
    n = _size(K_eff=K_eff, H=H, Omega=Omega)
    h = _finite_diagonal("H", H, n)
    Om = _finite_diagonal("Omega", Omega, n)
    Ke = _finite_diagonal("K_eff", K_eff, n)
    for name, v in (("H", h), ("Omega", Om)):
        bad = np.flatnonzero(~(v > 0))
        if bad.size:
            raise ValueError(f"{name}[{bad[0]}]: expected > 0, got {v[bad[0]]}")
    bad = np.flatnonzero(~(Ke > 0))
    if bad.size:
        i = bad[0]
        raise ValueError(
            f"K_eff[{i}]: expected > 0 (the limit of eq. 26: gamma > -1 means K_eff = K + H Omega > 0), got {Ke[i]}"
        )
    K = _overflow("K = K_eff - H Omega", Ke - h * Om, K_eff=Ke, H=h, Omega=Om)
    gamma = _overflow("gamma = K / (H Omega)", K / (h * Om), K_eff=Ke, H=h, Omega=Om)
    cert = "proposition_1" if np.all(K > 0) else ("sliding_variable" if np.all(K >= 0) else "gamma")
    return StiffnessDesign(K, gamma, cert)


def inertia_stiffness(robot: Robot, alpha: float, K, q) -> np.ndarray:
    """alpha^2 M(q) + K: the contact stiffness for H = alpha M, Omega = alpha I at q (Remark 3)."""
    alpha = _checks.finite_number("alpha", alpha, minimum=0.0, strict=True, unit="[1/s]")
    Kd = _finite_diagonal("K", K, robot.nv)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused just below
        S = np.float64(alpha) ** 2 * robot.mass_matrix(q) + np.diag(Kd)
    return _overflow("alpha^2 M(q) + K", S, alpha=alpha, K=Kd)


def shift_stiffness(K, Omega, Omega_new):
    """Keep Gamma = K Omega constant (the rate of (19) stays) while moving to Omega_new:
    returns K_new = K Omega / Omega_new (Sec. 3.2)."""
    n = _size(K=K, Omega=Omega, Omega_new=Omega_new)
    K, Om, On = _finite_diagonal("K", K, n), _finite_diagonal("Omega", Omega, n), _finite_diagonal("Omega_new", Omega_new, n)
    bad = np.flatnonzero(~(On > 0))
    if bad.size:
        raise ValueError(f"Omega_new[{bad[0]}]: expected > 0, got {On[bad[0]]}")
    return _overflow("K Omega / Omega_new", K * Om / On, K=K, Omega=Om, Omega_new=On)


@dataclass(frozen=True)
class InertiaScaledGains:
    alpha: float
    Omega: float  # = alpha [1/s]
    H: InertiaScaled  # = alpha M(q)
    decay_rate: float  # 2 alpha [1/s]: V(t) = V(0) exp(-2 alpha t) (30), an upper bound with beta >= 0 (Remark 5)


def inertia_scaled(alpha: float, beta=0.0) -> InertiaScaledGains:
    """The choice H = alpha M(q), Omega = alpha I (27)-(28): V_GTC decays exactly as
    exp(-2 alpha t) for any K (29)-(30); with beta(t) >= 0 added (Remark 5) the same
    exponential is an upper bound."""
    if not (np.isfinite(alpha) and alpha > 0):
        raise ValueError(f"alpha: expected a finite value > 0 [1/s], got {alpha}")
    return InertiaScaledGains(float(alpha), float(alpha), InertiaScaled(float(alpha), beta), 2.0 * float(alpha))


def static_deflection(K, H, Omega, tau_ext) -> np.ndarray:
    """q_comp = K_eff^-1 tau_ext [rad]: the static deflection under a constant
    external torque (Exp. 2's prediction)."""
    tau = _checks.real_array("tau_ext", tau_ext, "an array of numbers [Nm]")
    if tau.ndim != 1:
        raise ValueError(f"tau_ext: expected shape (nv,), got {tau.shape}")
    if isinstance(H, InertiaScaled):
        raise ValueError("H: an inertia-scaled H gives a configuration-dependent stiffness: no constant K_eff")
    n = _size(K=K, H=H, Omega=Omega, tau_ext=tau)  # one size for all, or an error naming them
    Ke = _contact_stiffness(K, H, Omega, n)
    _checks.finite("tau_ext", tau)
    # a static equilibrium needs K_eff positive definite (gamma > -1, eq. 26)
    scale = float(np.max(np.abs(Ke)))  # eigenvalues of K_eff / scale: no overflow inside eigvalsh
    lam = np.linalg.eigvalsh((Ke / scale + Ke.T / scale) / 2)[0] * scale if scale > 0 else 0.0
    if not lam > 0:
        raise ValueError(f"K, H, Omega: expected K_eff = K + H Omega positive definite for a static deflection, "
                         f"got lambda_min = {lam:.4g} Nm/rad")
    return _overflow("K_eff^-1 tau_ext", np.linalg.solve(Ke, tau), tau_ext=tau, K=K, H=H, Omega=Omega)


@dataclass(frozen=True)
class EigenBound:
    value: float
    q: np.ndarray  # the configuration that attains it (estimate)


@dataclass(frozen=True)
class ConvergenceCertificate:
    """V_GTC(t) <= V(0) exp(-rate t) from (17)-(21), with the inf/sup it used."""

    rate: float  # c [1/s]
    rate_s: float  # 2 inf lambda_min(H) / sup lambda_max(M)
    rate_q: float  # 2 lambda_min(K Omega) / lambda_max(K)
    M_min: EigenBound  # inf over the box of lambda_min(M(q))
    M_max: EigenBound  # sup over the box of lambda_max(M(q))
    H_min: float  # inf lambda_min(H(q))
    method: str = "estimated by sampling the joint-limit box plus local refinement (pattern search); not a proof"
    samples: int = 0


def _eig_extreme(robot, fn, lo, hi, samples, rng, sign):
    """Estimate max (sign=+1) or min (sign=-1) of fn(q) over the box [lo, hi]."""
    best_q, best = None, -math.inf
    for _ in range(samples):
        q = rng.uniform(lo, hi)
        v = sign * fn(q)
        if v > best:
            best, best_q = v, q
    # pattern search around the best sample
    step = 0.25 * (hi - lo)
    q = best_q.copy()
    while np.max(step) > 1e-4:
        improved = False
        for j in range(q.size):
            for d in (+1, -1):
                c = q.copy()
                c[j] = np.clip(c[j] + d * step[j], lo[j], hi[j])
                v = sign * fn(c)
                if v > best + 1e-15:
                    best, q, improved = v, c, True
        if not improved:
            step = step / 2
    return EigenBound(sign * best, q)


CONVERGENCE_SAMPLES_LIMIT = 100_000  # the most configurations convergence_rate samples (a few seconds)


def convergence_rate(robot: Robot, K, Omega, H, *, samples: int = 200, seed: int = 0) -> ConvergenceCertificate:
    """A guaranteed exponential rate c with V_GTC(t) <= V(0) exp(-c t) (eqs. 17-21):
    V <= 1/2 sup lambda_max(M) |s|^2 + 1/2 lambda_max(K) |q_err|^2 and
    V_dot <= -inf lambda_min(H) |s|^2 - lambda_min(K Omega) |q_err|^2 give
    c = min(2 inf lambda_min(H) / sup lambda_max(M), 2 lambda_min(K Omega) / lambda_max(K)).
    Needs K > 0 (Prop. 1) and M(q) positive definite: refuses (ValueError) when
    the estimated inf lambda_min(M) is <= 0 (a model that is not physical) or
    the rate would not be positive. The inf/sup over the joint-limit box
    (continuous joints: [-pi, pi]) are estimated by sampling plus local refinement."""
    n = robot.nv
    # two eigenvalue problems per sample (about 30 us): the samples are bounded
    samples = _checks.whole("samples", samples, 1, maximum=CONVERGENCE_SAMPLES_LIMIT)
    _seed(seed)
    Kd, Om = _finite_diagonal("K", K, n), _finite_diagonal("Omega", Omega, n)
    bad = np.flatnonzero(~(Kd > 0))
    if bad.size:
        raise ValueError(f"K[{bad[0]}]: expected > 0: the rate of (17)-(21) needs V_GTC positive definite (Prop. 1), got {Kd[bad[0]]}")
    bad = np.flatnonzero(~(Om > 0))
    if bad.size:
        raise ValueError(f"Omega[{bad[0]}]: expected > 0, got {Om[bad[0]]}")
    lo = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    hi = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    rng = np.random.default_rng(seed)
    lam_min = lambda q: float(np.linalg.eigvalsh(robot.mass_matrix(q))[0])
    lam_max = lambda q: float(np.linalg.eigvalsh(robot.mass_matrix(q))[-1])
    m_min = _eig_extreme(robot, lam_min, lo, hi, samples, rng, -1)
    if not m_min.value > 0:
        raise ValueError(
            f"robot: inf lambda_min(M(q)) = {m_min.value:.4g} kg m^2 <= 0 (at q = {np.array2string(m_min.q, precision=3)}): "
            "M(q) is not positive definite, so V_GTC of (15) is no Lyapunov function and no rate of (17)-(21) holds "
            "(are the inertial parameters physical? see robot.physical_violations)"
        )
    m_max = _eig_extreme(robot, lam_max, lo, hi, samples, rng, +1)
    if isinstance(H, InertiaScaled):
        beta_min = 0.0 if callable(H.beta) or isinstance(H.beta, (tuple, list)) else float(H.beta)
        h_min = (H.alpha + beta_min) * m_min.value
    else:
        h_min = float(np.linalg.eigvalsh(_H_matrix(robot, H, np.zeros(n)))[0])
    rate_s = 2 * h_min / m_max.value
    rate_q = 2 * float(np.min((Kd / np.max(Kd)) * Om))  # = 2 min(K Omega) / max(K), without overflow
    if not rate_s > 0:
        raise ValueError(f"H: expected inf lambda_min(H(q)) > 0 for a decay rate of (17)-(21), got {h_min:.4g}")
    if not (np.isfinite(rate_s) and rate_q > 0):
        raise ValueError(f"K, Omega, H: the rates of (17)-(21) are not finite and positive (rate_s = {rate_s:.4g}, "
                         f"rate_q = {rate_q:.4g} 1/s): check their magnitudes")
    return ConvergenceCertificate(min(rate_s, rate_q), rate_s, rate_q, m_min, m_max, h_min, samples=samples)
