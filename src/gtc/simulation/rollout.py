"""The Python rollout: the same loop as gtc::rollout (C++), for a controller that
is not one of gtc's built-in ones (an object with torque(...) or a callable) or a
plant with the interface of gtc._core.Plant that is not gtc's own (the MuJoCo plant).
Also the sampling of the trajectory at every tick and the log's layout (rows kept
with log_every), which the C++ rollout, the robot loop and the memory estimate share.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .. import _core
from ..control.adaptive import AdaptiveGTC
from ..control.joint import GTC
from ..control.trajectory import Trajectory
from .result import Result

_SAMPLE_CHUNK = 1 << 16  # ticks per call of trajectory.sample on long runs


def _logged_ticks(ticks: int, log_every: int) -> int:
    """Rows of a log that keeps every N-th tick and the last one (gtc::loggedTicks)."""
    return -(-ticks // log_every) + (1 if (ticks - 1) % log_every else 0)



def _sample(trajectory: Trajectory, t: np.ndarray, n: int):
    """q_des, qd_des, qdd_des at the ticks t, (T, nv) each; long runs in chunks,
    so that a trajectory's temporaries stay small."""
    if t.size <= _SAMPLE_CHUNK:
        return tuple(np.ascontiguousarray(a) for a in trajectory.sample(t))
    out = tuple(np.empty((t.size, n)) for _ in range(3))
    for i in range(0, t.size, _SAMPLE_CHUNK):
        for o, a in zip(out, trajectory.sample(t[i:i + _SAMPLE_CHUNK])):
            o[i:i + _SAMPLE_CHUNK] = a
    return out


def _python_torque(controller) -> Callable:
    if hasattr(controller, "torque"):
        return lambda t, q, qd, qr, qdr, qddr: controller.torque(q, qd, qr, qdr, qddr, **({"t": t} if isinstance(controller, GTC) else {}))
    if callable(controller):
        return controller
    raise ValueError(
        f"controller: expected a gtc controller, an object with torque(q, qd, q_des, qd_des, qdd_des) or a callable, got {type(controller).__name__}"
    )


def _python_rollout(sc, plant, observer, q_des, qd_des, qdd_des, tau_ext) -> dict:
    """The same loop as gtc::rollout, in Python, for any controller or plant
    with the interface of gtc._core.Plant (also the MuJoCo plant)."""
    T, n = q_des.shape
    torque = _python_torque(sc.controller)
    gtc_family = isinstance(sc.controller, GTC) and sc.log_lyapunov
    rows, every = _logged_ticks(T, sc.log_every), sc.log_every
    log = {k: np.zeros((rows, n)) for k in ("q", "qd", "q_meas", "qd_meas", "q_des", "qd_des", "qdd_des", "tau_cmd", "tau_applied", "tau_ext", "tau_ext_hat", "s")}
    log["t"], log["V"] = np.zeros(rows), np.zeros(rows)
    adaptive = isinstance(sc.controller, AdaptiveGTC)
    if adaptive:
        log["pi_hat"] = np.zeros((rows, len(sc.controller.parameters)))
    elastic = isinstance(plant, _core.ElasticPlant)
    if elastic:
        log.update({k: np.zeros((rows, n)) for k in Result.ELASTIC_ARRAYS})
    failure, f_time, f_joint, f_value, saturated, detail = "none", 0.0, -1, 0.0, 0, ""
    if observer is not None:
        observer.reset(plant.measured_q, plant.measured_qd)
    # tick k writes row r, kept by the next tick if k is one of every N-th (as gtc::rollout)
    r = 0
    for k in range(T):
        if k > 0 and (k - 1) % every == 0:
            r += 1
        t = k * sc.dt
        qm, qdm = plant.measured_q, plant.measured_qd
        log["t"][r] = t
        for name, v in (("q", plant.q), ("qd", plant.qd), ("q_meas", qm), ("qd_meas", qdm), ("q_des", q_des[k]), ("qd_des", qd_des[k]), ("qdd_des", qdd_des[k])):
            log[name][r] = v
        if adaptive:
            log["pi_hat"][r] = sc.controller.parameters
        if elastic:
            log["theta"][r], log["theta_d"][r], log["tau_J"][r] = plant.theta, plant.theta_d, plant.tau_J
        try:
            if gtc_family:
                tau, internals = sc.controller.torque_and_internals(qm, qdm, q_des[k], qd_des[k], qdd_des[k], t=t)
                log["s"][r], log["V"][r] = internals.s, internals.V
            else:
                tau = np.asarray(torque(t, qm, qdm, q_des[k], qd_des[k], qdd_des[k]), dtype=float)
                log["s"][r], log["V"][r] = np.nan, np.nan
            if tau.shape != (n,) or not np.all(np.isfinite(tau)):
                raise ValueError(f"controller returned {tau!r}: expected {n} finite torques")
        except (ValueError, RuntimeError) as e:
            if isinstance(e, RuntimeError) and not adaptive:  # only a diverged estimate is a controller error
                raise
            log["tau_cmd"][r] = np.nan
            log["tau_ext_hat"][r] = log["tau_applied"][r] = log["tau_ext"][r] = 0.0  # no step at this tick
            failure, f_time, f_value, detail = "controller error", t, math.nan, str(e)
            break
        log["tau_cmd"][r] = tau
        log["tau_ext_hat"][r] = np.nan if observer is None else observer.update(qm, qdm, tau)
        ok = plant.step(tau, tau_ext[k])
        log["tau_applied"][r], log["tau_ext"][r] = plant.tau_applied, plant.tau_ext
        if elastic:
            log["tau_m"][r] = plant.tau_m
        saturated += bool(plant.saturated)
        if not ok:
            bad = np.flatnonzero(~(np.isfinite(plant.q) & np.isfinite(plant.qd)))
            failure, f_time = "non-finite state", t + sc.dt
            detail = getattr(plant, "failure_detail", "")  # e.g. MuJoCo's own message
            f_joint = int(bad[0]) if bad.size else -1
            f_value = float(plant.q[f_joint] if not np.isfinite(plant.q[f_joint]) else plant.qd[f_joint]) if bad.size else math.nan
            break
        e = plant.q - q_des[min(k + 1, T - 1)]
        over = np.flatnonzero(np.abs(e) > sc.max_error)
        if over.size:
            failure, f_time, f_joint, f_value = "runaway error", t + sc.dt, int(over[0]), float(e[over[0]])
            break
    ticks = r + 1 if T else 0
    out = {name: v[:ticks] for name, v in log.items()}
    out.update(ticks=ticks, failure=failure, failure_time=f_time, failure_joint=f_joint, failure_value=f_value,
               failure_detail=detail, saturated_ticks=saturated, saturated_ticks_per_joint=np.asarray(plant.saturated_ticks))
    return out
