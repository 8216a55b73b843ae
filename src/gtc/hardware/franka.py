"""GTC on a Franka FR3 through Franka's official client, pylibfranka, at the robot's 1 kHz.

    result = gtc.run(scenario, robot_ip="172.16.0.2")     # or: gtc run SCENARIO.toml --robot-ip IP --out DIR

Any joint-space controller of gtc (GTC, PD+, Slotine-Li, the adaptive laws,
the baselines) tracks the scenario's trajectory on the robot, with the momentum
observer's estimate of the external torque in the log. The robot's Result is a
folder like `gtc simulate`'s.

What it sends. FCI applies tau_c = tau_d + g_robot(q) (+ its friction
compensation on the real arm), so the loop sends the law without gravity:

    tau_d = tau_law(q, qd, q_des, qd_des, qdd_des) - g_model(q)  [+ virtual joint torques]

with g_model the controller's own model, so that the law's gravity is the
robot's (for the adaptive laws: g_robot + g(pi_hat) - g(pi_0)). Every command
passes gtc.hardware.command.CommandFilter: finite, |tau_d| <= torque_limits,
|tau_d - tau_J_d| <= max_torque_rate dt, tau_d = 0 at the first tick.

When it moves. The loop is paced by readOnce (the robot's 1 kHz) and timed by
the robot's clock (the Duration readOnce returns; lost packets advance it by
more than one tick), never the wall clock. Three phases:
  1. move: from the measured pose to the trajectory's start, a minimum-jerk
     move at a peak joint speed of start_speed (refused beyond
     max_start_distance); the same controller tracks it;
  2. track: the scenario's trajectory for its duration (logged as the Result);
  3. ramp-down: hold the last reference, fade the command to a pure damping
     -D qd over ramp_down seconds, then motion_finished.

When it stops. At the end of the trajectory; on Ctrl-C (the ramp-down from
the pose where it was; a second Ctrl-C stops sending, and the robot stops
itself); on a law error or a non-finite command (the ramp-down with the damping
alone: the law is not called again); when the robot leaves Move, reports an
error or a reflex, or the connection is lost (libfranka raises: no command can
be sent any more). Each is one line in Result.message and the log up to that
tick is kept. automatic_error_recovery() runs only with recover = true.

What it logs. The loop itself runs the law and the command filter alone; s, V
and the observer (which feed nothing back) are computed from the log after the
run, to the same values. Per tick of the track phase, the Result's arrays (q, qd as
measured, q_des..., tau_cmd = the law with gravity, tau_applied = tau_J, the
measured joint torque) and the robot's: tau_d (sent), tau_J_d (the robot's
record of the last command), loop_time (read -> write, our own cost),
success_rate; every phase in hardware_log; the start-up model check, the
filter's counts, loop-time percentiles, lost ticks and versions in hardware.
"""

from __future__ import annotations

import ipaddress
import math
import os
import signal
import socket
import threading
import time
import warnings
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..control.adaptive import AdaptiveGTC
from ..control.joint import GTC, InertiaScaled
from ..control.task import TaskGTC
from ..control.trajectory import check_limits
from ..simulation.disturbances import FramePush, joint_torque_table
from ..simulation.scenario import Result, Scenario, _replay_info, _sample
from .command import CommandFilter
from .spec import FrankaSpec

DT = 1e-3  # the FR3's control period [s]
PHASES = ("move", "track", "ramp")
# the damping of the ramp-down when the controller has no H or D [Nms/rad]
RAMP_DAMPING = (10.0, 10.0, 10.0, 10.0, 3.0, 3.0, 1.0)
MIN_MOVE_TIME = 0.5  # [s]: the shortest move to the start


class RobotRunError(RuntimeError):
    """A robot run that could not start or did not finish; `.result` is the log
    up to where it stopped (None if it never started)."""

    def __init__(self, message: str, result: Optional[Result] = None):
        super().__init__(message)
        self.result = result


class RealtimeWarning(UserWarning):
    """The loop runs without real-time scheduling (libfranka's RealtimeConfig.kIgnore)."""


def _client():
    try:
        import pylibfranka
    except ImportError as e:
        raise RobotRunError(f"pylibfranka: cannot import Franka's client ({e}); pip install 'gtc[franka]'") from None
    return pylibfranka


def is_loopback(host: str) -> bool:
    """Whether `host` (a name or an address) is this machine (127.0.0.0/8, ::1)."""
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        try:
            return all(ipaddress.ip_address(a[4][0]).is_loopback for a in socket.getaddrinfo(host, None))
        except OSError:
            return False


def realtime_capabilities() -> list:
    """What this machine lacks for libfranka's kEnforce (empty: nothing found missing)."""
    lacks = []
    flag = Path("/sys/kernel/realtime")
    rt = "PREEMPT_RT" in os.uname().version or (flag.exists() and flag.read_text().strip() == "1")
    if not rt:
        lacks.append("a real-time kernel (PREEMPT_RT; `uname -v` shows no PREEMPT_RT)")
    try:
        lo = os.sched_get_priority_min(os.SCHED_FIFO)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(lo))
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (PermissionError, OSError, AttributeError):
        lacks.append("permission for SCHED_FIFO (a realtime group with rtprio 99 in /etc/security/limits.conf)")
    return lacks


def _realtime(pylibfranka, spec: FrankaSpec, ip: str):
    """libfranka's RealtimeConfig for this run, with the warning it deserves."""
    mode = spec.realtime
    if mode == "auto":
        mode = "ignore" if is_loopback(ip) else "enforce"
    if mode == "ignore":
        where = "a loopback address (a simulator)" if is_loopback(ip) else f"{ip}, which is not a loopback address"
        warnings.warn(f"realtime: the loop runs without real-time scheduling (kIgnore) against {where}"
                      + ("" if is_loopback(ip) else "; on a real arm expect communication_constraints_violation"),
                      RealtimeWarning, stacklevel=3)
        return pylibfranka.RealtimeConfig.kIgnore, "ignore"
    return pylibfranka.RealtimeConfig.kEnforce, "enforce"


def _connect(pylibfranka, ip: str, spec: FrankaSpec):
    config, mode = _realtime(pylibfranka, spec, ip)
    try:
        return pylibfranka.Robot(ip, config), mode
    except pylibfranka.RealtimeException as e:
        lacks = realtime_capabilities()
        raise RobotRunError(
            f"realtime: libfranka refused to run without real-time scheduling ({e}); this machine lacks "
            + ("; ".join(lacks) if lacks else "nothing gtc can see") + ". Set up the real-time kernel "
            "(Franka's FCI docs), or realtime = \"ignore\" (not for a real arm)") from None
    except Exception as e:  # NetworkException, IncompatibleVersionException, ...
        raise RobotRunError(f"robot_ip: cannot connect to a robot at {ip!r}: {type(e).__name__}: {e}") from None


# the model check -----------------------------------------------------------------------


def _gravity_state(state) -> tuple:
    """libfranka's Model evaluates gravity with the state's base acceleration
    O_ddP_O; a state that reports none (franky-sim sends zeros) gets earth's."""
    acc = np.asarray(state.O_ddP_O, dtype=float)
    if np.linalg.norm(acc) > 1.0:
        return state, ""
    state.O_ddP_O = [0.0, 0.0, -9.81]
    return state, "the robot reports no base acceleration (O_ddP_O = 0, as franky-sim does): its model's gravity evaluated with (0, 0, -9.81)"


def compare_models(robot, franka_model, state, spec: FrankaSpec) -> dict:
    """The controller's model against the robot at the measured pose (module
    docstring of gtc.hardware): gravity against tau_J at rest (a measurement,
    what actually holds the arm) and against the robot's own model; M(q) and
    C(q, qd) qd against the robot's model (no measurement of them exists at
    rest). The controller's armature is left out of M: the robot's model has none."""
    q = np.asarray(state.q, dtype=float)
    tau_rest = np.asarray(state.tau_J, dtype=float)
    rest_speed = float(np.max(np.abs(state.dq)))
    g_model = robot.gravity(q)
    state, note = _gravity_state(state)
    g_robot = np.asarray(franka_model.gravity(state), dtype=float)
    M_robot = np.asarray(franka_model.mass(state), dtype=float).reshape(7, 7, order="F")
    M_model = robot.mass_matrix(q) - np.diag(robot.armature)
    # C(q, qd) qd at a test velocity (the robot's Model reads dq from the state)
    qd_test = 0.5 * np.array([1, -1, 1, -1, 1, -1, 1.0])
    state.dq = list(qd_test)
    c_robot = np.asarray(franka_model.coriolis(state), dtype=float)
    c_model = robot.coriolis_matrix(q, qd_test) @ qd_test
    dg = g_model - tau_rest
    mass_rel = float(np.linalg.norm(M_model - M_robot) / np.linalg.norm(M_robot))
    cor_rel = float(np.linalg.norm(c_model - c_robot) / max(np.linalg.norm(c_robot), 1e-9))
    problems = []
    j = int(np.argmax(np.abs(dg)))
    if abs(dg[j]) > spec.gravity_tolerance:
        problems.append(f"gravity: g(q) of the model differs from tau_J at rest by {dg[j]:+.2f} Nm on joint {j + 1} "
                        f"(gravity_tolerance {spec.gravity_tolerance:g} Nm)")
    if mass_rel > spec.mass_tolerance:
        problems.append(f"mass matrix: ||M - M_robot|| / ||M_robot|| = {mass_rel:.3f} (mass_tolerance {spec.mass_tolerance:g})")
    if cor_rel > spec.mass_tolerance:
        problems.append(f"Coriolis: ||C qd - (C qd)_robot|| / ||(C qd)_robot|| = {cor_rel:.3f} at qd = 0.5 rad/s "
                        f"(mass_tolerance {spec.mass_tolerance:g})")
    return {
        "q": q.tolist(), "at_rest": rest_speed < 1e-2, "max_speed": rest_speed,
        "tau_J_rest": tau_rest.tolist(), "g_model": g_model.tolist(), "g_robot_model": g_robot.tolist(),
        "g_model_minus_tau_J": dg.tolist(), "g_robot_model_minus_tau_J": (g_robot - tau_rest).tolist(),
        "M_model_diag": np.diag(M_model).tolist(), "M_robot_diag": np.diag(M_robot).tolist(), "M_relative_difference": mass_rel,
        "coriolis_test_velocity": qd_test.tolist(), "coriolis_model": c_model.tolist(), "coriolis_robot": c_robot.tolist(),
        "coriolis_relative_difference": cor_rel, "armature": robot.armature.tolist(),
        "end_effector_mass": float(state.m_ee), "load_mass": float(state.m_load),
        "note": note, "problems": problems,
    }


def model_check_text(report: dict) -> str:
    """The model check as a few lines for a terminal."""
    f = lambda xs: " ".join(f"{x:+7.2f}" for x in xs)
    lines = [f"  model check at q = {np.round(report['q'], 3).tolist()} (end effector {report['end_effector_mass']:g} kg):",
             f"    g(q) - tau_J at rest [Nm]        {f(report['g_model_minus_tau_J'])}",
             f"    robot's g(q) - tau_J at rest     {f(report['g_robot_model_minus_tau_J'])}",
             f"    ||M - M_robot|| / ||M_robot||    {report['M_relative_difference']:.4f}"
             f"    C qd: {report['coriolis_relative_difference']:.4f}"]
    if report["note"]:
        lines.append(f"    ({report['note']})")
    if not report["at_rest"]:
        lines.append(f"    (the arm was moving at {report['max_speed']:.3g} rad/s: tau_J is not a rest measurement)")
    return "\n".join(lines)


# the plan ---------------------------------------------------------------------------------


def _damping(controller, n: int) -> np.ndarray:
    """The ramp-down's damping: the controller's diagonal H (or D), else RAMP_DAMPING."""
    H = getattr(controller, "H", None)  # as the controller validated it: a diagonal, a matrix or H = alpha M
    if H is not None and not isinstance(H, InertiaScaled):
        h = np.asarray(H, dtype=float)
        h = np.diag(h) if h.ndim == 2 else np.broadcast_to(h, (n,))
        if np.all(np.isfinite(h)) and np.all(h > 0):
            return h.copy()
    return np.asarray(RAMP_DAMPING[:n], dtype=float)


def _check_scenario(sc: Scenario):
    if sc.robot.nv != 7:
        raise ValueError(f"robot: expected the FR3's 7 joints, got a model with {sc.robot.nv}")
    if isinstance(sc.controller, TaskGTC):
        raise ValueError("controller: a robot run takes a joint-space controller (GTC, PD+, Slotine-Li, adaptive, "
                         "baselines); the task-space law runs in simulation only")
    if not hasattr(sc.controller, "torque") and not callable(sc.controller):
        raise ValueError(f"controller: expected a gtc controller or an object with torque(...), got {type(sc.controller).__name__}")
    if abs(sc.dt - DT) > 1e-12:
        raise ValueError(f"dt: the FR3 runs its control loop at 1 kHz: expected dt = 0.001 s, got {sc.dt:g} s")
    if sc.log_every != 1:
        raise ValueError(f"log_every: a robot run logs every tick, got log_every = {sc.log_every}")
    pushes = [d for d in sc.disturbances if isinstance(d, FramePush)]
    if pushes:
        raise ValueError("disturbances: a push is simulated physics; on a robot only joint torques (step, ramp, pulse) "
                         "are added to the command, as virtual external torques")


def _move(q0: np.ndarray, q1: np.ndarray, speed: float, ticks_dt: float):
    """A minimum-jerk move q0 -> q1 whose fastest joint peaks at `speed` [rad/s]
    (15/8 d / T), at least MIN_MOVE_TIME: (q, qd, qdd) per tick, (T, n) each."""
    d = q1 - q0
    T = max(MIN_MOVE_TIME, 1.875 * float(np.max(np.abs(d))) / speed)
    k = int(math.ceil(T / ticks_dt))
    u = np.clip(np.arange(k + 1) * ticks_dt / T, 0, 1)[:, None]
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    sd = (30 * u**2 - 60 * u**3 + 30 * u**4) / T
    sdd = (60 * u - 180 * u**2 + 120 * u**3) / T**2
    return q0 + d * s, d * sd, d * sdd


class _Interrupt:
    """SIGINT during the loop: the first sets a flag (the loop ramps down), a second raises."""

    def __init__(self):
        self.count = 0
        self._old = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        self.count += 1
        if self.count > 1:
            raise KeyboardInterrupt

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False


def _percentiles(x: np.ndarray) -> dict:
    if not x.size:
        return {"p50_us": math.nan, "p99_us": math.nan, "max_us": math.nan}
    return {"p50_us": float(np.percentile(x, 50) * 1e6), "p99_us": float(np.percentile(x, 99) * 1e6),
            "max_us": float(x.max() * 1e6)}


# the run ------------------------------------------------------------------------------------


def run(scenario: Scenario, *, robot_ip: Optional[str] = None, hardware: Optional[FrankaSpec] = None,
        progress: Optional[Callable[[str], None]] = None, raise_on_failure: bool = True, client=None) -> Result:
    """Run `scenario` on a Franka FR3 at `robot_ip` (module docstring); returns its Result.

    hardware: how (FrankaSpec); default the scenario's own [hardware] table, else
    FrankaSpec(). robot_ip overrides the spec's. progress: called with one-line
    messages (the model check, the plan). A run that stops before the end raises
    RobotRunError with the partial Result (`.result`), unless raise_on_failure=False;
    one that cannot start (bad input, no connection, the model check) raises
    RobotRunError or ValueError before anything moves. client: the robot's
    client module (default: pylibfranka; gtc.hardware.standin.client(...) is a
    robot that holds still, for a dry run or to measure the loop's own cost)."""
    sc = scenario
    spec = hardware if hardware is not None else (getattr(sc, "hardware", None) or FrankaSpec())
    if not isinstance(spec, FrankaSpec):
        raise ValueError(f"hardware: expected a gtc.hardware.FrankaSpec, got {type(spec).__name__}")
    ip = robot_ip if robot_ip is not None else spec.robot_ip
    if ip is None:
        raise ValueError("robot_ip: expected the robot's address (robot_ip = \"...\" in [hardware], or --robot-ip), got none")
    if not isinstance(ip, str) or not ip.strip():
        raise ValueError(f"robot_ip: expected a host name or IP address, got {ip!r}")
    _check_scenario(sc)
    say = progress or (lambda s: None)
    robot = sc.robot
    n = robot.nv
    T = int(round(sc.duration / DT))
    t_track = np.arange(T) * DT
    q_des, qd_des, qdd_des = _sample(sc.trajectory, t_track, n)
    if np.max(np.abs(qd_des[0])) > 1e-9:
        raise ValueError(f"trajectory: the robot starts at rest, but the trajectory starts at |qd_des(0)| = "
                         f"{np.max(np.abs(qd_des[0])):.3g} rad/s: give one that starts at rest")
    # the robot stops itself (a reflex) at its joint limits: refuse a trajectory that breaks
    # the model's position or velocity limits before anything connects
    broken = check_limits(robot, sc.trajectory, t_track, torque=False)
    if broken:
        raise ValueError(f"trajectory: breaks a limit of the robot model, {broken[0]}"
                         + (f" (and {len(broken) - 1} more)" if len(broken) > 1 else "")
                         + "; the robot would stop with a reflex there")
    tau_virtual = joint_torque_table(robot, sc.disturbances, t_track)
    flt = CommandFilter(spec.torque_limits, spec.max_torque_rate, DT)
    D = _damping(sc.controller, n)

    plf = _client() if client is None else client
    arm, realtime = _connect(plf, ip, spec)
    if spec.recover:
        try:
            arm.automatic_error_recovery()
        except Exception as e:
            raise RobotRunError(f"recover: automatic_error_recovery failed: {type(e).__name__}: {e}") from None
    state = arm.read_once()
    mode = str(state.robot_mode).split(".")[-1]
    if mode not in ("Idle", "Move"):
        errors = str(state.current_errors) or str(state.last_motion_errors)
        raise RobotRunError(f"robot: expected it Idle, found it in {mode} mode ({errors or 'no errors reported'}); "
                            "clear it in Desk, or set recover = true")
    q0 = np.asarray(state.q, dtype=float)

    # the model check, before anything moves
    report = compare_models(robot, arm.load_model(), state, spec)
    say(model_check_text(report))
    if report["problems"] and spec.model_check != "off":
        text = "; ".join(report["problems"])
        if spec.model_check == "refuse":
            raise RobotRunError(f"model_check: the controller's model does not match the robot: {text}. Fix the model "
                                "(e.g. the end-effector load), or set model_check = \"warn\" to run anyway")
        warnings.warn(f"model_check: {text}", stacklevel=2)

    # the plan: move, track, ramp-down
    dist = q_des[0] - q0
    j = int(np.argmax(np.abs(dist)))
    if abs(dist[j]) > spec.max_start_distance:
        raise RobotRunError(f"max_start_distance: the robot is {dist[j]:+.3f} rad from the trajectory's start on joint "
                            f"{j + 1} ({robot.joint_names[j]}), more than {spec.max_start_distance:g} rad: move it closer "
                            "first, or raise max_start_distance")
    mq, mqd, mqdd = _move(q0, q_des[0], spec.start_speed, DT)
    Tm, Tr = mq.shape[0], int(math.ceil(spec.ramp_down / DT))
    say(f"  plan: move to the start ({abs(dist[j]):.3f} rad on {robot.joint_names[j]}, {Tm * DT:.2f} s), "
        f"track {T * DT:g} s, ramp down {Tr * DT:g} s; tau_d = law - g(q), |tau_d| <= {list(spec.torque_limits)} Nm, "
        f"|d tau_d/dt| <= {spec.max_torque_rate:g} Nm/s; realtime: {realtime}")
    if spec.collision_torque is not None:
        try:
            arm.set_collision_behavior(list(spec.collision_torque), list(spec.collision_torque),
                                       list(spec.collision_force), list(spec.collision_force))
        except Exception as e:
            raise RobotRunError(f"collision_torque: set_collision_behavior failed: {type(e).__name__}: {e}") from None

    # the log, preallocated: one row per readOnce (at most one per robot tick)
    N = Tm + T + Tr + 2
    L = {k: np.zeros((N, n)) for k in ("q", "qd", "q_des", "qd_des", "qdd_des", "tau_cmd", "tau_d", "tau_J", "tau_J_d",
                                         "tau_ext", "tau_ext_hat", "s")}
    L.update({k: np.zeros(N) for k in ("tick", "phase_time", "V", "loop_time", "law_time", "wait_time", "success_rate")})
    L["phase"] = np.zeros(N, dtype=np.int8)
    L["rate_limited"] = np.zeros(N, dtype=bool)
    L["saturated"] = np.zeros(N, dtype=bool)
    ctrl = sc.controller
    adaptive = isinstance(ctrl, AdaptiveGTC)
    if adaptive:  # the estimate used at each tick, as simulate logs it
        L["pi_hat"] = np.zeros((N, len(ctrl.parameters)))
    # the law at the phase's time t [s] (a GTC's beta(t), a callable controller's t)
    if isinstance(ctrl, GTC):
        torque = lambda t, q, qd, a, b, c: ctrl.torque(q, qd, a, b, c, t=t)
    elif hasattr(ctrl, "torque"):
        torque = lambda t, q, qd, a, b, c: ctrl.torque(q, qd, a, b, c)
    else:
        torque = ctrl
    if hasattr(ctrl, "reset"):
        ctrl.reset()
    tau_d = np.zeros(n)
    raw = np.zeros(n)
    hold = q_des[-1].copy()
    zero = np.zeros(n)

    failure, where = "", ""
    phase, start_k, k, rows, lost = 0, 0, 0, 0, 0
    fallback = False  # the law failed: the ramp-down uses the damping alone
    finished = False
    t_wall = time.perf_counter()
    ctl = None
    move_mode = plf.RobotMode.Move
    with _Interrupt() as interrupt:
        try:
            ctl = arm.start_torque_control()
            t_write = time.perf_counter()
            while True:
                state, duration = ctl.readOnce()
                t0 = time.perf_counter()
                step = int(round(duration.to_sec() / DT))
                k += step
                lost += max(step - 1, 0)
                q = np.asarray(state.q, dtype=float)
                qd = np.asarray(state.dq, dtype=float)
                tau_J_d = np.asarray(state.tau_J_d, dtype=float)
                tau_J = np.asarray(state.tau_J, dtype=float)
                if rows > 0 and state.robot_mode != move_mode:
                    failure = f"the robot left Move mode ({state.robot_mode}; errors: {state.current_errors or state.last_motion_errors})"
                    break
                # phase transitions by the robot's clock
                if interrupt.count and phase < 2:
                    failure = failure or "interrupted (Ctrl-C)"
                    phase, start_k, hold = 2, k, q.copy()
                if phase == 0 and k - start_k >= Tm:
                    phase, start_k = 1, start_k + Tm
                if phase == 1 and k - start_k >= T:
                    phase, start_k = 2, start_k + T
                i = k - start_k
                last = phase == 2 and i >= Tr
                if phase == 0:
                    r = (mq[i], mqd[i], mqdd[i])
                elif phase == 1:
                    r = (q_des[i], qd_des[i], qdd_des[i])
                else:
                    r = (hold, zero, zero)
                # the law, without gravity (the robot adds its own)
                if adaptive:
                    L["pi_hat"][rows] = ctrl.parameters
                # the law alone (s, V and the observer are computed from the log after the
                # run); any error in it ends the run with the damped ramp-down, on the
                # damping alone (the law is not called again)
                if not fallback:
                    try:
                        tau = np.asarray(torque(i * DT, q, qd, *r), dtype=float)
                        L["tau_cmd"][rows] = tau
                        np.subtract(tau, robot.gravity(q), out=raw)
                    except Exception as e:
                        failure = failure or f"controller error at t = {i * DT:.3f} s of the {PHASES[phase]} phase: {type(e).__name__}: {e}"
                        fallback, phase, start_k, hold = True, 2, k, q.copy()
                        i, last = 0, False
                if fallback:
                    np.multiply(-D, qd, out=raw)
                    L["tau_cmd"][rows] = np.nan
                else:
                    if phase == 1:
                        raw += tau_virtual[i]
                    if phase == 2:  # the damped fade: w = 1 -> 0 over the ramp
                        w = 0.5 * (1 + math.cos(math.pi * min(i, Tr) / Tr))
                        raw *= w
                        raw -= (1 - w) * D * qd
                if rows == 0:
                    raw[:] = 0.0  # rule 4: nothing at the first tick
                finite, rl, sat = flt.step(raw, tau_J_d, tau_d, safe=-D * qd)
                if not finite and not fallback:
                    failure = failure or f"the law gave a non-finite torque at t = {i * DT:.3f} s of the {PHASES[phase]} phase (not sent)"
                    fallback, phase, start_k, hold = True, 2, k, q.copy()
                t1 = time.perf_counter()
                cmd = plf.Torques(tau_d.tolist())
                if last:
                    cmd.motion_finished = True
                ctl.writeOnce(cmd)
                t2 = time.perf_counter()
                # the log row of this tick
                for name, v in (("q", q), ("qd", qd), ("q_des", r[0]), ("qd_des", r[1]), ("qdd_des", r[2]),
                                ("tau_d", tau_d), ("tau_J", tau_J), ("tau_J_d", tau_J_d)):
                    L[name][rows] = v
                L["tau_ext"][rows] = tau_virtual[i] if phase == 1 else 0.0
                L["tick"][rows], L["phase"][rows], L["phase_time"][rows] = k, phase, i * DT
                L["loop_time"][rows], L["law_time"][rows], L["wait_time"][rows] = t2 - t0, t1 - t0, t0 - t_write
                L["success_rate"][rows] = state.control_command_success_rate
                L["rate_limited"][rows], L["saturated"][rows] = rl, sat
                rows += 1
                t_write = t2
                if last:
                    finished = True
                    break
        except KeyboardInterrupt:
            failure = "interrupted twice (Ctrl-C): stopped sending commands; the robot stops itself"
        except Exception as e:  # the robot stopped the motion, or the connection is gone
            reason = f"{type(e).__name__}: {e}"
            try:
                errors = str(arm.read_once().last_motion_errors)
            except Exception:
                errors = ""
            failure = f"the robot stopped the motion ({reason}" + (f"; errors: {errors}" if errors and errors != "[]" else "") + ")"
    elapsed = time.perf_counter() - t_wall
    _after_the_loop(sc, L, rows)
    return _robot_result(sc, L, rows, failure, finished, flt, report, spec, ip, realtime, lost, elapsed, T, q0,
                         raise_on_failure, plf)


def _after_the_loop(sc, L: dict, rows: int) -> None:
    """s and V of (15) (the GTC family) and the momentum observer's estimate for the
    track phase: pure functions of the logged inputs, computed after the run so that
    the 1 kHz loop holds the law and the command filter alone. The same values as
    live: the law is stateless and the observer steps through the same ticks."""
    track = np.flatnonzero(L["phase"][:rows] == 1)
    L["s"][:rows], L["V"][:rows], L["tau_ext_hat"][:rows] = np.nan, np.nan, np.nan
    ctrl = sc.controller
    if isinstance(ctrl, GTC) and sc.log_lyapunov:
        for r in track:
            if not np.all(np.isfinite(L["tau_cmd"][r])):
                continue  # the law had failed here: no internals
            _, inner = ctrl.torque_and_internals(L["q"][r], L["qd"][r], L["q_des"][r], L["qd_des"][r], L["qdd_des"][r],
                                                 t=L["phase_time"][r])
            L["s"][r], L["V"][r] = inner.s, inner.V
    if sc.observer_gain is not None and track.size:
        from ..control.observer import MomentumObserver

        observer = MomentumObserver(sc.robot, gain=sc.observer_gain, dt=DT)
        observer.reset(L["q"][track[0]], L["qd"][track[0]])
        try:
            for r in track:
                L["tau_ext_hat"][r] = observer.update(L["q"][r], L["qd"][r], L["tau_J"][r])
        except (ValueError, RuntimeError):
            pass  # an estimate that overflowed: NaN from that tick on


def _robot_result(sc, L, rows, failure, finished, flt, report, spec, ip, realtime, lost, elapsed, T, q0,
                  raise_on_failure, plf) -> Result:
    """The track phase as a Result like gtc simulate's; every phase in hardware_log."""
    L = {k: v[:rows] for k, v in L.items()}
    track = L["phase"] == 1
    tr = {k: v[track] for k, v in L.items()}
    t = (tr["tick"] - tr["tick"][0]) * DT if track.any() else np.zeros(0)  # the robot's clock from the start
    if not failure and tr["tick"].size + lost < T:
        failure = f"the track phase logged {tr['tick'].size} of {T} ticks"
    msg = ""
    if failure:
        msg = f"{failure} (t = {t[-1] if t.size else 0.0:.3f} s of the trajectory)"
        if finished:
            msg += "; finished cleanly with the ramp-down"
    loop = L["loop_time"][1:] if rows > 1 else L["loop_time"]
    hardware = {
        "robot_ip": ip, "realtime": realtime, "client": f"pylibfranka {getattr(plf, '__version__', '?')}",
        "spec": spec.to_dict(), "model_check": report, "finished_cleanly": bool(finished),
        "ticks": {"move": int(np.sum(L["phase"] == 0)), "track": int(track.sum()), "ramp": int(np.sum(L["phase"] == 2))},
        "lost_ticks": int(lost), "elapsed_wall_s": elapsed,
        "loop_time": _percentiles(loop), "law_time": _percentiles(L["law_time"][1:] if rows > 1 else L["law_time"]),
        "success_rate_min": float(L["success_rate"].min()) if rows else math.nan,
        "success_rate_mean": float(L["success_rate"].mean()) if rows else math.nan,
        "rate_limited_ticks": int(L["rate_limited"].sum()), "rate_limited_ticks_per_joint": flt.rate_limited.tolist(),
        "saturated_ticks": int(L["saturated"].sum()), "saturated_ticks_per_joint": flt.saturated.tolist(),
        "non_finite_commands": int(flt.non_finite),
        "filter_check": flt.check(L["tau_d"], L["tau_J_d"]) if rows else [],
        "start_pose": q0.tolist(),
    }
    res = Result(
        t=t, q=tr["q"], qd=tr["qd"], q_meas=tr["q"].copy(), qd_meas=tr["qd"].copy(),
        q_des=tr["q_des"], qd_des=tr["qd_des"], qdd_des=tr["qdd_des"],
        tau_cmd=tr["tau_cmd"], tau_applied=tr["tau_J"].copy(), tau_ext=tr["tau_ext"], tau_ext_hat=tr["tau_ext_hat"],
        s=tr["s"], V=tr["V"], joint_names=tuple(sc.robot.joint_names), success=failure == "", message=msg,
        saturated_ticks=int(L["saturated"].sum()), saturated_ticks_per_joint=np.asarray(flt.saturated), name=sc.name, replay_info=_replay_info(sc, sc.robot, q0),
        tau_d=tr["tau_d"], tau_J_d=tr["tau_J_d"], loop_time=tr["loop_time"],
        success_rate=tr["success_rate"], hardware=hardware,
        pi_hat=tr.get("pi_hat"), parameter_names=tuple(sc.controller.parameter_names) if "pi_hat" in tr else None,
        hardware_log={k: L[k] for k in ("tick", "phase", "q", "qd", "q_des", "qd_des", "tau_cmd", "tau_d", "tau_J",
                                        "tau_J_d", "loop_time", "law_time", "wait_time", "success_rate",
                                        "rate_limited", "saturated")},
    )
    if failure and raise_on_failure:
        raise RobotRunError(f"{sc.name}: {msg}", res)
    return res
