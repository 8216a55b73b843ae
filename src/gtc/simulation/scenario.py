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

The module holds Scenario, simulate and the C++ plants' set-up; the rest of a run
is beside it: Result and its folder in gtc.simulation.result, the Python rollout in
gtc.simulation.rollout, the memory and sampled-data checks before a run in
gtc.simulation.precheck (on gtc.simulation.sampled_data). Their names are
importable from here as before.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

import numpy as np

from .. import _checks, _core
from ..control.adaptive import AdaptiveGTC
from ..control.joint import GTC, _Baseline
from ..control.observer import MomentumObserver
from ..control.trajectory import Trajectory
from ..models.robot import Robot
from .disturbances import joint_torque_table, springs
from .plant import (ELASTIC_INTEGRATORS, FORWARD_DYNAMICS, INTEGRATORS, POSITION_SENSORS, TORQUE_DERIVATIVES,
                    VELOCITY_SENSORS, PlantSpec, _nonneg, _positive)
# the parts of a run in their own modules, importable from here as before
from .precheck import (MEMORY_FRACTION, SAMPLED_DATA_SAMPLES, SampledDataWarning,  # noqa: F401
                       _check_sampled_data_elastic, _size, _ticks, check_memory, check_sampled_data,
                       default_memory_limit, memory_estimate, physical_memory)
from .result import (Result, _adapting, _first_words, _load_hardware, _read_npz, load_replay_info,  # noqa: F401
                     save_replay_info)
from .rollout import _SAMPLE_CHUNK, _logged_ticks, _python_rollout, _python_torque, _sample  # noqa: F401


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
