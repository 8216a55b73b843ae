"""The stacked regressor of many samples, in one C++ call (no Python loop per sample)."""

from __future__ import annotations

import numpy as np

from .. import _core
from ..models.robot import Robot


def _samples(name: str, x, nv: int) -> np.ndarray:
    try:
        a = np.ascontiguousarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected numbers of shape (T, {nv}), got {type(x).__name__}") from e
    if a.ndim != 2 or a.shape[1] != nv or a.shape[0] < 1:
        raise ValueError(f"{name}: expected shape (T, {nv}) with T >= 1, got {a.shape}")
    return a


def stacked_regressor(robot: Robot, q, qd, qdd, *, armature: bool = True, friction: bool = True,
                      coulomb_velocity: float = 0.01, out=None) -> np.ndarray:
    """The stacked inverse-dynamics regressor of T samples, (T nv, p), C-contiguous:
    rows t nv .. t nv + nv - 1 are Robot.passivity_regressor(q_t, qd_t, qd_t, qdd_t), so

        Y[t nv:(t + 1) nv] @ theta = M(q_t) qdd_t + C(q_t, qd_t) qd_t + g(q_t)  [+ extras]  [Nm]

    with theta in the order of gtc.control.adaptive.parameter_names (10 per body, then
    armature (nv) [kg m^2] with armature=True, then viscous (nv) [Nm s/rad] and Coulomb (nv)
    [Nm] with friction=True, the Coulomb column tanh(qd_j / coulomb_velocity) [rad/s]).
    q [rad], qd [rad/s], qdd [rad/s^2]: (T, nv) each. One C++ call, without the GIL.

    out: a writable C-contiguous float64 array of shape (T nv, p), filled in place and
    returned (TypeError naming out for another kind of array, ValueError for another
    shape; a non-finite sample leaves it partly filled); None: a new array."""
    n = robot.nv
    q, qd, qdd = (_samples(k, x, n) for k, x in (("q", q), ("qd", qd), ("qdd", qdd)))
    if not (q.shape[0] == qd.shape[0] == qdd.shape[0]):
        raise ValueError(f"q, qd, qdd: expected the same number of samples, got {q.shape[0]}, {qd.shape[0]}, {qdd.shape[0]}")
    return _core.stacked_regressor(robot._core, q, qd, qdd, bool(armature), bool(friction), float(coulomb_velocity), out)
