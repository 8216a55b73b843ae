"""Excitation: a periodic trajectory per joint optimized for the condition number of the
stacked base regressor within the robot's limits (Swevers et al. 1997).

The trajectory is gtc's SumOfCosines with harmonic periods P, P/2, ..., P/L:

    q_j(t) = q0_j + sum_l a_lj (1 - cos(2 pi l t / P))

a Fourier series (cosine terms) that starts at rest at q0 and is periodic, so a run of
several periods has a known spectrum (the harmonics l / P) and noise averages over
periods. The amplitudes a (L, nv) minimize log cond(Y_base) over one period's samples
(SLSQP, finite-difference gradients; the best point within the limits it visits,
its last iterate shrunk into the limits included) subject to, on those samples and per joint:
position within the limits less `margin`, |qd| <= velocity_scale * the velocity limit,
|qdd| <= max_acceleration, |tau| <= torque_scale * the torque limit (tau from the prior
model's inverse dynamics, Y theta, without friction). What is not checked:
self-collision and the workspace (no collision model in gtc).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.trajectory import SumOfCosines
from ..models.robot import Robot
from .base import base_parameters
from .regressor import stacked_regressor


# a point counts as within the limits up to this (rad, or a fraction of the scaled limit):
# SLSQP walks along the constraints' boundary a hair outside; the margin and the scales absorb it
FEASIBLE = 1e-4


@dataclass(frozen=True)
class Excitation:
    trajectory: SumOfCosines  # one period
    condition: float  # cond(Y_base) of the optimized trajectory
    initial_condition: float  # of the start
    limits: dict  # the limits it was held to


def _sample(q0, a, period, t):
    L = a.shape[0]
    w = 2 * np.pi * np.arange(1, L + 1) / period
    c, s = np.cos(np.outer(t, w)), np.sin(np.outer(t, w))
    q = q0 + (1 - c) @ a
    qd = (s * w) @ a
    qdd = (c * w ** 2) @ a
    return q, qd, qdd


def excite(robot: Robot, q0, *, period: float = 10.0, harmonics: int = 5, samples: int = 200, margin: float = 0.1,
           velocity_scale: float = 0.5, max_acceleration: float = 5.0, torque_scale: float = 0.5,
           iterations: int = 50, seed: int = 0) -> Excitation:
    """The optimized excitation around q0 (module docstring). period [s], margin [rad],
    max_acceleration [rad/s^2]; velocity_scale, torque_scale: fractions of the limits."""
    from scipy.optimize import minimize

    n = robot.nv
    q0 = np.asarray(q0, dtype=np.float64)
    if q0.shape != (n,):
        raise ValueError(f"q0: expected shape ({n},), got {q0.shape}")
    lo, hi = robot.position_lower + margin, robot.position_upper - margin
    if np.any(q0 < lo) or np.any(q0 > hi):
        j = int(np.flatnonzero((q0 < lo) | (q0 > hi))[0])
        raise ValueError(f"q0: joint {robot.joint_names[j]} at {q0[j]:.4g} rad is not inside its limits less the margin "
                         f"[{lo[j]:.4g}, {hi[j]:.4g}]")
    base = base_parameters(robot)
    theta = robot.inertial_parameters(armature=True, friction=True)
    t = np.arange(samples) * period / samples
    vmax = velocity_scale * robot.velocity_limit
    tmax = torque_scale * robot.torque_limit
    L = harmonics

    cache, best = {}, {"x": None, "cond": np.inf}

    def evaluate(x):
        # (cond(Y_base), the constraints, >= 0 when within: per joint and kind, the worst sample);
        # the best feasible point seen is kept (SLSQP may stop at an infeasible iterate)
        key = x.tobytes()
        if key not in cache:
            a = x.reshape(L, n)
            q, qd, qdd = _sample(q0, a, period, t)
            Y = stacked_regressor(robot, q, qd, qdd)
            sv = np.linalg.svd(base.regressor(Y), compute_uv=False)
            c = sv[0] / max(sv[-1], 1e-300)
            tau = (Y[:, :theta.size - 2 * n] @ theta[:-2 * n]).reshape(-1, n)
            g = np.concatenate([(q - lo).min(0), (hi - q).min(0), (vmax - np.abs(qd).max(0)) / vmax,
                                (max_acceleration - np.abs(qdd).max(0)) / max_acceleration,
                                (tmax - np.abs(tau).max(0)) / tmax])
            if np.all(g >= -FEASIBLE) and c < best["cond"]:
                best.update(x=x.copy(), cond=c)
            if len(cache) > 10000:
                cache.clear()
            cache[key] = (c, g)
        return cache[key]

    # start: random amplitudes shrunk until within every limit
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, L * n) * 0.1 / np.repeat(np.arange(1, L + 1), n)
    for _ in range(60):
        if np.all(evaluate(x)[1] >= 0):
            break
        x *= 0.7
    else:
        raise ValueError("q0: no excitation within the limits around it (even 1e-9 rad amplitudes break one)")
    c0 = evaluate(x)[0]
    res = minimize(lambda x: np.log(evaluate(x)[0]), x, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda x: evaluate(x)[1]}],
                   options={"maxiter": int(iterations), "ftol": 1e-6})
    # an end outside the limits (the iteration limit): its amplitudes shrunk until within
    y = res.x.copy()
    for _ in range(40):
        if np.all(evaluate(y)[1] >= -FEASIBLE):
            break
        y *= 0.95
    x = best["x"]
    traj = SumOfCosines(q0, x.reshape(L, n), period / np.arange(1, L + 1), period)
    return Excitation(traj, float(best["cond"]), float(c0),
                      dict(margin=margin, velocity_scale=velocity_scale, max_acceleration=max_acceleration,
                           torque_scale=torque_scale))


def _toml_value(v) -> str:
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v))


def scenario_text(source_text: str, ex: Excitation, periods: int) -> str:
    """The input scenario file's text with its [trajectory] table replaced by the
    excitation (periods repetitions) and the top-level duration set to match; every
    other table (robot, controller, plant, hardware) and comment kept as written."""
    import re

    tr = ex.trajectory
    duration = float(tr.duration) * periods
    table = "\n".join([
        "[trajectory]",
        f"# gtc excite: cond(Y_base) {ex.condition:.4g} (start {ex.initial_condition:.4g}); limits {ex.limits};",
        "# self-collision and the workspace are not checked",
        'type = "sum_of_cosines"',
        f"q0 = {_toml_value(tr.q0)}",
        f"amplitudes = {_toml_value(tr.amplitudes.tolist())}",
        f"periods = {_toml_value(tr.periods)}",
        f"duration = {duration!r}",
        "",
    ])
    lines = source_text.splitlines(keepends=True)
    out, skipping, seen, top = [], False, False, True
    header = re.compile(r"^\s*\[+\s*([A-Za-z0-9_.\-]+)\s*\]+")
    for line in lines:
        m = header.match(line)
        if m:
            top = False
            skipping = m.group(1) == "trajectory"
            if skipping:
                out.append(table + "\n")
                seen = True
                continue
        if skipping:
            continue
        if top and re.match(r"^\s*duration\s*=", line):
            line = f"duration = {duration!r}            # gtc excite: {periods} period(s)\n"
        out.append(line)
    if not seen:
        out.append("\n" + table)
    text = "".join(out)
    if not re.search(r"(?m)^\s*duration\s*=", text.split("[", 1)[0]):
        text = f"duration = {duration!r}\n" + text
    return text
