"""Closed-loop simulation: a Scenario in, a Result out.

    scenario = gtc.Scenario(
        robot=robot,                                  # the controller's model
        controller=gtc.GTC(robot, K=..., Omega=30.0, H=H),
        trajectory=gtc.SumOfCosines(q0, amplitudes, periods, duration=6.0),
        duration=6.0,
        plant=gtc.PlantSpec(robot=plant_robot, friction=gtc.Friction(viscous=0.5)),
        disturbances=[gtc.Step("a2", 20.0, 1.0, 3.0)],
        observer_gain=25.0,
    )
    result = gtc.simulate(scenario)
    result.metrics["rms_q_err"], result.plot(), result.save("out/")

The built-in controllers run entirely in C++ (controller at dt with a
zero-order hold, plant integrated by the core, logs preallocated). Any other
controller -- an object with torque(q, qd, q_des, qd_des, qdd_des) or a
callable f(t, q, qd, q_des, qd_des, qdd_des) -> tau -- runs from a Python loop
over the same C++ plant: slower, same logs. The same scenario and seed give
bit-identical results, also when one Scenario runs in several threads at once
(the C++ rollout works on private copies of the controller and observer, so
the objects in the Scenario are not changed) and after pickling it (e.g. to
Dask workers).

Memory: the trajectory and the external torques are sampled at every tick
((T, nv) each) and the log keeps (T / log_every, nv) per logged array;
`simulate` estimates this before it allocates anything and refuses a run that
needs more than `memory_limit` (default: half the physical memory). Long runs
log every N-th tick with Scenario(log_every=N).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from .. import _checks, _core, _results_dir
from ..control.adaptive import AdaptiveGTC
from ..control.joint import GTC, _Baseline
from .disturbances import joint_torque_table, springs
from ..control.observer import MomentumObserver
from .plant import (ELASTIC_INTEGRATORS, FORWARD_DYNAMICS, INTEGRATORS, POSITION_SENSORS, TORQUE_DERIVATIVES,
                    VELOCITY_SENSORS, PlantSpec, _nonneg, _positive)
from ..models.robot import Robot
from ..control.trajectory import Trajectory


class SampledDataWarning(UserWarning):
    """simulate(): tuning.sampled_data_margin predicts that the sampled loop of a GTC
    family controller is unstable at the scenario's dt and measurement delay, or that
    the check was skipped (its work, growing with the delay, above tuning.SAMPLED_DATA_WORK_LIMIT)."""


class AdaptationWarning(UserWarning):
    """simulate(): steps of an adaptive law were not taken (AdaptiveGTC.frozen_steps:
    the natural law with a gain 1/gamma far too large for dt); when most steps
    froze the law no longer adapts and Result.metrics["adapting"] is False."""


class SimulationError(RuntimeError):
    """A rollout that stopped (non-finite state, runaway error, controller
    error); `.result` holds the log up to that point."""

    def __init__(self, message: str, result: "Result"):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run to simulate: the controller's model, the controller, the
    desired trajectory, the plant and what pushes it. Frozen; ``gtc.simulate`` runs it.

    Parameters
    ----------
    robot
        The controller's model, a gtc.Robot (also the plant's, unless ``plant.robot``).
    controller
        A gtc controller (GTC, PDPlus, SlotineLi, TaskGTC, AdaptiveGTC, baselines: run
        in C++), an object with ``torque(q, qd, q_des, qd_des, qdd_des)``, or a function
        ``f(t, q, qd, q_des, qd_des, qdd_des)`` returning the torque [Nm] (run from a
        Python loop over the same plant).
    trajectory
        The desired motion, a gtc.Trajectory (SumOfCosines, Quintic, Hold, Sampled, ...)
        with as many joints as ``robot``.
    duration
        Simulated time [s], at least one control period.
    plant
        The simulated arm, a PlantSpec (default: the model itself, rigid, exact
        measurement).
    disturbances
        External torques and forces: Step, Ramp, Pulse (joint torques [Nm]), FramePush
        (forces at frames [N]).
    dt
        Control period [s] (default 1e-3: 1 kHz). The controller's torque is held over
        each period (zero-order hold).
    seed
        Seed of the measurement noise; the same scenario and seed give bit-identical
        results.
    observer_gain
        K_O [1/s] of a momentum observer run alongside (``Result.tau_ext_hat``); None:
        no observer.
    q0, qd0
        Initial state [rad], [rad/s]; default: the trajectory at t = 0.
    max_error
        A larger ``|q - q_des|`` [rad] on any joint stops the run as a runaway.
    log_lyapunov
        Log s and V_GTC (15) for the GTC family (one CRBA per tick).
    name
        The run's name, in messages and saved folders.
    log_every
        Keep every N-th control tick in the log (and the last one); the run itself
        steps every tick.

    Examples
    --------
    >>> import numpy as np
    >>> import gtc
    >>> arm = gtc.Robot.lwr4plus(armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
    >>> H = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
    >>> scenario = gtc.Scenario(robot=arm, controller=gtc.GTC(arm, K=10 * H, Omega=30.0, H=H),
    ...                         trajectory=gtc.Hold([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]), duration=0.5,
    ...                         disturbances=[gtc.Step("a2", 5.0, t_start=0.1)])
    >>> result = gtc.simulate(scenario)
    >>> print(f"{result.q_err[-1, 1] * 1e3:.1f} mrad")   # a2 at 0.5 s; settled: 5 Nm / K_eff = 8.3 mrad
    8.0 mrad
    """

    robot: Robot
    controller: Any
    trajectory: Trajectory
    duration: float  # [s]
    plant: PlantSpec = field(default_factory=PlantSpec)
    disturbances: Sequence[Any] = ()
    dt: float = 1e-3  # control period [s]
    seed: int = 0
    observer_gain: Optional[float] = None  # K_O [1/s]; None: no observer
    q0: Optional[np.ndarray] = None  # initial position; default: the trajectory at t = 0
    qd0: Optional[np.ndarray] = None
    max_error: float = 1.0  # [rad]: a larger |q - q_des| on any joint stops the run
    log_lyapunov: bool = True  # s and V for the GTC family (a CRBA per tick)
    name: str = "scenario"
    # keep every N-th control tick in the log (and the last one, or the one a
    # failure stopped at); the run itself steps every tick. See Result.metrics.
    log_every: int = 1
    # how to run it on a robot (gtc.hardware.FrankaSpec, a scenario file's [hardware] table);
    # simulate ignores it
    hardware: Any = None

    def __post_init__(self):
        if not isinstance(self.robot, Robot):
            raise ValueError(f"robot: expected a gtc.Robot, got {type(self.robot).__name__}")
        _checks.finite_number("duration", self.duration, minimum=0.0, strict=True, unit="[s]")
        _checks.finite_number("dt", self.dt, minimum=0.0, strict=True, unit="[s]")
        if self.duration < self.dt:
            raise ValueError(f"duration: expected at least one control period dt = {self.dt:g} s, got {self.duration:g} s")
        if isinstance(self.log_every, bool) or not isinstance(self.log_every, (int, np.integer)) or self.log_every < 1:
            raise ValueError(f"log_every: expected a whole number >= 1 (log every N-th tick), got {self.log_every!r}")
        if self.trajectory.nv != self.robot.nv:
            # name the trajectory's own fields of that size (e.g. Hold.q)
            fields = [f"{type(self.trajectory).__name__}.{k} of shape {np.shape(v)}"
                      for k, v in getattr(self.trajectory, "__dict__", {}).items()
                      if isinstance(v, np.ndarray) and v.ndim == 1 and v.size == self.trajectory.nv]
            raise ValueError(f"trajectory: expected {self.robot.nv} joints, got {self.trajectory.nv}"
                             + (f" ({', '.join(fields)})" if fields else ""))
        if not (_checks.number("max_error", self.max_error) > 0):
            raise ValueError(f"max_error: expected > 0 [rad], got {self.max_error}")
        if self.observer_gain is not None:
            gain = _checks.finite("observer_gain", _checks.diagonal("observer_gain", self.observer_gain, self.robot.nv))
            if not np.all(gain > 0):
                raise ValueError(f"observer_gain: expected K_O > 0 [1/s], got {self.observer_gain!r}")
            try:  # the observer's own conditions (dt K_O < 1), named as the scenario's field
                MomentumObserver(self.robot, gain=gain, dt=self.dt)
            except ValueError as e:
                raise ValueError(f"observer_gain: {e}") from None
        for name in ("q0", "qd0"):
            if getattr(self, name) is not None:
                _checks.finite(name, _checks.vector(name, getattr(self, name), self.robot.nv))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= int(self.seed) < 2**64:
            raise ValueError(f"seed: expected a whole number in [0, 2**64), got {self.seed!r}")
        if self.hardware is not None:
            from ..hardware.spec import FrankaSpec

            if not isinstance(self.hardware, FrankaSpec):
                raise ValueError(f"hardware: expected a gtc.hardware.FrankaSpec, got {type(self.hardware).__name__}")


@dataclass(frozen=True)
class Result:
    """One rollout, as ``gtc.simulate`` returns it: arrays per logged control tick, row
    k at time t[k] = k dt (before that tick's step), with the metrics computed from them.

    Parameters
    ----------
    t
        Time [s], (T,).
    q, qd
        The plant's true joint position [rad] and velocity [rad/s], (T, nv).
    q_meas, qd_meas
        What the controller measured (noise, filter, delay of ``PlantSpec.measurement``).
    q_des, qd_des, qdd_des
        The desired trajectory [rad], [rad/s], [rad/s^2]; ``q_err`` and ``qd_err`` are
        q - q_des and qd - qd_des.
    tau_cmd, tau_applied
        The controller's torque and the torque the plant applied after its limits [Nm].
    tau_ext, tau_ext_hat
        The disturbances' joint torque, and the observer's estimate (NaN without one) [Nm].
    s, V
        The sliding variable (8) [rad/s] and V_GTC (15) [J]; NaN outside the GTC family.
    success, message
        False, with the reason, for a run that stopped (a runaway, a non-finite state).
    saturated_ticks, saturated_ticks_per_joint
        Control ticks with a torque at its limit, over the whole run.
    x, xd, x_des, xd_des, x_err, task_labels
        Task-space runs (TaskGTC): the task coordinates per tick; None otherwise.
    pi_hat, parameter_names
        Adaptive runs: the parameter estimate used at each tick, (T, p); None otherwise.
    theta, theta_d, tau_J, tau_m
        Elastic plant: motor position [rad] and velocity [rad/s], joint torque and motor
        torque [Nm]; None for a rigid plant.
    log_every
        The log keeps every log_every-th tick and the last one.

    Notes
    -----
    ``metrics`` holds RMS and peak of the error norms, per joint too, torque peaks and
    saturation; ``plot()`` draws the run, ``to_pandas()`` tabulates it, ``save(dir)``
    writes a results folder that ``Result.load(dir)`` reads back.

    Examples
    --------
    >>> import numpy as np
    >>> import gtc
    >>> panda = gtc.Robot.example("panda", armature=[0.195] * 4 + [0.074] * 3)
    >>> hold = gtc.Hold([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    >>> result = gtc.simulate(gtc.Scenario(robot=panda, controller=gtc.SlotineLi(panda, Omega=20.0, H=10.0),
    ...                                    trajectory=hold, duration=0.1))
    >>> result.success, result.q.shape, result.metrics["saturated_ticks"]
    (True, (100, 7), 0)
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_meas: np.ndarray
    qd_meas: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    tau_cmd: np.ndarray
    tau_applied: np.ndarray
    tau_ext: np.ndarray
    tau_ext_hat: np.ndarray  # NaN without an observer
    s: np.ndarray  # sliding variable; NaN for controllers outside the GTC family
    V: np.ndarray  # V_GTC of (15); NaN likewise
    joint_names: tuple
    success: bool
    message: str
    saturated_ticks: int
    saturated_ticks_per_joint: np.ndarray
    name: str = "scenario"
    # task-space runs (TaskGTC): task coordinates per tick; q_des etc. are NaN then
    x: Optional[np.ndarray] = None
    xd: Optional[np.ndarray] = None
    x_des: Optional[np.ndarray] = None
    xd_des: Optional[np.ndarray] = None
    x_err: Optional[np.ndarray] = None
    task_labels: Optional[tuple] = None
    log_every: int = 1  # the log keeps every log_every-th tick (and the last one)
    # what a 3D replay needs: the controller's robot (URDF + build arguments) and the
    # disturbances as data; set by simulate, saved as robot.urdf + replay.json
    replay_info: Optional[dict] = None
    # adaptive runs (AdaptiveGTC): the estimate used at each tick, (T, p), and its labels
    pi_hat: Optional[np.ndarray] = None
    parameter_names: Optional[tuple] = None
    # adaptive runs: (steps tried, steps not taken) over the run (AdaptiveGTC.adaptation_steps, .frozen_steps)
    adaptation_steps: Optional[tuple] = None
    # elastic plant (PlantSpec(model="elastic")): the motor side per tick; None for a rigid plant
    theta: Optional[np.ndarray] = None  # motor position at the joint [rad]
    theta_d: Optional[np.ndarray] = None  # [rad/s]
    tau_J: Optional[np.ndarray] = None  # joint torque K_J (theta - q) + D_J (theta_d - qd) [Nm]
    tau_m: Optional[np.ndarray] = None  # motor torque, mean over the tick's period [Nm]
    # a robot run (gtc.hardware; tau_applied is then the measured joint torque tau_J): the
    # command sent (without gravity), the robot's record of the last command, the loop's own
    # time per tick (read -> write) and the robot's command success rate; None for a simulation
    tau_d: Optional[np.ndarray] = None  # [Nm]
    tau_J_d: Optional[np.ndarray] = None  # [Nm]
    loop_time: Optional[np.ndarray] = None  # [s], (T,)
    success_rate: Optional[np.ndarray] = None  # (T,)
    # a robot run: what ran and how (model check, filter counts, timing), saved as hardware.json,
    # and every tick of every phase (move, track, ramp-down), saved as hardware.npz
    hardware: Optional[dict] = None
    hardware_log: Optional[dict] = None

    UNITS = {
        "t": "s", "q": "rad", "qd": "rad/s", "q_meas": "rad", "qd_meas": "rad/s", "q_des": "rad",
        "qd_des": "rad/s", "qdd_des": "rad/s^2", "tau_cmd": "Nm", "tau_applied": "Nm", "tau_ext": "Nm",
        "tau_ext_hat": "Nm", "s": "rad/s", "V": "J",
    }
    ARRAYS = tuple(UNITS)

    TASK_ARRAYS = ("x", "xd", "x_des", "xd_des", "x_err")
    ELASTIC_ARRAYS = ("theta", "theta_d", "tau_J", "tau_m")
    ELASTIC_UNITS = {"theta": "rad", "theta_d": "rad/s", "tau_J": "Nm", "tau_m": "Nm"}
    ROBOT_ARRAYS = ("tau_d", "tau_J_d", "loop_time", "success_rate")
    ROBOT_UNITS = {"tau_d": "Nm", "tau_J_d": "Nm", "loop_time": "s", "success_rate": ""}
    # the optional arrays, by group: (its arrays, the field of its column labels or None for
    # one column per joint). A group is present whole or not at all; each array is
    # (T, columns), or (T,) if named in PER_TICK. arrays(), save and load (and load's
    # checks) follow this table.
    OPTIONAL_GROUPS = {
        "task": (TASK_ARRAYS, "task_labels"),
        "adaptive": (("pi_hat",), "parameter_names"),
        "elastic": (ELASTIC_ARRAYS, None),
        "robot": (ROBOT_ARRAYS, None),
    }
    PER_TICK = ("t", "V", "loop_time", "success_rate")  # one value per tick, (T,)

    def arrays(self) -> dict:
        """Every logged array by name, the optional groups (task space, adaptive,
        elastic, robot: OPTIONAL_GROUPS) included when present."""
        out = {k: getattr(self, k) for k in self.ARRAYS}
        for names, _ in self.OPTIONAL_GROUPS.values():
            if getattr(self, names[0]) is not None:
                out.update({k: getattr(self, k) for k in names})
        return out

    @property
    def q_err(self) -> np.ndarray:
        return self.q - self.q_des

    @property
    def qd_err(self) -> np.ndarray:
        return self.qd - self.qd_des

    @property
    def metrics(self) -> dict:
        """RMS and maximum of ||q_err|| and ||qd_err|| (Euclidean over joints), per
        joint too, torque peaks, saturation, V at the start and end.

        Computed from the logged ticks: with log_every = N that is every N-th
        tick and the last one (or the failure tick), so a peak between logged
        ticks can be missed; "ticks" counts the logged rows. saturated_ticks
        counts every control tick of the run.

        Adaptive runs (pi_hat logged) add adaptation_steps (the law's steps tried:
        per tick one per adapted block, natural law, or one, gradient law),
        frozen_steps (those not taken: AdaptiveGTC.frozen_steps, 0 for sane gains)
        and adapting: False when the estimate never moved over the logged ticks (in
        a dead zone never left, or every step frozen) or most of its steps froze
        (frozen_steps > adaptation_steps / 2: the law stopped, whatever its first
        steps did). A sweep should count a point with adapting False (or any
        frozen step: a gain beyond what dt resolves) as not a working adaptive
        controller."""
        e, ed = self.q_err, self.qd_err
        ne, ned = np.linalg.norm(e, axis=1), np.linalg.norm(ed, axis=1)
        rms = lambda x: float(np.sqrt(np.mean(x**2))) if x.size else math.nan
        return {
            "rms_q_err": rms(ne),
            "max_q_err": float(ne.max()) if ne.size else math.nan,
            "rms_qd_err": rms(ned),
            "max_qd_err": float(ned.max()) if ned.size else math.nan,
            "rms_q_err_per_joint": np.sqrt(np.mean(e**2, axis=0)).tolist(),
            "max_q_err_per_joint": np.abs(e).max(axis=0).tolist() if e.size else [],
            "rms_qd_err_per_joint": np.sqrt(np.mean(ed**2, axis=0)).tolist(),
            "tau_peak_per_joint": np.abs(self.tau_applied).max(axis=0).tolist() if e.size else [],
            "saturated_ticks": int(self.saturated_ticks),
            "V_start": float(self.V[0]) if self.V.size else math.nan,
            "V_end": float(self.V[-1]) if self.V.size else math.nan,
            "ticks": int(self.t.size),
            "log_every": int(self.log_every),
            "success": bool(self.success),
            **(self._task_metrics() if self.x is not None else {}),
            **(self._adaptive_metrics() if self.pi_hat is not None else {}),
        }

    def _adaptive_metrics(self) -> dict:
        tried, frozen = self.adaptation_steps or (0, 0)
        return {"adaptation_steps": int(tried), "frozen_steps": int(frozen),
                "adapting": _adapting(self.pi_hat, tried, frozen)}

    def _task_metrics(self) -> dict:
        labels = list(self.task_labels)
        pos = [i for i, l in enumerate(labels) if l in ("x", "y", "z")]
        ori = [i for i, l in enumerate(labels) if l in ("yaw", "pitch", "roll")]
        out = {}
        for name, idx, unit in (("position", pos, "m"), ("orientation", ori, "rad")):
            if idx:
                e = np.linalg.norm(self.x_err[:, idx], axis=1)
                out[f"rms_{name}_err"] = float(np.sqrt(np.mean(e**2)))
                out[f"max_{name}_err"] = float(e.max())
                out[f"final_{name}_err"] = float(e[-1])
        return out

    def summary(self) -> str:
        m = self.metrics
        lines = [
            f"{self.name}: {'ok' if self.success else 'FAILED: ' + self.message}",
            f"  {m['ticks']} ticks ({self.t[-1] if self.t.size else 0:.3f} s)"
            + (f", every {self.log_every}th tick logged" if self.log_every > 1 else ""),
        ]
        if self.x is not None:  # task space: the task errors
            for name, unit in (("position", "m"), ("orientation", "rad")):
                if f"rms_{name}_err" in m:
                    lines.append(f"  {name} error  RMS {m[f'rms_{name}_err']:.3e} {unit}  max {m[f'max_{name}_err']:.3e} {unit}"
                                 f"  final {m[f'final_{name}_err']:.3e} {unit}")
        else:
            lines += [f"  ||q_err||  RMS {m['rms_q_err']:.3e} rad    max {m['max_q_err']:.3e} rad",
                      f"  ||qd_err|| RMS {m['rms_qd_err']:.3e} rad/s  max {m['max_qd_err']:.3e} rad/s"]
        lines += [
            "  torque peaks [Nm]: " + ", ".join(f"{n} {v:.1f}" for n, v in zip(self.joint_names, m["tau_peak_per_joint"])),
            f"  saturated ticks: {m['saturated_ticks']}",
        ]
        return "\n".join(lines)

    def to_pandas(self):
        """A DataFrame (needs pandas), one row per logged tick. Columns: t; per
        joint q[a1], qd[a1], q_meas, qd_meas, q_des, qd_des,
        qdd_des, tau_cmd, tau_applied, tau_ext, tau_ext_hat, s (named by the
        joint names); q_err[a1] and qd_err[a1] for joint-space runs; x[y],
        xd, x_des, xd_des, x_err per task coordinate for task-space runs; V."""
        import pandas as pd

        return pd.DataFrame(self._columns())

    def _columns(self) -> dict:
        """Flat columns name -> (T,), in the order of to_pandas (also the CSV's)."""
        cols = {"t": self.t}
        per_joint = {k: v for k, v in self.arrays().items()
                     if k not in ("t", "V", "pi_hat", "loop_time", "success_rate") and k not in self.TASK_ARRAYS}
        if self.x is None:  # the task-space runs have x_err instead (q_des is not defined)
            per_joint.update(q_err=self.q_err, qd_err=self.qd_err)
        for name, arr in per_joint.items():
            for j, label in enumerate(self.joint_names):
                cols[f"{name}[{label}]"] = arr[:, j]
        if self.x is not None:
            for name in self.TASK_ARRAYS:
                for j, label in enumerate(self.task_labels):
                    cols[f"{name}[{label}]"] = getattr(self, name)[:, j]
        if self.pi_hat is not None:
            for j, label in enumerate(self.parameter_names):
                cols[f"pi_hat[{label}]"] = self.pi_hat[:, j]
        for name in ("loop_time", "success_rate"):
            if getattr(self, name) is not None:
                cols[name] = getattr(self, name)
        cols["V"] = self.V
        return cols

    # saving and loading -------------------------------------------------------

    FORMAT = "gtc-result-1"

    def _npz_fields(self) -> dict:
        """Everything a Result holds, as numpy arrays (no pickles): the arrays and the metadata."""
        meta = {
            "format": np.array(self.FORMAT), "gtc_version": np.array(_results_dir._version()),
            "joint_names": np.array(self.joint_names, dtype=str), "name": np.array(self.name),
            "message": np.array(self.message), "success": np.array(bool(self.success)),
            "saturated_ticks": np.array(int(self.saturated_ticks)),
            "saturated_ticks_per_joint": np.asarray(self.saturated_ticks_per_joint),
            "log_every": np.array(int(self.log_every)),
        }
        for _, labels in self.OPTIONAL_GROUPS.values():
            if labels is not None and getattr(self, labels) is not None:
                meta[labels] = np.array(getattr(self, labels), dtype=str)
        if self.adaptation_steps is not None:
            meta["adaptation_steps"] = np.array(self.adaptation_steps, dtype=np.int64)
        return dict(meta, **self.arrays())

    # the metadata of results.npz (besides the arrays): every one required by load
    _META = ("format", "gtc_version", "joint_names", "name", "message", "success", "saturated_ticks",
             "saturated_ticks_per_joint", "log_every")

    def _write(self, directory: Path, *, csv: bool = True, compress: bool = False, plot: bool = False,
               replay: Optional[dict] = None):
        """results.npz (every array and the metadata), results.csv, metrics.json
        (and result.png) into an existing folder."""
        (np.savez_compressed if compress else np.savez)(directory / "results.npz", **self._npz_fields())
        if csv:
            cols = self._columns()
            np.savetxt(directory / "results.csv", np.column_stack(list(cols.values())), delimiter=",",
                       header=",".join(cols), comments="")
        units = dict(self.UNITS, **(self.ELASTIC_UNITS if self.theta is not None else {}),
                     **(self.ROBOT_UNITS if self.tau_d is not None else {}))
        meta = dict(self.metrics, name=self.name, message=self.message, joint_names=list(self.joint_names), units=units)
        (directory / "metrics.json").write_text(json.dumps(meta, indent=2))
        save_replay_info(self.replay_info, directory)
        if self.hardware is not None:
            (directory / "hardware.json").write_text(json.dumps(self.hardware, indent=2))
        if self.hardware_log is not None:
            np.savez(directory / "hardware.npz", **self.hardware_log)
        if plot and self.t.size:
            self.plot(directory / "result.png")
        if replay is not None and self.t.size:
            self.replay(directory / "replay.html", **replay)

    def save(self, directory, *, plot: bool = False, replay: Optional[dict] = None) -> Path:
        """Write the results folder `directory`: results.npz (every array and the
        metadata, read back by Result.load), results.csv (the columns of
        to_pandas), metrics.json, robot.urdf + replay.json (what a 3D replay needs,
        when the robot has its URDF), with plot=True result.png, and with replay
        a dict of write_replay options (e.g. {"fps": 30}) replay.html.

        gtc replaces only what gtc wrote: a folder that does not exist or is
        empty is created, an earlier gtc results folder is replaced whole (all
        files together, in one swap), and a folder holding anything else is
        refused with ValueError (gtc._results_dir.ResultsDirError) naming it and
        its first foreign files; see gtc._results_dir. Returns the folder."""
        with _results_dir.writing(directory, "result", name="directory") as tmp:
            self._write(tmp, plot=plot, replay=replay)
        return Path(directory)

    @classmethod
    def load(cls, directory) -> "Result":
        """The Result saved in `directory` by Result.save (or one of the raw/
        folders of gtc reproduce): every array bit-identical, the metadata too.

        What it loads is checked: ValueError (one line naming the file) for a
        folder that is not a gtc result, an empty, truncated or damaged
        results.npz, a missing array or metadata entry, an optional group
        (OPTIONAL_GROUPS) in part, an array whose shape does not match t and the
        joints (or its group's labels), log_every < 1, or a broken replay.json."""
        path = Path(directory) / "results.npz"
        if not path.is_file():
            what = "does not exist" if not Path(directory).exists() else "is not a gtc result folder (no results.npz)"
            raise ValueError(f"directory: '{directory}' {what}")
        data = _read_npz(path)
        if data.get("format", np.array("")).ndim != 0 or str(data.get("format", np.array("")).item()) != cls.FORMAT:
            raise ValueError(f"directory: '{path}' is not a gtc result saved by Result.save "
                             f"(expected format {cls.FORMAT!r}, got {str(data['format']) if 'format' in data else 'none'})")
        missing = [k for k in cls._META + cls.ARRAYS if k not in data]
        if missing:
            raise ValueError(f"directory: '{path}' is not a complete gtc result: no {', '.join(missing)}")

        def scalar(key, kind):
            v = data[key]
            if v.ndim != 0:
                raise ValueError(f"directory: '{path}' is not a valid gtc result: {key} has shape {v.shape}, expected a single value")
            try:
                return kind(v.item())
            except (TypeError, ValueError):
                raise ValueError(f"directory: '{path}' is not a valid gtc result: {key} = {v.item()!r} is not "
                                 f"a {kind.__name__}") from None

        def labels(key):
            v = data[key]
            if v.ndim != 1:
                raise ValueError(f"directory: '{path}' is not a valid gtc result: {key} has shape {v.shape}, expected a list")
            return tuple(str(x) for x in v)

        kw = {k: data[k] for k in cls.ARRAYS}
        kw.update(joint_names=labels("joint_names"), success=scalar("success", bool), message=scalar("message", str),
                  saturated_ticks=scalar("saturated_ticks", int), saturated_ticks_per_joint=data["saturated_ticks_per_joint"],
                  name=scalar("name", str), log_every=scalar("log_every", int))
        for group, (names, label) in cls.OPTIONAL_GROUPS.items():
            keys = names + ((label,) if label else ())
            present = [k for k in keys if k in data]
            if present and len(present) != len(keys):
                raise ValueError(f"directory: '{path}' is not a complete gtc result: its {group} arrays are in part "
                                 f"(no {', '.join(k for k in keys if k not in data)})")
            kw.update({k: data.get(k) for k in names})
            if label:
                kw[label] = labels(label) if present else None
        steps = data.get("adaptation_steps")
        if steps is not None and steps.shape != (2,):
            raise ValueError(f"directory: '{path}' is not a valid gtc result: adaptation_steps has shape {steps.shape}, "
                             "expected (2,) (tried, frozen)")
        kw["adaptation_steps"] = None if steps is None else tuple(int(x) for x in steps)
        result = cls(**kw, replay_info=load_replay_info(directory), **_load_hardware(Path(directory)))
        result._check_loaded(path)
        return result

    def _check_loaded(self, path: Path) -> None:
        """The shapes and values a loaded Result must have (load's docstring)."""
        def bad(what):
            return ValueError(f"directory: '{path}' is not a valid gtc result: {what}")

        if self.log_every < 1:
            raise bad(f"log_every = {self.log_every}, expected a whole number >= 1")
        if self.t.ndim != 1:
            raise bad(f"t has shape {self.t.shape}, expected (T,)")
        T, n = self.t.size, len(self.joint_names)
        if np.shape(self.saturated_ticks_per_joint) != (n,):
            raise bad(f"saturated_ticks_per_joint has shape {np.shape(self.saturated_ticks_per_joint)}, "
                      f"expected ({n},) (one per joint name)")
        width = {k: n for k in self.ARRAYS}
        for names, label in self.OPTIONAL_GROUPS.values():
            width.update({k: n if label is None else len(getattr(self, label) or ()) for k in names})
        width.update({k: None for k in self.PER_TICK})
        for k, a in self.arrays().items():
            expected = (T,) if width.get(k, n) is None else (T, width.get(k, n))
            if not isinstance(a, np.ndarray) or a.dtype.kind not in "fiub":
                raise bad(f"{k} is not an array of numbers (dtype {getattr(a, 'dtype', type(a).__name__)})")
            if a.shape != expected:
                raise bad(f"{k} has shape {a.shape}, expected {expected} ({T} ticks in t"
                          + (f", {expected[1]} columns" if len(expected) > 1 else "") + ")")

    def replay(self, path, **options):
        """A self-contained 3D replay page (HTML) of this run; options as
        gtc.viz.replay.write_replay (title, fps, ...). Needs meshcat."""
        from ..viz.replay import write_replay

        return write_replay(self, path, **options)

    def plot(self, path=None):
        """Errors, torques and V over time (matplotlib); saved to `path` if given."""
        from ..viz.plots import plot_result

        return plot_result(self, path)


def _torque_limits(spec, plant_robot: Robot) -> np.ndarray:
    """The plant's saturation [Nm], (nv,): True = the URDF's effort limits, False/None = none (empty)."""
    if spec.torque_limits is True:
        return plant_robot.torque_limit
    if spec.torque_limits is False or spec.torque_limits is None:
        return np.zeros(0)
    return _positive("torque_limits", spec.torque_limits, plant_robot.nv)


def _plant_core(scenario: Scenario, plant_robot: Robot, q0: np.ndarray):
    spec = scenario.plant
    if spec.model == "elastic":
        return _elastic_core(scenario, plant_robot, q0)
    n = plant_robot.nv
    fr = spec.friction
    limits = _torque_limits(spec, plant_robot)
    m = spec.measurement
    return _core.Plant(
        plant_robot._core,
        float(scenario.dt),
        int(spec.substeps),
        INTEGRATORS.index(spec.integrator),
        np.zeros(0) if fr is None else _nonneg("friction.viscous", fr.viscous, n),
        np.zeros(0) if fr is None else _nonneg("friction.coulomb", fr.coulomb, n),
        0.01 if fr is None else float(fr.velocity_scale),
        limits,
        float(m.q_noise_std),
        float(m.qd_noise_std),
        VELOCITY_SENSORS.index(m.velocity),
        float(m.velocity_cutoff),
        int(m.delay_ticks),
        springs(plant_robot, scenario.disturbances, q0),
        int(scenario.seed),
        forward_dynamics=FORWARD_DYNAMICS.index(spec.forward_dynamics),
    )


def _elastic_core(scenario: Scenario, plant_robot: Robot, q0: np.ndarray):
    """gtc::ElasticPlant: the rigid plant's options plus the elastic joints."""
    spec = scenario.plant
    n = plant_robot.nv
    ej = spec.elastic_joints(plant_robot)
    arrays = ej.arrays(n)
    fr = spec.friction
    vs = 0.01 if fr is None else float(fr.velocity_scale)
    mf = ej.motor_friction
    if mf is not None and fr is not None and float(mf.velocity_scale) != vs:
        raise ValueError(f"elastic.motor_friction.velocity_scale: expected the link friction's {vs} (one tanh width "
                         f"for both), got {mf.velocity_scale}")
    if mf is not None:
        vs = float(mf.velocity_scale)
    limits = _torque_limits(spec, plant_robot)
    m = spec.measurement
    return _core.ElasticPlant(
        plant_robot._core, float(scenario.dt),
        np.zeros(0) if fr is None else _nonneg("friction.viscous", fr.viscous, n),
        np.zeros(0) if fr is None else _nonneg("friction.coulomb", fr.coulomb, n),
        vs, limits, float(m.q_noise_std), float(m.qd_noise_std), VELOCITY_SENSORS.index(m.velocity),
        float(m.velocity_cutoff), int(m.delay_ticks), springs(plant_robot, scenario.disturbances, q0),
        int(scenario.seed),
        arrays["stiffness"], arrays["damping"], arrays["motor_inertia"], arrays["motor_viscous"],
        arrays["motor_coulomb"], arrays["shaped_inertia"], arrays["torque_damping"],
        float(ej.torque_rate), float(ej.torque_noise_std), TORQUE_DERIVATIVES.index(ej.torque_derivative),
        float(ej.torque_derivative_cutoff), POSITION_SENSORS.index(ej.position_sensor), int(ej.encoder_counts),
        arrays["gear_ratio"], ELASTIC_INTEGRATORS.index(ej.integrator), int(ej.substeps), float(ej.max_step_omega),
    )


def _python_torque(controller) -> Callable:
    if hasattr(controller, "torque"):
        return lambda t, q, qd, qr, qdr, qddr: controller.torque(q, qd, qr, qdr, qddr, **({"t": t} if isinstance(controller, GTC) else {}))
    if callable(controller):
        return controller
    raise ValueError(
        f"controller: expected a gtc controller, an object with torque(q, qd, q_des, qd_des, qdd_des) or a callable, got {type(controller).__name__}"
    )


# memory --------------------------------------------------------------------------

MEMORY_FRACTION = 0.5  # the default memory limit: this fraction of the physical memory
_SAMPLE_CHUNK = 1 << 16  # ticks per call of trajectory.sample on long runs


def _ticks(sc: Scenario) -> int:
    return int(round(sc.duration / sc.dt))


def _logged_ticks(ticks: int, log_every: int) -> int:
    """Rows of a log that keeps every N-th tick and the last one (gtc::loggedTicks)."""
    return -(-ticks // log_every) + (1 if (ticks - 1) % log_every else 0)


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
    import warnings

    from ..analysis import tuning

    ctrl = scenario.controller
    if not isinstance(ctrl, GTC):
        return None
    robot = scenario.plant.plant_robot(scenario.robot) if plant_robot is None else plant_robot
    delay = int(scenario.plant.measurement.delay_ticks)
    # the check's work grows with the delay: a check that would take long is skipped, said so
    steps = ""
    if scenario.plant.model == "elastic":
        inner = max(1, int(round(scenario.plant.elastic_joints(robot).torque_rate * scenario.dt)))
        work = tuning._elastic_work(robot.nv, 1, delay, inner)
        steps = f" and {inner} torque-loop steps per period"
    else:
        work = tuning._rigid_work(robot.nv, SAMPLED_DATA_SAMPLES, delay)
    if work > tuning.SAMPLED_DATA_WORK_LIMIT:
        warnings.warn(
            f"{scenario.name}: the gains are not checked before the run (tuning.sampled_data_margin): with {delay} ticks of "
            f"delay{steps} the check needs about {work:.3g} operations, above tuning.SAMPLED_DATA_WORK_LIMIT = "
            f"{tuning.SAMPLED_DATA_WORK_LIMIT:.3g}; simulate(..., check_gains=False) skips it without this warning",
            SampledDataWarning, stacklevel=3)
        return None
    if scenario.plant.model == "elastic":
        return _check_sampled_data_elastic(scenario, robot, delay)
    check = tuning.sampled_data_margin(robot, ctrl.H, ctrl.Omega, scenario.dt, K=ctrl.K, delay_ticks=delay,
                                       samples=SAMPLED_DATA_SAMPLES, warn=False)
    q0 = scenario.trajectory.sample(np.zeros(1))[0][0] if scenario.q0 is None else np.asarray(scenario.q0, dtype=float)
    stiff = ctrl.K + np.diag(tuning._H_matrix(robot, ctrl.H, q0)) * ctrl.Omega > 0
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
    import warnings

    from ..analysis import tuning

    ctrl, m = scenario.controller, scenario.plant.measurement
    q0 = scenario.trajectory.sample(np.zeros(1))[0][0] if scenario.q0 is None else np.asarray(scenario.q0, dtype=float)
    check = tuning.sampled_data_margin(scenario.robot, ctrl.H, ctrl.Omega, scenario.dt, K=ctrl.K, delay_ticks=delay, warn=False,
                                       plant="elastic", elastic=scenario.plant.elastic_joints(plant_robot), plant_robot=plant_robot,
                                       velocity="filtered_difference" if m.velocity == "filtered_difference" else "true",
                                       velocity_cutoff=m.velocity_cutoff, q=q0)
    stiff = ctrl.K + np.diag(tuning._H_matrix(scenario.robot, ctrl.H, q0)) * ctrl.Omega > 0
    bad = (check.radius >= 1.0) & stiff
    if np.any(bad):
        j = int(np.argmax(np.where(bad, check.radius, -np.inf)))
        warnings.warn(
            f"{scenario.name}: the sampled loop is predicted unstable on the elastic plant (tuning.sampled_data_margin, "
            f"plant='elastic'): on joint {scenario.robot.joint_names[j]} the lifted loop's spectral radius is "
            f"{check.radius[j]:.4g} (1 diverges) at dt = {scenario.dt:g} s, delay {delay} ticks: lower the gains on that joint",
            SampledDataWarning, stacklevel=4)
    return check


def simulate(scenario: Scenario, *, raise_on_failure: bool = True, memory_limit: Optional[float] = None,
             check_gains: bool = True) -> Result:
    """Run one rollout (see module docstring). A stopped run raises
    SimulationError with the partial Result, unless raise_on_failure=False.

    memory_limit [bytes]: a run whose memory_estimate exceeds it is refused
    before anything is allocated (ValueError with the duration, dt, ticks and
    memory); default: half the physical memory (MEMORY_FRACTION).
    Before the run, for the GTC family, check_sampled_data() warns
    (SampledDataWarning) when the gains are predicted unstable at the scenario's
    dt and delay, e.g. the paper's gains on a plant without rotor inertia;
    check_gains=False skips that check (a few ms)."""
    sc = scenario
    robot = sc.robot
    n = robot.nv
    check_memory(sc, memory_limit)
    T = _ticks(sc)
    t = np.arange(T) * sc.dt
    q_des, qd_des, qdd_des = _sample(sc.trajectory, t, n)
    from ..control.task import TaskGTC

    task = isinstance(sc.controller, TaskGTC)
    if task and sc.q0 is None:
        raise ValueError("q0: required for a task-space scenario (the joint configuration at the start)")
    q0 = q_des[0].copy() if sc.q0 is None else np.asarray(sc.q0, dtype=float)
    qd0 = (np.zeros(n) if task else qd_des[0].copy()) if sc.qd0 is None else np.asarray(sc.qd0, dtype=float)
    plant_robot = sc.plant.plant_robot(robot)
    if plant_robot.nv != n:
        raise ValueError(f"plant.robot: expected {n} joints like the controller's model, got {plant_robot.nv}")
    # the core plant first: it checks its options and estimates its work per tick (the elastic
    # plant's torque-loop periods times substeps, gtc::kMaxStepsPerTick) before a check or the run costs time
    plant = None if sc.plant.engine == "mujoco" else _plant_core(sc, plant_robot, q0)
    if check_gains:
        check_sampled_data(sc, plant_robot)
    tau_ext = np.ascontiguousarray(joint_torque_table(plant_robot, sc.disturbances, t))

    observer = None if sc.observer_gain is None else MomentumObserver(robot, gain=sc.observer_gain, dt=sc.dt)
    if isinstance(sc.controller, AdaptiveGTC):
        # an adaptive run starts from the initial estimate and steps at the control period
        if sc.controller.dt != sc.dt:
            raise ValueError(f"controller.dt: expected the scenario's dt = {sc.dt} s (one adaptation step per tick), got {sc.controller.dt}")
        sc.controller.reset()
    if sc.plant.engine == "mujoco":
        from .mujoco_plant import MujocoPlant

        plant = MujocoPlant(sc, plant_robot)
        plant.reset(q0, qd0)
        log = _python_rollout(sc, plant, observer, q_des, qd_des, qdd_des, tau_ext)
    else:
        plant.reset(q0, qd0)
        native = isinstance(sc.controller, (GTC, _Baseline, TaskGTC, AdaptiveGTC)) and sc.controller.robot is robot
        native = native and not (isinstance(sc.controller, GTC) and sc.controller._beta_fn is not None)
        if native:
            log = _core.rollout(
                plant, sc.controller._core, None if observer is None else observer._core,
                q_des, qd_des, qdd_des, tau_ext, float(sc.max_error), bool(sc.log_lyapunov), int(sc.log_every),
            )
        else:
            log = _python_rollout(sc, plant, observer, q_des, qd_des, qdd_des, tau_ext)
    if task:
        log = _task_log(sc.controller, log)
    log = dict(log, replay_info=_replay_info(sc, plant_robot, q0))
    if isinstance(sc.controller, AdaptiveGTC):
        log = dict(log, parameter_names=tuple(sc.controller.parameter_names))
        if "frozen_steps" not in log:  # the Python loop stepped the controller itself (reset above)
            log.update(frozen_steps=sc.controller.frozen_steps, adaptation_steps=sc.controller.adaptation_steps)
        log["adaptation_steps"] = (int(log["adaptation_steps"]), int(log.pop("frozen_steps")))
        log = _diverged_estimate(log, sc.dt)
        _warn_frozen(sc, log)
    return _result(sc, log, raise_on_failure)


def _warn_frozen(sc: Scenario, log: dict) -> None:
    """AdaptationWarning when steps of the law were not taken (frozen) in the run."""
    import warnings

    steps, frozen = log["adaptation_steps"]
    if frozen == 0:
        return
    ctrl = sc.controller
    every = "" if _adapting(log.get("pi_hat"), steps, frozen) else \
        "; the law does not adapt (Result.metrics['adapting'] is False)"
    warnings.warn(
        f"{sc.name}: {frozen} of the {ctrl.law} law's {steps} steps were not taken (frozen_steps; one step per adapted "
        f"block and tick){every}: a step freezes when the gain 1/gamma is so large for dt = {sc.dt:g} s that it would "
        f"leave the physically consistent cone (gamma = {_gains(ctrl.gamma)}): raise gamma",
        AdaptationWarning, stacklevel=3)


def _adapting(pi_hat, tried: int, frozen: int) -> bool:
    """The estimate moved over the logged ticks, and at most half of the law's steps froze."""
    moved = pi_hat is not None and len(pi_hat) > 0 and bool(np.any(pi_hat != pi_hat[0]))
    return moved and not frozen > tried / 2


def _gains(g: np.ndarray) -> str:
    return np.array2string(g, precision=4) if g.size > 1 else f"{float(g[0]):g}" if g.size else "none"


def _diverged_estimate(log: dict, dt: float) -> dict:
    """An adaptive run stopped by its own estimate: the core reports a controller
    error with a non-finite input (the estimate is an input of Y theta_hat); the
    detail then names the diverged parameter and the tick instead."""
    pi_hat = log.get("pi_hat")
    if log["failure"] != "controller error" or pi_hat is None or not len(pi_hat):
        return log
    bad = np.flatnonzero(~np.isfinite(pi_hat[-1]))  # the estimate used at the failing tick
    if not bad.size:
        return log
    names = log["parameter_names"]
    tick = int(round(log["failure_time"] / dt))
    i = int(bad[0])
    detail = (f"the adaptive estimate diverged: pi_hat[{i}] ({names[i]}) = {pi_hat[-1, i]} at tick {tick}"
              + (f" ({bad.size} parameters not finite)" if bad.size > 1 else "")
              + "; a smaller adaptation gain, bounds or sigma keep it finite")
    return dict(log, failure_detail=detail)


def _task_log(ctrl, log: dict) -> dict:
    """Task coordinates of every tick; the joint references are not defined."""
    k = int(log["ticks"])
    x = np.zeros((k, ctrl.m))
    xd = np.zeros((k, ctrl.m))
    for i in range(k):
        x[i], xd[i] = ctrl.task_state(log["q"][i], log["qd"][i])
    log = dict(log)
    log["x"], log["xd"] = x, xd
    log["x_des"], log["xd_des"] = log["q_des"][:k].copy(), log["qd_des"][:k].copy()
    log["x_err"] = ctrl.task_error(x, log["x_des"])
    log["task_labels"] = tuple(ctrl.labels)
    nan = np.full_like(log["q_des"], np.nan)
    log["q_des"], log["qd_des"], log["qdd_des"] = nan, nan.copy(), nan.copy()
    return log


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


def _result(sc: Scenario, log: dict, raise_on_failure: bool) -> Result:
    names = tuple(sc.robot.joint_names)
    failure = log["failure"]
    if failure == "none":
        message = ""
    else:
        joint = log["failure_joint"]
        where = f" on joint {names[joint]} (index {joint}), value {log['failure_value']:.6g}" if joint >= 0 else ""
        detail = log.get("failure_detail", "")
        message = f"{failure} at t = {log['failure_time']:.4f} s{where}" + (f": {detail}" if detail else "")
    res = Result(
        **{k: np.asarray(log[k]) for k in Result.ARRAYS},
        joint_names=names,
        success=failure == "none",
        message=message,
        saturated_ticks=int(log["saturated_ticks"]),
        saturated_ticks_per_joint=np.asarray(log["saturated_ticks_per_joint"]),
        name=sc.name,
        **{k: log.get(k) for k in ("x", "xd", "x_des", "xd_des", "x_err", "task_labels", "replay_info", "pi_hat",
                                   "parameter_names", "adaptation_steps")},
        log_every=int(sc.log_every),
        **{k: None if log.get(k) is None else np.asarray(log[k]) for k in Result.ELASTIC_ARRAYS},
    )
    if failure != "none" and raise_on_failure:
        raise SimulationError(f"{sc.name}: {message}", res)
    return res


# replay information (robot.urdf + replay.json in a result folder) ----------------------


def _replay_info(sc: Scenario, plant_robot: Robot, q0: np.ndarray) -> Optional[dict]:
    """The controller's robot and the disturbances as plain data (push anchors resolved
    at q0 as the plant does); None for a robot without its URDF text."""
    from .disturbances import FramePush, Pulse, Ramp, Step

    robot = sc.robot
    if robot.urdf is None:
        return None
    args = robot._build_args
    pushes, torques = [], []
    for d in sc.disturbances:
        if isinstance(d, FramePush):
            anchor = plant_robot.frame_position(q0, d.frame) if d.anchor is None else np.asarray(d.anchor, dtype=float)
            pushes.append(dict(frame=d.frame, force=[float(x) for x in d.force], stiffness=float(d.stiffness),
                               damping=float(d.damping), anchor=[float(x) for x in anchor], t_start=float(d.t_start),
                               t_end=float(d.t_end), shape=d.shape, rise=float(d.rise)))
        elif isinstance(d, (Step, Ramp, Pulse)):
            item = {k: getattr(d, k) for k in d.__dataclass_fields__}
            item["joint"] = item["joint"] if isinstance(item["joint"], str) else int(item["joint"])
            torques.append(dict(item, type=type(d).__name__))
    return {"robot": {"urdf": robot.urdf, "locked_joints": list(args.get("locked_joints", ())),
                      "locked_positions": list(args.get("locked_positions", ()) or ()), "ee_frame": args.get("ee_frame"),
                      "source": robot.source},
            "pushes": pushes, "joint_torques": torques}


def save_replay_info(info: Optional[dict], directory) -> None:
    """robot.urdf and replay.json (the rest) in `directory`; nothing for None."""
    if info is None:
        return
    directory = Path(directory)
    (directory / "robot.urdf").write_text(info["robot"]["urdf"])
    rest = dict(info, robot={k: v for k, v in info["robot"].items() if k != "urdf"})
    (directory / "replay.json").write_text(json.dumps(rest, indent=2))


def _load_hardware(directory: Path) -> dict:
    """hardware.json and hardware.npz of a robot run (None each if absent)."""
    out = {"hardware": None, "hardware_log": None}
    if (directory / "hardware.json").is_file():
        try:
            out["hardware"] = json.loads((directory / "hardware.json").read_text())
        except ValueError as e:
            raise ValueError(f"directory: '{directory / 'hardware.json'}' is not valid JSON: {e}") from None
    if (directory / "hardware.npz").is_file():
        try:
            with np.load(directory / "hardware.npz", allow_pickle=False) as z:
                out["hardware_log"] = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError) as e:
            raise ValueError(f"directory: '{directory / 'hardware.npz'}' is not a readable gtc robot log: {e}") from None
    return out


def load_replay_info(directory) -> Optional[dict]:
    """What save_replay_info wrote, or None if the folder has no replay.json;
    ValueError naming the file for one that cannot be read back."""
    directory = Path(directory)
    path = directory / "replay.json"
    if not path.is_file():
        return None
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"directory: '{path}' is not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"directory: '{path}' cannot be read ({getattr(e, 'strerror', None) or e})") from None
    if not isinstance(info, dict) or not isinstance(info.get("robot"), dict):
        raise ValueError(f"directory: '{path}' is not a gtc replay file (expected an object with 'robot')")
    try:
        info["robot"]["urdf"] = (directory / "robot.urdf").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"directory: '{directory / 'robot.urdf'}' cannot be read (replay.json needs it): "
                         f"{getattr(e, 'strerror', None) or e}") from None
    return info


def _read_npz(path: Path) -> dict:
    """Every entry of an npz archive (no pickles); ValueError naming the file for one
    that is empty, truncated, damaged or not an npz archive at all."""
    import zipfile
    import zlib

    try:
        if path.stat().st_size == 0:
            raise ValueError(f"directory: '{path}' is not a readable gtc result: the file is empty")
        with open(path, "rb") as f:
            head = f.read(4)
        if head != b"PK\x03\x04":  # numpy would try a pickle (and advise allow_pickle) or a bare .npy
            raise ValueError(f"directory: '{path}' is not a readable gtc result: not an npz archive")
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        other = [k for k, v in data.items() if not isinstance(v, np.ndarray)]
        if other:
            raise ValueError(f"directory: '{path}' is not a readable gtc result: entry {other[0]!r} is not a numpy array")
        return data
    except ValueError as e:
        if str(e).startswith("directory: "):
            raise
        raise ValueError(f"directory: '{path}' is not a readable gtc result: a damaged entry ({_first_words(e)})") from None
    except (zipfile.BadZipFile, EOFError, zlib.error) as e:
        raise ValueError(f"directory: '{path}' is not a readable gtc result: a truncated or damaged npz archive "
                         f"({type(e).__name__})") from None
    except OSError as e:
        raise ValueError(f"directory: '{path}' is not a readable gtc result: {e.strerror or e}") from None


def _first_words(e: Exception) -> str:
    """An exception's message cut to its first sentence (numpy's advice left out)."""
    text = str(e).split(". ")[0].splitlines()[0] if str(e) else type(e).__name__
    return text if "allow_pickle" not in text else "it holds a pickled object"
