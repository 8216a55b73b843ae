"""Identification from recorded runs: samples, the estimates, validation.

    runs = [load_run("run1"), load_run("run2")]
    ident = identify(runs, prior)               # OLS on the base parameters + the consistent estimate
    ident.write("identified.urdf")              # + identified.gtc.json (armature, friction)
    print(validation_text(validate(ident, load_run("held_out"))))
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import _checks
from ..control.adaptive import min_eigenvalues
from ..models.robot import Robot
from . import consistent as _consistent
from .base import BaseParameters, LeastSquares, base_parameters, least_squares
from .derivatives import differentiate, edge, filter_signal
from .regressor import stacked_regressor

DERIVATIVES = ("filtered", "logged")


class RunError(ValueError):
    """A run folder that cannot be used: corrupt, too short, or missing a field."""


@dataclass(frozen=True)
class Run:
    """Samples of one run for identification: q [rad], qd [rad/s], qdd [rad/s^2] and the
    joint torque tau [Nm], each (T, nv); dt [s]; source: the folder; t0 [s]: the run's
    time of the first kept sample (the filter's edge samples are dropped)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    dt: float
    source: str
    joint_names: tuple = ()
    t0: float = 0.0

    @property
    def t(self) -> np.ndarray:
        """The samples' times in the run [s], (T,)."""
        return self.t0 + self.dt * np.arange(self.q.shape[0])


MAX_GAP_TICKS = 5  # the longest run of missing ticks (lost packets) filled by interpolation
MAX_GAP_SHARE = 0.01  # and at most this share of the run


def samples_from_result(result, *, derivatives: str = "filtered", cutoff: float = 20.0, source: str = "result",
                        min_samples: int = 50) -> Run:
    """A Run from a gtc.Result. The torque is result.tau_applied: on a robot (gtc run) the
    measured joint torque tau_J, in simulation the torque the plant got.

    derivatives="filtered" (for measured data): q_meas and tau (a robot run's few lost
    ticks filled by linear interpolation: MAX_GAP_TICKS, MAX_GAP_SHARE) low-passed at cutoff [Hz]
    with zero phase, qd and qdd by central differences (gtc.identification.derivatives),
    the filter's edge samples dropped. "logged": the logged true state q, qd and
    qdd = (qd[k+1] - qd[k]) / dt, exact for the semi-implicit Euler plant (for checks on
    noise-free simulated data; every tick must be logged)."""
    if derivatives not in DERIVATIVES:
        raise ValueError(f"derivatives: expected one of {', '.join(map(repr, DERIVATIVES))}, got {derivatives!r}")
    t = np.asarray(result.t, dtype=np.float64)
    T = t.size
    if T < 3:
        raise RunError(f"{source}: too short for identification: {T} samples (expected at least {min_samples})")
    dt = float(np.median(np.diff(t)))
    steps = np.diff(t) / dt if dt > 0 else np.zeros(0)
    whole = np.round(steps)
    if not (dt > 0) or np.any(np.abs(steps - whole) > 1e-6) or np.any(whole < 1):
        raise RunError(f"{source}: the samples are not evenly spaced in t (every tick must be logged, log_every = 1)")
    q_meas, tau = np.asarray(result.q_meas, dtype=np.float64), np.asarray(result.tau_applied, dtype=np.float64)
    filled = int(np.sum(whole - 1))
    if filled:
        # a robot run's lost packets: a tick the robot's clock skipped has no sample; short,
        # rare gaps are filled by linear interpolation before the zero-phase filter
        if derivatives == "logged" or whole.max() - 1 > MAX_GAP_TICKS or filled > MAX_GAP_SHARE * T:
            raise RunError(f"{source}: {filled} tick(s) missing from t (longest gap {int(whole.max()) - 1}); "
                           f"expected every tick, or gaps of at most {MAX_GAP_TICKS} tick(s) filling at most "
                           f"{MAX_GAP_SHARE:.0%} of the run" + (" (derivatives='logged' needs every tick)"
                                                                 if derivatives == "logged" else ""))
        grid = t[0] + dt * np.arange(int(whole.sum()) + 1)  # every tick, the missing ones too
        q_meas = np.stack([np.interp(grid, t, q_meas[:, j]) for j in range(q_meas.shape[1])], axis=1)
        tau = np.stack([np.interp(grid, t, tau[:, j]) for j in range(tau.shape[1])], axis=1)
        T = grid.size
    if derivatives == "logged":
        q, qd = np.asarray(result.q, dtype=np.float64), np.asarray(result.qd, dtype=np.float64)
        qdd = np.diff(qd, axis=0) / dt
        q, qd, tau = q[:-1], qd[:-1], tau[:-1]
        t0 = float(t[0])
    else:
        e = edge(dt, cutoff)
        if T <= 2 * e + min_samples:
            raise RunError(f"{source}: too short for identification: {T} samples at dt = {dt:g} s, expected more than "
                           f"{2 * e + min_samples} ({e} at each end for the {cutoff:g} Hz filter, and {min_samples})")
        q, qd, qdd = differentiate(q_meas, dt, cutoff)
        tau = filter_signal(tau, dt, cutoff, name="tau_applied")
        q, qd, qdd, tau = (x[e:T - e] for x in (q, qd, qdd, tau))
        t0 = float(t[e])
    if q.shape[0] < min_samples:
        raise RunError(f"{source}: too short for identification: {q.shape[0]} samples (expected at least {min_samples})")
    for name, x in (("q", q), ("qd", qd), ("qdd", qdd), ("tau_applied", tau)):
        if not np.all(np.isfinite(x)):
            raise RunError(f"{source}: {name} has non-finite values")
    return Run(q, qd, qdd, tau, dt, source, tuple(result.joint_names), t0)


def load_run(directory, **options) -> Run:
    """A Run from a Result folder (gtc simulate / gtc run); RunError naming the file
    for a folder that is missing, corrupt or too short. options: samples_from_result's."""
    from ..simulation.scenario import Result

    path = Path(directory) / "results.npz"
    try:
        result = Result.load(directory)
    except (ValueError, KeyError, OSError, EOFError) as e:
        msg = str(e)
        if msg.startswith("directory: "):
            msg = msg[len("directory: "):]
        raise RunError(f"{path}: cannot be read as a gtc result: {msg}") from None
    return samples_from_result(result, source=str(path), **options)


def prior_robot(directory) -> Robot:
    """The controller's model saved in a run folder (robot.urdf, replay.json)."""
    from ..simulation.scenario import load_replay_info

    d = Path(directory)
    if not (d / "robot.urdf").is_file():
        raise RunError(f"{d / 'robot.urdf'}: not found (give the prior model with --urdf)")
    try:
        info = load_replay_info(d)
    except (ValueError, KeyError, OSError) as e:
        raise RunError(f"{d / 'replay.json'}: not readable: {e}") from None
    r = info["robot"] if info else {"urdf": (d / "robot.urdf").read_text()}
    return Robot.from_urdf(r["urdf"], locked_joints=r.get("locked_joints", ()),
                           locked_positions=r.get("locked_positions") or None, ee_frame=r.get("ee_frame"),
                           physical="ignore")


def _stack(robot: Robot, runs: Sequence[Run], coulomb_velocity: float):
    Ys, taus = [], []
    for run in runs:
        if run.q.shape[1] != robot.nv:
            raise RunError(f"{run.source}: {run.q.shape[1]} joints, the model has {robot.nv}")
        Ys.append(stacked_regressor(robot, run.q, run.qd, run.qdd, coulomb_velocity=coulomb_velocity))
        taus.append(run.tau.reshape(-1))
    return np.vstack(Ys), np.concatenate(taus)


@dataclass
class Identification:
    """The estimates from identify. theta: (p,) in the order of parameter_names
    (10 per body, armature, viscous, Coulomb)."""

    robot: Robot  # the prior
    base: BaseParameters
    ols: LeastSquares
    theta_prior: np.ndarray
    theta_ols: np.ndarray  # the OLS base estimate with the dependent parameters at the prior's
    theta: np.ndarray  # the physically consistent estimate
    lam: float
    lambda_scores: dict  # lambda -> held-out torque RMS [Nm]
    weights: np.ndarray  # (nv,) 1 / sigma_j of the data term
    coulomb_velocity: float
    sources: tuple = ()

    @property
    def nv(self) -> int:
        return self.robot.nv

    @property
    def N(self) -> int:
        return (len(self.base.names) - 3 * self.nv) // 10

    def extras(self, theta) -> dict:
        """armature, viscous, Coulomb (nv,) each of a theta."""
        n, k = self.nv, 10 * self.N
        return {"armature": theta[k:k + n], "viscous": theta[k + n:k + 2 * n], "coulomb": theta[k + 2 * n:k + 3 * n]}

    def min_eigenvalues(self, theta) -> np.ndarray:
        """The smallest pseudo-inertia eigenvalue per body (> 0: physical)."""
        return min_eigenvalues(theta[: 10 * self.N])

    def predict(self, run: Run, theta) -> np.ndarray:
        """The torque (T, nv) [Nm] of theta on a run's samples."""
        Y = stacked_regressor(self.robot, run.q, run.qd, run.qdd, coulomb_velocity=self.coulomb_velocity)
        return (Y @ theta).reshape(-1, self.nv)

    def write(self, path) -> tuple:
        """The identified URDF at path (inertials of the consistent estimate) and its side
        file with armature and friction (gtc.identification.output)."""
        from .output import write_identified

        e = self.extras(self.theta)
        return write_identified(path, self.robot, self.theta, nv=self.nv, armature=e["armature"], viscous=e["viscous"],
                                coulomb=e["coulomb"], coulomb_velocity=self.coulomb_velocity,
                                source="identified by gtc from " + ", ".join(self.sources))


def identify(runs: Sequence[Run], prior: Robot, *, coulomb_velocity: float = 0.01, lambdas=None,
             eps: float = 1e-6, allow_unexcited: bool = False, consistent: bool = True, folds: int = 4) -> Identification:
    """OLS of the base parameters (with standard errors; ExcitationError naming the
    unexcited ones unless allow_unexcited) and the physically consistent estimate
    toward the prior, lambda chosen on held-out blocks of the data (consistent.py).

    runs: Run samples (load_run, samples_from_result); prior: the model whose URDF is
    rewritten and that the log-det divergence pulls toward (its bodies made physical
    first where they are not); coulomb_velocity [rad/s]: the Coulomb column's tanh
    width; lambdas: the grid (default consistent.LAMBDAS); folds: the held-out blocks
    (each held out once); eps [kg m^2]: P_b >= eps 1; consistent=False: OLS only."""
    if isinstance(runs, Run):
        runs = [runs]
    if lambdas is not None:
        lambdas = tuple(_checks.finite_number("lambdas", v, minimum=0.0, strict=True) for v in np.atleast_1d(lambdas))
        if not lambdas:
            raise ValueError("lambdas: expected at least one value > 0, got none")
    if not runs:
        raise ValueError("runs: expected at least one run, got none")
    folds = _checks.whole("folds", folds, 2)
    base = base_parameters(prior, coulomb_velocity=coulomb_velocity)
    Y, tau = _stack(prior, runs, coulomb_velocity)
    ols = least_squares(Y, tau, base, allow_unexcited=allow_unexcited)
    N, n = (len(base.names) - 3 * prior.nv) // 10, prior.nv
    theta_prior = prior.inertial_parameters(armature=True, friction=True)
    theta_ols = base.full(ols.theta_base, theta_prior)
    # weighted least squares: 1 / the joint's OLS residual RMS, floored at 1% of its torque RMS (noise-free data)
    tau_rms = np.sqrt(np.mean(tau.reshape(-1, n) ** 2, axis=0))
    weights = 1.0 / np.maximum(ols.residual_rms_per_joint, np.maximum(1e-2 * tau_rms, 1e-9))
    theta, lam, scores = theta_ols, float("nan"), {}
    if consistent:
        prior_p = _consistent.physical_prior(theta_prior, N, eps)
        program = _consistent.Program(prior_p, N=N, nv=n, armature=True, friction=True, eps=eps)
        lam, scores, data = _consistent.choose_lambda(program, Y, tau, weights, n, lambdas=lambdas or _consistent.LAMBDAS,
                                                      folds=folds)
        theta = program.solve(data, lam)
    return Identification(prior, base, ols, theta_prior, theta_ols, theta, lam, scores, weights, float(coulomb_velocity),
                          tuple(r.source for r in runs))


ESTIMATES = ("prior", "ols", "consistent")


def validate(ident: Identification, run: Run) -> dict:
    """Torque prediction on a held-out run, per joint: RMS [Nm] of (predicted - measured)
    and the relative error RMS(error) / RMS(measured), for the prior, OLS and the
    consistent estimate (ESTIMATES).

    The series behind these numbers are in it too (numpy arrays, what
    plot_validation draws): "t" (T,) [s] (run time), "measured" (T, nv) [Nm] (the
    run's tau) and "predicted" {estimate: (T, nv) [Nm]}."""
    meas = run.tau
    scale = np.sqrt(np.mean(meas ** 2, axis=0))
    out = {"joint_names": list(ident.robot.joint_names), "source": run.source, "measured_rms": scale.tolist(),
           "t": run.t, "measured": meas, "predicted": {}}
    for name, th in zip(ESTIMATES, (ident.theta_prior, ident.theta_ols, ident.theta)):
        pred = ident.predict(run, th)
        err = pred - meas
        rms = np.sqrt(np.mean(err ** 2, axis=0))
        out["predicted"][name] = pred
        out[name] = {"rms": rms.tolist(), "relative": (rms / np.where(scale > 0, scale, np.nan)).tolist(),
                     "rms_all": float(np.sqrt(np.mean(err ** 2)))}
    return out


def validation_text(v: dict) -> str:
    lines = [f"torque prediction on {v['source']} (RMS [Nm], relative to the measured RMS)",
             f"  {'joint':<16}{'measured':>10}" + "".join(f"{k:>22}" for k in ESTIMATES)]
    for j, name in enumerate(v["joint_names"]):
        cells = "".join(f"{v[k]['rms'][j]:>12.4g} ({100 * v[k]['relative'][j]:5.1f}%)" for k in ESTIMATES)
        lines.append(f"  {name:<16}{v['measured_rms'][j]:>10.4g}{cells}")
    lines.append(f"  {'all':<16}{'':>10}" + "".join(f"{v[k]['rms_all']:>22.4g}" for k in ESTIMATES))
    return "\n".join(lines)
