"""The sampled-data check of GTC gains: the 1 kHz loop per joint, on the rigid plant
(sampled_data_margin: ratio < 2, radius < 1) and on elastic joints behind a torque loop
(elastic_sampled_data_margin, elastic_joint_loop), with the bound on its work
(SAMPLED_DATA_WORK_LIMIT).

It lives in gtc.simulation so that both users reach it without climbing a layer:
simulate's pre-run check (gtc.simulation.precheck) calls it from the same layer, and
gtc.tuning (gtc.analysis.tuning, one layer up) re-exports it as part of the tuning
tools, where it is documented and used as gtc.tuning.sampled_data_margin.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import _checks
from ..control.joint import _damping, _diagonal
from ..models.robot import Robot
from .plant import VELOCITY_SENSORS, ElasticJoints


def _finite_diagonal(name: str, x, n: int) -> np.ndarray:
    return _checks.finite(name, _diagonal(name, x, n))


def _overflow(what: str, result: np.ndarray, **inputs) -> np.ndarray:
    """result itself when finite, else ValueError naming the inputs of the overflow."""
    if np.all(np.isfinite(result)):
        return result
    big = ", ".join(f"{name} up to {np.max(np.abs(np.asarray(v, dtype=float))):.3g}" for name, v in inputs.items())
    raise ValueError(f"{', '.join(inputs)}: {what} overflows (not finite) with {big}: check their magnitudes")


def _H_matrix(robot: Robot, H, q, beta: float = 0.0) -> np.ndarray:
    """H as an (nv, nv) matrix at configuration q."""
    n = robot.nv
    form, hd, hf, alpha, beta0, beta_fn = _damping("H", H, n)
    if form == 0:
        if np.any(hd <= 0) or not np.all(np.isfinite(hd)):
            i = int(np.flatnonzero(~(np.isfinite(hd) & (hd > 0)))[0])
            raise ValueError(f"H[{i}]: expected a finite value > 0 (H positive definite), got {hd[i]}")
        return np.diag(hd)
    if form == 1:
        return _checks.finite("H", hf)
    _checks.finite_number("alpha", alpha, minimum=0.0, strict=True, unit="[1/s]")
    b = beta if beta_fn is not None else _checks.finite_number("beta", beta0, minimum=0.0, unit="[1/s]")
    return (alpha + b) * robot.mass_matrix(q)


def _seed(seed) -> None:
    """ValueError naming seed unless it is a whole number >= 0 (numpy's generators' seeds)."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a whole number >= 0, got {_checks.show(seed)}")


@dataclass(frozen=True)
class SampledDataCheck:
    """Per joint, worst case over sampled configurations."""

    ratio: np.ndarray  # dt (H_ii + M_ii Omega_i) / M_ii: the velocity loop gain per tick (about 2 diverges)
    radius: np.ndarray  # spectral radius of the joint's zero-order-hold closed loop (>= 1 diverges)

    @property
    def stable(self) -> bool:
        return bool(np.all(self.radius < 1.0) and np.all(self.ratio < 2.0))


# a bound on the work of one sampled-data check, in floating-point operations (about
# 2 s on one core): a cost that grows with delay_ticks or samples is estimated before
# any of it is done, and a check above the bound is refused with the number it needs
SAMPLED_DATA_WORK_LIMIT = 3e9
_EIG_OPS = 10.0  # operations of an n x n nonsymmetric eigenvalue problem: about 10 n^3
_CONFIGURATION_OPS = 3e4  # one sampled configuration: M(q), H(q) and the bookkeeping


def _rigid_work(n: int, samples: int, delay: int) -> float:
    """Operations of sampled_data_margin on the rigid plant: per configuration, M(q)
    and one companion matrix of size delay + 2 per joint."""
    return samples * (n * _EIG_OPS * float(delay + 2) ** 3 + _CONFIGURATION_OPS)


def _elastic_work(n: int, configurations: int, delay: int, inner_steps: int) -> float:
    """Operations of elastic_sampled_data_margin: per configuration and joint, the lifted
    map of size 8 + 2 delay built column by column (each column inner_steps torque-loop
    steps) and its eigenvalues."""
    N = 8.0 + 2.0 * delay
    return configurations * n * (_EIG_OPS * N**3 + N * (_CONFIGURATION_OPS + 7.5e3 * inner_steps) + 1e5)


def _refuse_work(work: float, largest_delay: int, delay: int, what: str, base: str = "samples: use fewer samples") -> None:
    """ValueError naming delay_ticks when work exceeds SAMPLED_DATA_WORK_LIMIT; when even
    no delay is too much, naming what `base` says ("name: advice")."""
    if work <= SAMPLED_DATA_WORK_LIMIT:
        return
    limit = f"above the limit of {SAMPLED_DATA_WORK_LIMIT:.3g} (tuning.SAMPLED_DATA_WORK_LIMIT)"
    if largest_delay < 0:
        name, advice = base.split(": ", 1)
        raise ValueError(f"{name}: the sampled-data check of {what} needs about {work:.3g} operations"
                         f"{f' with {delay} ticks of delay' if delay else ''}, {limit}: {advice}")
    raise ValueError(f"delay_ticks: the sampled-data check of {what} with {delay} ticks of delay needs about {work:.3g} "
                     f"operations, {limit}: at most {largest_delay} ticks can be checked here")


def _largest(work, limit: float) -> int:
    """The largest delay d >= 0 with work(d) <= limit (work increasing in d), or -1."""
    if work(0) > limit:
        return -1
    lo, hi = 0, 1
    while work(hi) <= limit:
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if work(mid) <= limit else (lo, mid)
    return lo


def _zoh_radii(m, kp, kd, dt: float, delay: int) -> np.ndarray:
    """Spectral radius of m x'' = u, u_k = -kp x_{k-d} - kd v_{k-d}, u held over dt, for
    arrays m, kp, kd (one loop each).

    The lifted loop, (x, v) now and the last d samples, has the characteristic polynomial
    z^d q(z) with q(z) = z^d (z - 1)^2 + a (z - 1) + b, a = dt^2 kp / (2 m) + dt kd / m and
    b = dt^2 kp / m (x_{k+1} = Phi x_k - Gam [kp, kd] x_{k-d}: det(z^d (z I - Phi) + Gam k^T)
    by the rank-one determinant rule): its nonzero eigenvalues are the d + 2 roots of q,
    the eigenvalues of q's companion matrix (size d + 2 instead of 2 (d + 1))."""
    m, kp, kd = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (m, kp, kd)))
    shape = m.shape
    m, kp, kd = m.ravel(), kp.ravel(), kd.ravel()
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # an overflow gives no radius (inf)
        a = dt * dt * kp / (2 * m) + dt * kd / m
        b = dt * dt * kp / m
    N = delay + 2
    # q's coefficients, highest power first: z^(d+2) - 2 z^(d+1) + z^d + a z + (b - a)
    coef = np.zeros((m.size, N + 1))
    coef[:, 0], coef[:, 1], coef[:, 2] = 1.0, -2.0, 1.0
    coef[:, N - 1] += a
    coef[:, N] += b - a
    radius = np.full(m.size, math.inf)
    ok = np.all(np.isfinite(coef), axis=1)
    rows = np.flatnonzero(ok)
    # companion matrices in chunks of at most about 2^22 entries
    chunk = max(1, (1 << 22) // (N * N))
    for i in range(0, rows.size, chunk):
        r = rows[i:i + chunk]
        C = np.zeros((r.size, N, N))
        C[:, 0, :] = -coef[r, 1:]
        C[:, np.arange(1, N), np.arange(N - 1)] = 1.0
        radius[r] = np.max(np.abs(np.linalg.eigvals(C)), axis=1)
    return radius.reshape(shape)


def _zoh_radius(m: float, kp: float, kd: float, dt: float, delay: int) -> float:
    """Spectral radius of m x'' = u, u_k = -kp x_{k-d} - kd v_{k-d}, u held over dt (_zoh_radii)."""
    return float(_zoh_radii(m, kp, kd, dt, delay))


def sampled_data_margin(robot: Robot, H, Omega, dt: float, *, K=0.0, delay_ticks: int = 0, samples: Optional[int] = None,
                        seed: int = 0, warn: bool = True, plant: str = "rigid", elastic=None, **elastic_options):
    """The sampled-data check of the gains at control period dt, joint by joint
    (each joint as M_ii x'' = u with the effective gains of Table 1,
    kp = K_i + H_ii Omega_i and kd = H_ii + M_ii Omega_i, held over dt):

      ratio  = dt kd / M_ii: above about 2 the velocity feedback alone diverges;
      radius = spectral radius of [[1, dt], [0, 1]] - [dt^2 / 2, dt]^T [kp, kd] / M_ii,
               the exact discrete closed loop of that joint (must be < 1), with the
               measurement `delay_ticks` periods old if given.

    Worst case over sampled configurations. A warning is issued when a ratio
    reaches 1.5 or a radius 1 (the loop is at or past its limit). The work grows as
    samples * nv * (delay_ticks + 2)^3 (one companion matrix per joint and configuration):
    above SAMPLED_DATA_WORK_LIMIT operations the check is refused before it starts
    (ValueError naming delay_ticks, the operations needed and the largest delay that fits).

    plant="elastic" checks the gains on elastic joints behind a joint torque
    controller instead (elastic: a gtc.ElasticJoints; further keywords of
    elastic_sampled_data_margin: plant_robot, velocity, velocity_cutoff, q, ...)
    and returns an ElasticSampledDataCheck."""
    if plant not in ("rigid", "elastic"):
        raise ValueError(f"plant: expected 'rigid' or 'elastic', got {plant!r}")
    if plant == "elastic":
        if elastic is None:
            raise ValueError("elastic: required for plant='elastic' (e.g. gtc.ElasticJoints.lwr4plus())")
        return elastic_sampled_data_margin(robot, H, Omega, dt, elastic, K=K, delay_ticks=delay_ticks,
                                           samples=50 if samples is None else samples, seed=seed, warn=warn,
                                           **elastic_options)
    if elastic is not None or elastic_options:
        raise ValueError(f"elastic: applies to plant='elastic' only, got {sorted(['elastic'] * (elastic is not None) + list(elastic_options))}")
    samples = 200 if samples is None else _checks.whole("samples", samples, 1)
    n = robot.nv
    Om = _finite_diagonal("Omega", Omega, n)
    Kd = _finite_diagonal("K", K, n)
    dt = _checks.finite_number("dt", dt, minimum=0.0, strict=True, unit="[s]")
    delay_ticks = _checks.whole("delay_ticks", delay_ticks, 0)
    _seed(seed)
    # the work grows with samples and the delay: estimated and refused before any of it
    _refuse_work(_rigid_work(n, samples, delay_ticks), _largest(lambda d: _rigid_work(n, samples, d), SAMPLED_DATA_WORK_LIMIT),
                 delay_ticks, f"{samples} configurations of {n} joints")
    lo = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    hi = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    rng = np.random.default_rng(seed)
    ms, hs = np.zeros((samples, n)), np.zeros((samples, n))
    for i in range(samples):
        q = rng.uniform(lo, hi)
        ms[i] = np.diag(robot.mass_matrix(q))
        hs[i] = np.diag(_H_matrix(robot, H, q))
    h = hs[-1]
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused just below
        kp, kd = Kd + hs * Om, hs + ms * Om
        ratio = np.max(dt * kd / ms, axis=0)
    radius = np.max(_zoh_radii(ms, kp, kd, dt, delay_ticks), axis=0)
    _overflow("the loop gains dt (H + M Omega) / M and the spectral radius", np.concatenate([ratio, radius]), H=h, Omega=Om, K=Kd, dt=dt)
    check = SampledDataCheck(ratio, radius)
    if warn and (np.any(ratio >= 1.5) or np.any(radius >= 1.0)):
        j = int(np.argmax(np.maximum(ratio / 2.0, radius)))
        warnings.warn(
            f"sampled-data limit: on joint {robot.joint_names[j]} dt (H + M Omega) / M reaches {ratio[j]:.2f} (about 2 diverges) "
            f"and the zero-order-hold loop's spectral radius {radius[j]:.3f} (1 diverges) at dt = {dt} s: "
            "lower the gains there, or add the rotor inertia (armature) to the model",
            stacklevel=2,
        )
    return check


# the elastic plant -------------------------------------------------------------


def _expm(A: np.ndarray) -> np.ndarray:
    """exp(A) by scaling and squaring of the Taylor series (small matrices)."""
    norm = float(np.max(np.sum(np.abs(A), axis=1)))
    s = max(0, int(math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0)
    X = A / 2.0**s
    E, term = np.eye(A.shape[0]), np.eye(A.shape[0])
    for k in range(1, 14):
        term = term @ X / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


@dataclass(frozen=True)
class ElasticJointLoop:
    """The linearized elastic joint i under the GTC at dt and its torque loop at
    the inner rate, as one linear map z[k+1] = A z[k] over a control period."""

    A: np.ndarray  # the lifted map
    radius: float  # spectral radius of A (>= 1: the loop does not decay)
    rate: float  # ln(radius) / dt [1/s]: > 0 growth, < 0 decay of the slowest mode
    frequency: float  # [Hz] of the dominant eigenvalue, angle / (2 pi dt) (0 to the outer Nyquist)


def elastic_joint_loop(m: float, m_model: float, kp: float, H: float, Omega: float, dt: float, *, K_J: float, B: float,
                       D_J: float = 0.0, B_theta: Optional[float] = None, D: float = 0.0, inner_steps: int = 3,
                       motor_viscous: float = 0.0, link_viscous: float = 0.0, position_sensor: str = "motor",
                       torque_derivative: str = "filtered_difference", torque_derivative_cutoff: float = 500.0,
                       velocity: str = "true", velocity_cutoff: float = 100.0, delay_ticks: int = 0) -> ElasticJointLoop:
    """One joint of the elastic loop, linearized about the trajectory (errors):

      m q'' = tau_J - link_viscous q',   B theta'' = tau_m - tau_J - motor_viscous theta',
      tau_J = K_J (theta - q) + D_J (theta' - q');
      torque loop, every dt / inner_steps, held: tau_m = r (u - D / K_J tau_J_dot~) + (1 - r) tau_J,
        r = B / B_theta, tau_J_dot~ the low-pass filtered difference of the samples (or K_J (theta' - q'));
      GTC, every dt, held: u = -kp y_q - (H + m_model Omega) y_qd (Table 1 with the
        controller's inertia m_model), y measured delay_ticks periods earlier:
        y_q = theta - tau_J / K_J ("motor") or q ("link"), y_qd = q' ("true") or the
        first-order filtered difference of y_q ("filtered_difference").

    The multirate loop is lifted to the control period: each inner period maps
    the plant state exactly (zero-order hold, matrix exponential), and A is built
    column by column from the update applied to unit states. The state is
    z = (q, q', theta, theta', the last torque sample, tau_J_dot~, the last y_q,
    the velocity filter, then y_{k-1}, ..., y_{k-d} as (y_q, y_qd) pairs), all
    deviations from the trajectory; z[k] is the state at control tick k, before
    its measurement (the gtc::ElasticPlant's order)."""
    Bt = B if B_theta is None else B_theta
    r = B / Bt
    hi = dt / inner_steps
    kd = H + m_model * Omega
    # continuous plant x = (q, q', theta, theta'), input tau_m
    Ac = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-K_J / m, -(D_J + link_viscous) / m, K_J / m, D_J / m],
        [0.0, 0.0, 0.0, 1.0],
        [K_J / B, D_J / B, -K_J / B, -(D_J + motor_viscous) / B],
    ])
    bc = np.array([0.0, 0.0, 0.0, 1.0 / B])
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4] = Ac * hi, bc * hi
    E = _expm(aug)
    Phi, Gam = E[:4, :4], E[:4, 4]
    c_tau = np.array([-K_J, -D_J, K_J, D_J])  # tau_J = c_tau . x
    a_tau = hi * 2 * math.pi * torque_derivative_cutoff / (1 + hi * 2 * math.pi * torque_derivative_cutoff)
    a_vel = dt * 2 * math.pi * velocity_cutoff / (1 + dt * 2 * math.pi * velocity_cutoff)
    d = int(delay_ticks)
    # z = (x[4], tau_prev, tau_dot, y_q_prev, v_filter, y_{k-1} (q, qd), ..., y_{k-d})
    N = 8 + 2 * d

    def period(z):
        x, tau_prev, tau_dot, yq_prev, vf = z[:4], z[4], z[5], z[6], z[7]
        delay = z[8:].reshape(d, 2) if d else np.zeros((0, 2))
        # the outer measurement now
        tau_now = c_tau @ x
        yq = x[2] - tau_now / K_J if position_sensor == "motor" else x[0]
        if velocity == "filtered_difference":
            vf = vf + a_vel * ((yq - yq_prev) / dt - vf)
            yqd = vf
        else:  # the filter is not used: its state stays zero
            yqd, vf = x[1], 0.0
        yq_prev = yq
        line = np.vstack([[yq, yqd], delay])  # y_k, y_{k-1}, ..., y_{k-d}
        u = -kp * line[d, 0] - kd * line[d, 1]
        # the torque loop over the control period
        for _ in range(inner_steps):
            tau_now = c_tau @ x
            if torque_derivative == "true":
                tau_dot = K_J * (x[3] - x[1])
            else:
                tau_dot = tau_dot + a_tau * ((tau_now - tau_prev) / hi - tau_dot)
            tau_prev = tau_now
            tau_m = r * (u - D / K_J * tau_dot) + (1 - r) * tau_now
            x = Phi @ x + Gam * tau_m
        return np.concatenate([x, [tau_prev, tau_dot, yq_prev, vf], line[:d].ravel()])

    A = np.column_stack([period(e) for e in np.eye(N)])
    ev = np.linalg.eigvals(A)
    k = int(np.argmax(np.abs(ev)))
    radius = float(np.abs(ev[k]))
    return ElasticJointLoop(A, radius, math.log(max(radius, 1e-300)) / dt, abs(float(np.angle(ev[k]))) / (2 * math.pi * dt))


@dataclass(frozen=True)
class ElasticSampledDataCheck:
    """Per joint, worst case over the sampled configurations (the largest radius)."""

    ratio: np.ndarray  # dt (H + M Omega) / (m + B_theta): the velocity loop gain per tick on the inertia the loop sees
    radius: np.ndarray  # spectral radius of the lifted multirate loop (>= 1 does not decay)
    rate: np.ndarray  # ln(radius) / dt [1/s]: the slowest mode's growth (> 0) or decay (< 0)
    frequency: np.ndarray  # [Hz] of that mode
    q: np.ndarray  # (nv, nv): row i the configuration of joint i's worst case

    @property
    def stable(self) -> bool:
        return bool(np.all(self.radius < 1.0))


def elastic_sampled_data_margin(robot: Robot, H, Omega, dt: float, elastic, *, K=0.0, plant_robot: Optional[Robot] = None,
                                delay_ticks: int = 0, velocity: str = "true", velocity_cutoff: float = 100.0,
                                link_viscous=0.0, q=None, samples: int = 50, seed: int = 0,
                                warn: bool = True) -> ElasticSampledDataCheck:
    """The sampled-data check of GTC gains on the elastic plant (gtc.ElasticJoints),
    joint by joint: elastic_joint_loop with the plant's link inertia m = M_ii(q)
    (plant_robot, default: the controller's robot), the controller's M_ii(q) in
    its velocity gain, the joint's spring, motor, torque loop at elastic.torque_rate
    and the outer loop at dt with delay_ticks and the given velocity measurement
    ("true" or "filtered_difference" at velocity_cutoff [Hz]). Worst case over q = 0
    and `samples` random configurations in the joint-limit box, or at the
    configuration q if given. Per joint, ignoring the coupling through M's
    off-diagonal terms, Coulomb friction, noise and quantization. The work grows with the
    configurations, the delay (a lifted map of size 8 + 2 delay_ticks) and the torque-loop
    steps per period: above SAMPLED_DATA_WORK_LIMIT it is refused before it starts."""
    if not isinstance(elastic, ElasticJoints):
        raise ValueError(f"elastic: expected a gtc.ElasticJoints, got {type(elastic).__name__}")
    n = robot.nv
    plant_robot = robot if plant_robot is None else plant_robot
    if plant_robot.nv != n:
        raise ValueError(f"plant_robot: expected {n} joints like the controller's model, got {plant_robot.nv}")
    dt = _checks.finite_number("dt", dt, minimum=0.0, strict=True, unit="[s]")
    if not (isinstance(velocity, str) and velocity in VELOCITY_SENSORS):
        raise ValueError(f"velocity: expected one of {', '.join(map(repr, VELOCITY_SENSORS))}, got {velocity!r}")
    delay_ticks = _checks.whole("delay_ticks", delay_ticks, 0)
    velocity_cutoff = _checks.finite_number("velocity_cutoff", velocity_cutoff, minimum=0.0, strict=True, unit="[Hz]")
    samples = _checks.whole("samples", samples, 0)
    _seed(seed)
    inner = elastic.torque_rate * dt
    if round(inner) < 1 or abs(inner - round(inner)) > 1e-9 * max(1.0, inner):
        raise ValueError(f"elastic.torque_rate: expected a rate whose period divides dt = {dt} s, got {elastic.torque_rate} Hz")
    p = elastic.arrays(n)
    Bt = p["motor_inertia"] if p["shaped_inertia"].size == 0 else p["shaped_inertia"]
    Om, Kd = _finite_diagonal("Omega", Omega, n), _finite_diagonal("K", K, n)
    lv = _finite_diagonal("link_viscous", link_viscous, n)
    # the work grows with the configurations, the delay and the torque loop's steps per period
    count = 1 if q is not None else samples + 1
    work = lambda d: _elastic_work(n, count, d, int(round(inner)))
    base = (f"dt, elastic.torque_rate: use fewer torque-loop steps per control period (torque_rate * dt = {inner:.4g})"
            if _elastic_work(n, 1, 0, int(round(inner))) > SAMPLED_DATA_WORK_LIMIT else
            f"samples, dt, elastic.torque_rate: use fewer samples or fewer torque-loop steps per control period "
            f"(torque_rate * dt = {inner:.4g})")
    _refuse_work(work(delay_ticks), _largest(work, SAMPLED_DATA_WORK_LIMIT), delay_ticks,
                 f"the elastic plant ({count} configurations of {n} joints, {inner:.4g} torque-loop steps per period)", base)
    if q is not None:
        configurations = [_checks.finite("q", _checks.vector("q", q, n))]
    else:
        lo = np.where(np.isfinite(plant_robot.position_lower), plant_robot.position_lower, -np.pi)
        hi = np.where(np.isfinite(plant_robot.position_upper), plant_robot.position_upper, np.pi)
        rng = np.random.default_rng(seed)
        configurations = [np.clip(np.zeros(n), lo, hi)] + [rng.uniform(lo, hi) for _ in range(samples)]
    ratio, radius = np.zeros(n), np.zeros(n)
    rate, freq, worst_q = np.full(n, -np.inf), np.zeros(n), np.zeros((n, n))
    for qc in configurations:
        m = np.diag(plant_robot.mass_matrix(qc))
        mc = np.diag(robot.mass_matrix(qc))
        h = np.diag(_H_matrix(robot, H, qc))
        ratio = np.maximum(ratio, dt * (h + mc * Om) / (m + Bt))
        for j in range(n):
            loop = elastic_joint_loop(
                m[j], mc[j], Kd[j] + h[j] * Om[j], h[j], Om[j], dt, K_J=p["stiffness"][j], B=p["motor_inertia"][j],
                D_J=p["damping"][j], B_theta=Bt[j], D=p["torque_damping"][j], inner_steps=int(round(inner)),
                motor_viscous=p["motor_viscous"][j], link_viscous=lv[j], position_sensor=elastic.position_sensor,
                torque_derivative=elastic.torque_derivative, torque_derivative_cutoff=elastic.torque_derivative_cutoff,
                velocity=velocity, velocity_cutoff=velocity_cutoff, delay_ticks=int(delay_ticks))
            if loop.radius > radius[j]:
                radius[j], rate[j], freq[j], worst_q[j] = loop.radius, loop.rate, loop.frequency, qc
    check = ElasticSampledDataCheck(ratio, radius, rate, freq, worst_q)
    if warn and np.any(radius >= 1.0):
        j = int(np.argmax(radius))
        warnings.warn(
            f"sampled-data limit on the elastic plant: on joint {robot.joint_names[j]} the lifted loop's spectral radius "
            f"is {radius[j]:.4f} (1 diverges; growth {rate[j]:.3g} 1/s at {freq[j]:.1f} Hz) at dt = {dt} s with "
            f"{delay_ticks} tick(s) of delay: lower the gains there", stacklevel=2)
    return check
