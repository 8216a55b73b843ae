"""The checks simulate makes before a run, also callable on their own (gtc simulate
makes them before it writes anything):

    check_memory(scenario, memory_limit)    refuse a run whose memory_estimate exceeds the limit
    check_sampled_data(scenario)            SampledDataWarning when the GTC family's gains are
                                            predicted unstable at the scenario's dt and delay

The sampled-data computation is gtc.simulation.sampled_data (gtc.tuning re-exports
it): this module calls it from the same layer, never from gtc.analysis.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Optional

import numpy as np

from ..control.joint import GTC
from ..models.robot import Robot
from . import sampled_data as sd
from .rollout import _logged_ticks

# the scenarios checked here are gtc.simulation.scenario.Scenario (not imported: that module imports this one)


class SampledDataWarning(UserWarning):
    """simulate(): tuning.sampled_data_margin predicts that the sampled loop of a GTC
    family controller is unstable at the scenario's dt and measurement delay, or that
    the check was skipped (its work, growing with the delay, above tuning.SAMPLED_DATA_WORK_LIMIT)."""


# memory --------------------------------------------------------------------------

MEMORY_FRACTION = 0.5  # the default memory limit: this fraction of the physical memory


def _ticks(sc: Scenario) -> int:
    return int(round(sc.duration / sc.dt))


def physical_memory() -> Optional[int]:
    """Bytes of physical memory (os.sysconf), or the cgroup's limit if lower; None if unknown."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        total = None
    try:
        text = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if text.isdigit() and (total is None or int(text) < total):
            total = int(text)
    except OSError:
        pass
    return total


def default_memory_limit() -> Optional[int]:
    """MEMORY_FRACTION (a half) of physical_memory() [bytes]; None if unknown (no limit)."""
    total = physical_memory()
    return None if total is None else int(MEMORY_FRACTION * total)


def memory_estimate(scenario: Scenario) -> dict:
    """Bytes a rollout of `scenario` allocates, estimated before anything is allocated:
    inputs: t, q_des, qd_des, qdd_des and tau_ext at every control tick, (T, nv) each;
    log: the logged arrays, (L, nv) for q, qd, q_meas, qd_meas, q_des, qd_des, qdd_des,
        tau_cmd, tau_applied, tau_ext, tau_ext_hat, s (and x, xd, x_des, xd_des,
        x_err for a task-space run), t and V, with L = T / log_every rows;
    total: inputs + twice the log: the run itself holds the inputs and the log
        (measured in tests/test_memory.py), the second log is the headroom for
        its metrics and for saving it (results.csv stacks every column).
    Also the ticks T and the logged ticks L."""
    T = _ticks(scenario)
    n = scenario.robot.nv
    L = _logged_ticks(T, int(scenario.log_every)) if T > 0 else 0
    from ..control.task import TaskGTC

    per_row = 12 * n + 2 + (8 * n if isinstance(scenario.controller, TaskGTC) else 0)
    inputs, log = 8 * T * (1 + 4 * n), 8 * L * per_row
    # the plant's measurement delay line: (delay_ticks + 1, nv) for q and for qd
    delay = 16 * n * (int(getattr(getattr(scenario.plant, "measurement", None), "delay_ticks", 0)) + 1)
    return {"ticks": T, "logged_ticks": L, "inputs": inputs, "log": log, "delay": delay,
            "total": inputs + 2 * log + delay, "bytes_per_logged_tick": 2 * 8 * per_row}


def _size(b: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if b < 1024 or unit == "PiB":
            return f"{b:.3g} {unit}"
        b /= 1024


def check_memory(scenario: Scenario, memory_limit: Optional[float] = None) -> dict:
    """Refuse (ValueError naming duration and dt, with the ticks and the memory
    needed and available) a rollout whose memory_estimate exceeds
    `memory_limit` [bytes] (default: default_memory_limit()); return the estimate."""
    est = memory_estimate(scenario)
    limit = default_memory_limit() if memory_limit is None else memory_limit
    if limit is None or est["total"] <= limit:
        return est
    sc = scenario
    what = (f"half of the {_size(physical_memory())} of physical memory" if memory_limit is None
            else "memory_limit")
    if est["delay"] > limit / 2:
        raise ValueError(f"delay_ticks: {sc.plant.measurement.delay_ticks} ticks of measurement delay need "
                         f"{_size(est['delay'])} of memory, more than half the limit of {_size(limit)} ({what})")
    msg = (f"duration: {sc.duration:g} s at dt = {sc.dt:g} s is {est['ticks']} ticks and needs about "
           f"{_size(est['total'])} of memory (the trajectory and torques at every tick {_size(est['inputs'])}, "
           f"the log of {est['logged_ticks']} ticks {_size(est['log'])} and its copy), more than the limit of "
           f"{_size(limit)} ({what}; simulate(..., memory_limit=bytes) sets it): shorten the duration")
    rows = int((limit - est["inputs"]) // est["bytes_per_logged_tick"]) - 1
    if rows >= 1:
        msg += f" or keep fewer ticks in the log with log_every >= {-(-est['ticks'] // rows)}"
    raise ValueError(msg)

# configurations sampled by the sampled-data check before a run (tuning.sampled_data_margin)
SAMPLED_DATA_SAMPLES = 20


def check_sampled_data(scenario: Scenario, plant_robot: Optional[Robot] = None):
    """tuning.sampled_data_margin of a GTC family controller (GTC, PD+, Slotine-Li)
    on the plant's inertia, at the scenario's dt and measurement delay; None for
    other controllers. Issues a SampledDataWarning when sampling makes a joint's
    loop unstable: dt (H + M Omega) / M >= 2, or a zero-order-hold spectral radius
    >= 1 on a joint whose continuous loop is stable (K + H Omega > 0; zero or
    negative stiffness, K <= -H Omega, is the certificate's business, not this check's).
    A check whose work (growing with the delay) is above tuning.SAMPLED_DATA_WORK_LIMIT
    is not made: a SampledDataWarning says so, and None is returned."""
    ctrl = scenario.controller
    if not isinstance(ctrl, GTC):
        return None
    robot = scenario.plant.plant_robot(scenario.robot) if plant_robot is None else plant_robot
    delay = int(scenario.plant.measurement.delay_ticks)
    # the check's work grows with the delay: a check that would take long is skipped, said so
    steps = ""
    if scenario.plant.model == "elastic":
        inner = max(1, int(round(scenario.plant.elastic_joints(robot).torque_rate * scenario.dt)))
        work = sd._elastic_work(robot.nv, 1, delay, inner)
        steps = f" and {inner} torque-loop steps per period"
    else:
        work = sd._rigid_work(robot.nv, SAMPLED_DATA_SAMPLES, delay)
    if work > sd.SAMPLED_DATA_WORK_LIMIT:
        warnings.warn(
            f"{scenario.name}: the gains are not checked before the run (tuning.sampled_data_margin): with {delay} ticks of "
            f"delay{steps} the check needs about {work:.3g} operations, above tuning.SAMPLED_DATA_WORK_LIMIT = "
            f"{sd.SAMPLED_DATA_WORK_LIMIT:.3g}; simulate(..., check_gains=False) skips it without this warning",
            SampledDataWarning, stacklevel=3)
        return None
    if scenario.plant.model == "elastic":
        return _check_sampled_data_elastic(scenario, robot, delay)
    check = sd.sampled_data_margin(robot, ctrl.H, ctrl.Omega, scenario.dt, K=ctrl.K, delay_ticks=delay,
                                       samples=SAMPLED_DATA_SAMPLES, warn=False)
    q0 = scenario.trajectory.sample(np.zeros(1))[0][0] if scenario.q0 is None else np.asarray(scenario.q0, dtype=float)
    stiff = ctrl.K + np.diag(sd._H_matrix(robot, ctrl.H, q0)) * ctrl.Omega > 0
    bad = (check.ratio >= 2.0) | ((check.radius >= 1.0) & stiff)
    if np.any(bad):
        j = int(np.argmax(np.where(bad, np.maximum(check.radius, check.ratio / 2.0), -np.inf)))
        warnings.warn(
            f"{scenario.name}: the sampled loop is predicted unstable (tuning.sampled_data_margin): on joint "
            f"{scenario.robot.joint_names[j]} dt (H + M Omega) / M = {check.ratio[j]:.3g} (about 2 diverges) and the "
            f"zero-order-hold radius is {check.radius[j]:.3g} (1 diverges) at dt = {scenario.dt:g} s, delay {delay} ticks; "
            "the run will likely diverge: lower the gains on that joint, or give the plant its rotor inertia (armature)",
            SampledDataWarning, stacklevel=3)
    return check


def _check_sampled_data_elastic(scenario: Scenario, plant_robot: Robot, delay: int):
    """check_sampled_data on the elastic plant: the lifted elastic loop of
    tuning.elastic_sampled_data_margin at the start configuration (one configuration: the
    rigid per-joint check would ignore the rotor inertia and the torque loop and warn wrongly)."""
    ctrl, m = scenario.controller, scenario.plant.measurement
    q0 = scenario.trajectory.sample(np.zeros(1))[0][0] if scenario.q0 is None else np.asarray(scenario.q0, dtype=float)
    check = sd.sampled_data_margin(scenario.robot, ctrl.H, ctrl.Omega, scenario.dt, K=ctrl.K, delay_ticks=delay, warn=False,
                                       plant="elastic", elastic=scenario.plant.elastic_joints(plant_robot), plant_robot=plant_robot,
                                       velocity="filtered_difference" if m.velocity == "filtered_difference" else "true",
                                       velocity_cutoff=m.velocity_cutoff, q=q0)
    stiff = ctrl.K + np.diag(sd._H_matrix(scenario.robot, ctrl.H, q0)) * ctrl.Omega > 0
    bad = (check.radius >= 1.0) & stiff
    if np.any(bad):
        j = int(np.argmax(np.where(bad, check.radius, -np.inf)))
        warnings.warn(
            f"{scenario.name}: the sampled loop is predicted unstable on the elastic plant (tuning.sampled_data_margin, "
            f"plant='elastic'): on joint {scenario.robot.joint_names[j]} the lifted loop's spectral radius is "
            f"{check.radius[j]:.4g} (1 diverges) at dt = {scenario.dt:g} s, delay {delay} ticks: lower the gains on that joint",
            SampledDataWarning, stacklevel=4)
    return check
