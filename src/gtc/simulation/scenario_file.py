"""Scenario files (TOML): every key checked, every error names its key.

    name = "lwr-tracking"
    duration = 6.0            # [s]
    dt = 0.001                # control period [s]
    seed = 0
    observer_gain = 25.0      # optional, [1/s]

    [robot]                   # model = "lwr4plus" | an example-robot-data name, or urdf = "path"
    model = "lwr4plus"
    inertia = "identified"    # lwr4plus only
    # urdf = "arm.urdf"; for a model or a urdf: locked_joints = [...], ee_frame = "...", armature = [...]

    [controller]              # type = "gtc" | "pd_plus" | "slotine_li" | "computed_torque" | "pd_gravity" | "task_gtc"
    type = "gtc"
    H = [50, 50, 50, 20, 10, 5, 5]
    Omega = 30.0
    K_over_H = 10.0           # K = K_over_H * H  [1/s]; or K = [...]

    # adaptive_gtc / adaptive_slotine_li: the gtc keys (no alpha) and law = "gradient" (Gamma = number
    # or list) or "natural" (gamma = number or list), bodies = ["lwr_link_7"], parameters = ["mass",
    # "first_moment", "inertia"], armature = false, friction = { viscous, coulomb, velocity_scale } (the
    # initial estimate), nearest_physical = 1e-5 (start the adapted bodies from their nearest physical
    # model), lower, upper, dead_zone, sigma; the adaptation steps at the scenario's dt
    # task_gtc: frame = "...", orientation = true, joints = ["e1"], K, Omega (m,), H (n,);
    # then the trajectory is "cartesian_line" (p_start, p_end, euler_start, euler_end, joint_values)
    # or "cartesian_circle" (center, radius, normal, start_angle, sweep, euler, joint_values),
    # and q0 = [...] (top level) is the joint configuration at the start

    [trajectory]              # type = "sum_of_cosines" | "cosine_blend" | "quintic" | "hold"
    type = "sum_of_cosines"
    q0 = [...]
    amplitudes = [[...]]
    periods = [3.0]

    [plant]                   # all optional
    robot = { model = "lwr4plus", inertia = "cad", armature = [...] }
    mass_scale = 1.0
    inertia_scale = 1.0
    payload = { mass = 1.0, com = [0, 0, 0.05] }
    friction = { viscous = 0.5, coulomb = 0.3, velocity_scale = 0.01 }
    torque_limits = true
    measurement = { q_noise_std = 1e-4, velocity = "filtered_difference", velocity_cutoff = 100.0, delay_ticks = 0 }
    integrator = "rk4"
    substeps = 1
    engine = "pinocchio"
    model = "rigid"           # or "elastic": elastic joints behind a joint torque controller

    [plant.elastic]           # model = "elastic" only; every key optional with base = "lwr4plus"
    base = "lwr4plus"         # start from gtc.ElasticJoints.lwr4plus(); "none": stiffness and motor_inertia required
    stiffness = 1.5e4         # K_J [Nm/rad], a number or a list; stiffness_scale = 1.0 multiplies it
    motor_inertia = [...]     # B [kg m^2]
    damping = 0.5             # D_J [Nms/rad]
    motor_friction = { viscous = [...], coulomb = [...], velocity_scale = 0.01 }
    shaped_inertia = [...]    # B_theta [kg m^2]
    torque_damping = [...]    # D [Nms/rad]
    torque_rate = 3000.0      # [Hz]; torque_rate * dt a whole number
    torque_noise_std = 0.0    # [Nm]
    torque_derivative = "filtered_difference"   # or "true"
    torque_derivative_cutoff = 500.0            # [Hz]
    position_sensor = "motor" # or "link"
    encoder_counts = 0        # per revolution of the encoder shaft; 0: exact
    gear_ratio = [...]
    integrator = "trapezoidal"  # or "rk4"
    substeps = 0              # per torque-loop period; 0: automatic
    max_step_omega = 1.0

    [hardware]                # gtc run only (gtc.hardware.FrankaSpec); gtc simulate ignores it
    robot_ip = "172.16.0.2"   # --robot-ip overrides it
    max_torque_rate = 990.0   # [Nm/s]; realtime, torque_limits, max_start_distance, start_speed,
                              # ramp_down, recover, model_check, gravity_tolerance, mass_tolerance,
                              # collision_torque, collision_force: see the scenario-file reference

    [[disturbances]]          # type = "step" | "ramp" | "pulse" | "push"
    type = "step"
    joint = "a2"
    value = 20.0
    t_start = 1.0
    t_end = 3.0

Relative URDF paths are relative to the file.

KEYS below is the table of every key (section, name, type, default, unit,
meaning): the loader reads each key through it, and the documentation's
scenario-file reference is generated from it.
"""

from __future__ import annotations

import dataclasses
import math
try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import _core
from ..control import joint as control
from ..control.adaptive import LAWS
from . import disturbances
from . import plant
from ..control import trajectory
from ..models.robot import Robot
from ..models import examples
from ..hardware import spec as hw_spec
from ..hardware.spec import FrankaSpec
from .scenario import Scenario


class ScenarioFileError(ValueError):
    """A scenario file that cannot be read: the message names the key."""


BUILTIN_ROBOTS = ("lwr4plus", "fr3", "fr3_arm") + examples.NAMES
CONTROLLERS = ("gtc", "pd_plus", "slotine_li", "computed_torque", "pd_gravity", "task_gtc", "adaptive_gtc", "adaptive_slotine_li")
TRAJECTORIES = ("sum_of_cosines", "cosine_blend", "quintic", "hold", "cartesian_line", "cartesian_circle")
DISTURBANCES = ("step", "ramp", "pulse", "push")


# the key table ------------------------------------------------------------------------

class _Required:
    def __repr__(self):
        return "required"


REQUIRED = _Required()


@dataclass(frozen=True)
class Derived:
    """A default that is not a constant of the file format: computed when the file is
    read (e.g. the scenario's duration) or the library's own default; `text` says which."""

    text: str


def _library_default(cls, name: str) -> Derived:
    """The default of a dataclass field, as the documentation states it."""
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    return Derived(f"{f.default!r} ({cls.__name__}.{name})")


@dataclass(frozen=True)
class Key:
    """One key of a scenario file.

    section: the table it belongs to ("" is the top level; "robot" serves [robot]
        and [plant] robot, "friction" every friction table); name: the key;
    kind: how the value is read: "number", "whole number", "string", "boolean",
        "vector" (a number or a list: the number fills every entry), "list",
        "matrix" (a list of lists), "table", "tables" (an array of tables), or a
        kind checked by the loader itself ("names", "joint", "numbers",
        "boolean or vector");
    default: REQUIRED, a value, None (not set: the meaning says what then) or
        a Derived text; unit: SI, in brackets in the docs; meaning: one line;
    when: the values of the section's `type` the key applies to (() = all);
    shape: the length of a vector, list or matrix row ("n" joints, "m" task
        coordinates, "3"; "" any); choices: the strings allowed;
    positive: a number (or vector) must be > 0; table: the section a table opens.
    """

    section: str
    name: str
    kind: str
    default: object = None
    unit: str = ""
    meaning: str = ""
    when: tuple = ()
    shape: str = ""
    choices: tuple = ()
    positive: bool = False
    table: str = ""


_GAINS = ("gtc", "pd_plus", "slotine_li", "adaptive_gtc", "adaptive_slotine_li")
_OMEGA_H = ("gtc", "slotine_li", "adaptive_gtc", "adaptive_slotine_li")
_ADAPTIVE = ("adaptive_gtc", "adaptive_slotine_li")
_PERIODIC = ("sum_of_cosines",)
_JOINT_TORQUES = ("step", "ramp", "pulse")

KEYS = (
    # the top level
    Key("", "name", "string", Derived("the file's name without .toml"), "", "the run's name, in results and reports"),
    Key("", "duration", "number", REQUIRED, "s", "simulated time", positive=True),
    Key("", "dt", "number", 1e-3, "s", "the control period", positive=True),
    Key("", "seed", "whole number", 0, "", "the noise generator's seed, in [0, 2**64)"),
    Key("", "observer_gain", "number", None, "1/s", "gain of the momentum observer; not set: no observer", positive=True),
    Key("", "max_error", "number", 1.0, "rad", "a larger |q - q_des| on any joint stops the run", positive=True),
    Key("", "q0", "list", None, "rad", "the joint configuration at the start; not set: the trajectory's at t = 0 "
        "(required with a task-space trajectory)", shape="n"),
    Key("", "robot", "table", REQUIRED, "", "the controller's model", table="robot"),
    Key("", "controller", "table", REQUIRED, "", "the control law and its gains", table="controller"),
    Key("", "trajectory", "table", REQUIRED, "", "the desired motion", table="trajectory"),
    Key("", "plant", "table", None, "", "the simulated arm; not set: the controller's own model, measured exactly",
        table="plant"),
    Key("", "hardware", "table", None, "", "how `gtc run` drives a robot (the Franka FR3); gtc simulate ignores it",
        table="hardware"),
    Key("", "disturbances", "tables", [], "", "external torques and pushes, one [[disturbances]] table each",
        table="disturbances"),
    # [robot] and [plant] robot
    Key("robot", "armature", "vector", None, "kg m^2", "reflected rotor inertia per joint (a number: every joint)"),
    Key("robot", "locked_joints", "names", [], "", "joint names locked at 0 (for a built-in arm, besides its own)"),
    Key("robot", "ee_frame", "string", None, "", "the end-effector frame; not set: the arm's own, or the link of the last joint"),
    Key("robot", "urdf", "string", None, "", "a URDF file, relative to the scenario file (instead of model)"),
    Key("robot", "model", "string", REQUIRED, "", "a built-in arm (unless urdf is given)", choices=BUILTIN_ROBOTS),
    Key("robot", "inertia", "string", "identified", "", "the LWR's inertial set (model = \"lwr4plus\" only)",
        choices=("identified", "cad")),
    Key("robot", "physical", "string", None, "", "links that are not physically consistent: refuse the model, warn, or "
        "load it silently; not set: the model's own default (check; ignore for the identified LWR)",
        choices=("check", "warn", "ignore")),
    # [controller]
    Key("controller", "type", "string", REQUIRED, "", "the control law", choices=CONTROLLERS),
    Key("controller", "joints", "names", [], "", "joint coordinates appended to the task (names or indices)", when=("task_gtc",)),
    Key("controller", "frame", "string", None, "", "the task frame; not set: the robot's end-effector frame", when=("task_gtc",)),
    Key("controller", "orientation", "boolean", False, "", "add the frame's ZYX Euler angles to the task", when=("task_gtc",)),
    Key("controller", "position", "boolean", True, "", "the frame's position in the task", when=("task_gtc",)),
    Key("controller", "K", "vector", REQUIRED, "N/m, Nm/rad", "task stiffness K_x (34)", when=("task_gtc",), shape="m"),
    Key("controller", "Omega", "vector", REQUIRED, "1/s", "task Omega_x (35)", when=("task_gtc",), shape="m"),
    Key("controller", "H", "vector", REQUIRED, "Nms/rad", "joint damping H (34), diagonal", when=("task_gtc",), shape="n"),
    Key("controller", "damped_fallback", "boolean", False, "", "damped least squares near a singularity instead of stopping",
        when=("task_gtc",)),
    Key("controller", "Kp", "vector", REQUIRED, "1/s^2", "computed torque: position gain", when=("computed_torque",), shape="n"),
    Key("controller", "Kd", "vector", REQUIRED, "1/s", "computed torque: velocity gain", when=("computed_torque",), shape="n"),
    Key("controller", "K", "vector", REQUIRED, "Nm/rad", "PD stiffness", when=("pd_gravity", "pd_plus"), shape="n"),
    Key("controller", "D", "vector", REQUIRED, "Nms/rad", "PD damping", when=("pd_gravity", "pd_plus"), shape="n"),
    Key("controller", "law", "string", "gradient", "", "the adaptation law", when=_ADAPTIVE, choices=LAWS),
    Key("controller", "Omega", "vector", REQUIRED, "1/s", "Omega of (7)", when=_OMEGA_H, shape="n"),
    Key("controller", "H", "vector", REQUIRED, "Nms/rad", "the damping H of (12), diagonal (unless alpha is given)",
        when=_OMEGA_H, shape="n"),
    Key("controller", "allow_uncertified", "boolean", False, "", "accept gains without a stability certificate (research use)",
        when=_GAINS),
    Key("controller", "alpha", "number", None, "1/s", "H = (alpha + beta) M(q) (27), Remark 5, instead of H",
        when=("gtc", "slotine_li"), positive=True),
    Key("controller", "beta", "number", 0.0, "1/s", "the beta of Remark 5 (with alpha only)", when=("gtc", "slotine_li")),
    Key("controller", "K_over_H", "number", None, "1/s", "K = K_over_H * H, instead of K (needs a diagonal H)",
        when=("gtc", "adaptive_gtc")),
    Key("controller", "K", "vector", REQUIRED, "Nm/rad", "the stiffness K of (12), diagonal (unless K_over_H is given)",
        when=("gtc", "adaptive_gtc"), shape="n"),
    Key("controller", "Gamma", "vector", None, "", "gradient law: the adaptation gain (a number or a diagonal)", when=_ADAPTIVE),
    Key("controller", "gamma", "vector", None, "", "natural law: the adaptation gain (a number or one per adapted body)",
        when=_ADAPTIVE),
    Key("controller", "lower", "vector", None, "", "gradient law: lower bounds of the estimates", when=_ADAPTIVE),
    Key("controller", "upper", "vector", None, "", "gradient law: upper bounds of the estimates", when=_ADAPTIVE),
    Key("controller", "bodies", "names", None, "", "the bodies that adapt (link names or indices); not set: all; [] none "
        "(then armature or friction adapts; nothing to adapt is refused)", when=_ADAPTIVE),
    Key("controller", "parameters", "names", None, "", "which parameters adapt: \"mass\", \"first_moment\", \"inertia\"; "
        "not set: all", when=_ADAPTIVE),
    Key("controller", "armature", "boolean", False, "", "adapt the armature too", when=_ADAPTIVE),
    Key("controller", "friction", "table", None, "", "add friction columns, with this initial estimate", when=_ADAPTIVE,
        table="friction"),
    Key("controller", "dead_zone", "number", 0.0, "rad/s", "no adaptation while ||s|| <= dead_zone", when=_ADAPTIVE),
    Key("controller", "sigma", "number", 0.0, "1/s", "leakage of the estimate back toward its start", when=_ADAPTIVE),
    Key("controller", "nearest_physical", "number", None, "kg m^2", "start the adapted bodies from their nearest physical "
        "model, with this smallest eigenvalue of the second moment about the centre of mass (at most m (1 m)^2: "
        "adaptive.nearest_physical); the other bodies keep the robot's parameters; not set: the robot's parameters",
        when=_ADAPTIVE, positive=True),
    # [trajectory]
    Key("trajectory", "type", "string", REQUIRED, "", "the desired motion", choices=TRAJECTORIES),
    Key("trajectory", "joint_values", "numbers", [], "rad", "values of the task's joint coordinates",
        when=("cartesian_line", "cartesian_circle")),
    Key("trajectory", "euler_start", "list", None, "rad", "ZYX Euler angles at the start (with orientation)",
        when=("cartesian_line",), shape="3"),
    Key("trajectory", "euler_end", "list", None, "rad", "ZYX Euler angles at the end", when=("cartesian_line",), shape="3"),
    Key("trajectory", "p_start", "list", REQUIRED, "m", "the line's start", when=("cartesian_line",), shape="3"),
    Key("trajectory", "p_end", "list", REQUIRED, "m", "the line's end", when=("cartesian_line",), shape="3"),
    Key("trajectory", "center", "list", REQUIRED, "m", "the circle's centre", when=("cartesian_circle",), shape="3"),
    Key("trajectory", "radius", "number", REQUIRED, "m", "the circle's radius", when=("cartesian_circle",), positive=True),
    Key("trajectory", "normal", "list", REQUIRED, "", "the normal of the circle's plane", when=("cartesian_circle",), shape="3"),
    Key("trajectory", "start_angle", "number", 0.0, "rad", "where on the circle it starts", when=("cartesian_circle",)),
    Key("trajectory", "sweep", "number", 2 * math.pi, "rad", "the angle it travels", when=("cartesian_circle",)),
    Key("trajectory", "euler", "list", None, "rad", "constant ZYX Euler angles (with orientation)", when=("cartesian_circle",),
        shape="3"),
    Key("trajectory", "q", "list", REQUIRED, "rad", "the pose to hold", when=("hold",), shape="n"),
    Key("trajectory", "q0", "list", REQUIRED, "rad", "the mean pose", when=_PERIODIC, shape="n"),
    Key("trajectory", "amplitudes", "matrix", REQUIRED, "rad", "one row of n amplitudes per period", when=_PERIODIC, shape="n"),
    Key("trajectory", "periods", "list", REQUIRED, "s", "the cosines' periods", when=_PERIODIC),
    Key("trajectory", "q_start", "list", REQUIRED, "rad", "the start pose", when=("cosine_blend", "quintic"), shape="n"),
    Key("trajectory", "q_end", "list", REQUIRED, "rad", "the end pose", when=("cosine_blend", "quintic"), shape="n"),
    Key("trajectory", "duration", "number", Derived("the scenario's duration"), "s",
        "the motion's duration (sum_of_cosines: its length of validity)",
        when=("sum_of_cosines", "cosine_blend", "quintic", "cartesian_line", "cartesian_circle")),
    # [plant]
    Key("plant", "robot", "table", Derived("the controller's model"), "", "the plant's arm, keys as in [robot]", table="robot"),
    Key("plant", "mass_scale", "number", _library_default(plant.PlantSpec, "mass_scale"), "", "every link mass times this",
        positive=True),
    Key("plant", "inertia_scale", "number", _library_default(plant.PlantSpec, "inertia_scale"), "",
        "every link inertia (about its centre of mass) times this", positive=True),
    Key("plant", "payload", "table", None, "", "an unmodelled load; not set: none", table="payload"),
    Key("plant", "friction", "table", None, "", "joint friction; not set: none", table="friction"),
    Key("plant", "torque_limits", "boolean or vector", _library_default(plant.PlantSpec, "torque_limits"), "Nm",
        "saturate the torque: true for the plant robot's limits, or the limits per joint", shape="n"),
    Key("plant", "measurement", "table", Derived("exact, no delay"), "", "what the controller measures", table="measurement"),
    Key("plant", "integrator", "string", _library_default(plant.PlantSpec, "integrator"), "", "the rigid plant's integrator",
        choices=plant.INTEGRATORS),
    Key("plant", "substeps", "whole number", _library_default(plant.PlantSpec, "substeps"), "",
        "the rigid plant's integrator steps per control period"),
    Key("plant", "engine", "string", _library_default(plant.PlantSpec, "engine"), "",
        "mujoco: the independent cross-check (rigid only)", choices=plant.ENGINES),
    Key("plant", "model", "string", _library_default(plant.PlantSpec, "model"), "",
        "elastic: elastic joints behind a joint torque controller", choices=plant.MODELS),
    Key("plant", "elastic", "table", Derived("gtc.ElasticJoints.lwr4plus()"), "", "the elastic joints (model = \"elastic\" only)",
        table="elastic"),
    # [plant] payload
    Key("payload", "mass", "number", REQUIRED, "kg", "the load's mass", positive=True),
    Key("payload", "com", "list", (0, 0, 0.05), "m", "its centre of mass in the link's frame", shape="3"),
    Key("payload", "link", "string", None, "", "the link it is fixed to; not set: the end-effector frame's link"),
    # every friction table: [plant] friction, [plant.elastic] motor_friction, [controller] friction (adaptive)
    Key("friction", "viscous", "vector", 0.0, "Nms/rad", "viscous coefficient per joint", shape="n"),
    Key("friction", "coulomb", "vector", 0.0, "Nm", "Coulomb friction per joint", shape="n"),
    Key("friction", "velocity_scale", "number", 0.01, "rad/s", "the smooth zone around zero velocity (tanh)", positive=True),
    # [plant] measurement
    Key("measurement", "q_noise_std", "number", 0.0, "rad", "position noise, standard deviation"),
    Key("measurement", "velocity", "string", "true", "", "the velocity the controller sees", choices=plant.VELOCITY_SENSORS),
    Key("measurement", "qd_noise_std", "number", 0.0, "rad/s", "velocity noise (velocity = \"noisy\")"),
    Key("measurement", "velocity_cutoff", "number", 100.0, "Hz", "low-pass of the filtered difference", positive=True),
    Key("measurement", "delay_ticks", "whole number", 0, "", "measurement delay in control periods"),
    # [plant.elastic]
    Key("elastic", "base", "string", "lwr4plus", "", "start from gtc.ElasticJoints.lwr4plus(), or from nothing (\"none\": "
        "stiffness and motor_inertia required)", choices=("lwr4plus", "none")),
    Key("elastic", "stiffness", "vector", Derived("the base's"), "Nm/rad", "joint stiffness K_J", shape="n"),
    Key("elastic", "motor_inertia", "vector", Derived("the base's"), "kg m^2", "motor inertia B = N^2 J_m", shape="n"),
    Key("elastic", "damping", "vector", Derived("the base's"), "Nms/rad", "joint damping D_J", shape="n"),
    Key("elastic", "shaped_inertia", "vector", Derived("the base's"), "kg m^2", "the torque loop's shaped inertia B_theta",
        shape="n"),
    Key("elastic", "torque_damping", "vector", Derived("the base's"), "Nms/rad", "the torque loop's damping D", shape="n"),
    Key("elastic", "gear_ratio", "vector", Derived("the base's"), "", "N, motor turns per joint turn", shape="n"),
    Key("elastic", "motor_friction", "table", Derived("the base's"), "", "motor-side friction, keys as in [plant] friction",
        table="friction"),
    Key("elastic", "torque_rate", "number", Derived("the base's"), "Hz", "the torque loop's rate; torque_rate * dt a whole number",
        positive=True),
    Key("elastic", "torque_derivative_cutoff", "number", Derived("the base's"), "Hz", "low-pass of the torque derivative",
        positive=True),
    Key("elastic", "max_step_omega", "number", Derived("the base's"), "", "automatic substeps: h omega_max <= this", positive=True),
    Key("elastic", "torque_noise_std", "number", Derived("the base's"), "Nm", "torque sensor noise, >= 0"),
    Key("elastic", "torque_derivative", "string", Derived("the base's"), "", "how the torque loop gets tau_J_dot",
        choices=plant.TORQUE_DERIVATIVES),
    Key("elastic", "position_sensor", "string", Derived("the base's"), "", "motor: q = theta - tau_J / K_J (the LWR); "
        "link: a link encoder", choices=plant.POSITION_SENSORS),
    Key("elastic", "integrator", "string", Derived("the base's"), "", "the elastic plant's integrator",
        choices=plant.ELASTIC_INTEGRATORS),
    Key("elastic", "encoder_counts", "whole number", Derived("the base's"), "", "per revolution of the encoder shaft, >= 0; "
        "0: exact"),
    Key("elastic", "substeps", "whole number", Derived("the base's"), "", "per torque-loop period, >= 0; 0: automatic"),
    Key("elastic", "stiffness_scale", "number", 1.0, "", "K_J times this", positive=True),
    # [hardware]: gtc.hardware.FrankaSpec
    Key("hardware", "robot_ip", "string", None, "", "the robot's address; the command line's --robot-ip overrides it"),
    Key("hardware", "realtime", "string", _library_default(FrankaSpec, "realtime"), "", "libfranka's real-time mode: "
        "auto = ignore on a loopback address (a simulator), enforce elsewhere", choices=hw_spec.REALTIME),
    Key("hardware", "max_torque_rate", "number", _library_default(FrankaSpec, "max_torque_rate"), "Nm/s",
        "the largest |d tau_d/dt| sent, at most 1000 (FCI's limit)", positive=True),
    Key("hardware", "torque_limits", "list", _library_default(FrankaSpec, "torque_limits"), "Nm",
        "the largest |tau_d| per joint, at most FCI's (87 x 4, 12 x 3)", shape="7"),
    Key("hardware", "max_start_distance", "number", _library_default(FrankaSpec, "max_start_distance"), "rad",
        "a robot farther than this from the trajectory's start (on any joint) is refused", positive=True),
    Key("hardware", "start_speed", "number", _library_default(FrankaSpec, "start_speed"), "rad/s",
        "peak joint speed of the move to the trajectory's start", positive=True),
    Key("hardware", "ramp_down", "number", _library_default(FrankaSpec, "ramp_down"), "s",
        "the damped fade of the command to zero before motion_finished", positive=True),
    Key("hardware", "recover", "boolean", _library_default(FrankaSpec, "recover"), "",
        "run automatic_error_recovery() before the motion"),
    Key("hardware", "model_check", "string", _library_default(FrankaSpec, "model_check"), "",
        "the start-up comparison of the model with the robot: refuse above the tolerances, warn, or off",
        choices=hw_spec.MODEL_CHECKS),
    Key("hardware", "gravity_tolerance", "number", _library_default(FrankaSpec, "gravity_tolerance"), "Nm",
        "largest |g(q) - tau_J at rest| on any joint", positive=True),
    Key("hardware", "mass_tolerance", "number", _library_default(FrankaSpec, "mass_tolerance"), "",
        "largest ||M - M_robot||_F / ||M_robot||_F (also for C qd), armature excluded", positive=True),
    Key("hardware", "collision_torque", "list", None, "Nm", "set_collision_behavior's joint torque thresholds "
        "(with collision_force); not set: the robot's own", shape="7"),
    Key("hardware", "collision_force", "list", None, "N, Nm", "set_collision_behavior's Cartesian thresholds "
        "(with collision_torque)", shape="6"),
    # [[disturbances]]
    Key("disturbances", "type", "string", REQUIRED, "", "joint torque profile, or a force at a frame (push)",
        choices=DISTURBANCES),
    Key("disturbances", "frame", "string", REQUIRED, "", "the frame pushed at its origin", when=("push",)),
    Key("disturbances", "force", "list", (0, 0, 0), "N", "constant force in the world frame", when=("push",), shape="3"),
    Key("disturbances", "stiffness", "number", 0.0, "N/m", "a spring to the anchor", when=("push",)),
    Key("disturbances", "damping", "number", 0.0, "Ns/m", "a damper on the frame's velocity", when=("push",)),
    Key("disturbances", "anchor", "list", Derived("the frame's position at t = 0"), "m", "the spring's anchor",
        when=("push",), shape="3"),
    Key("disturbances", "t_start", "number", 0.0, "s", "when it starts", when=("push", "step")),
    Key("disturbances", "t_end", "number", math.inf, "s", "when it ends (not included)", when=("push", "step", "ramp")),
    Key("disturbances", "shape", "string", "step", "", "the force's time shape", when=("push",),
        choices=disturbances.FORCE_SHAPES),
    Key("disturbances", "rise", "number", 0.0, "s", "rise time of the ramp shape", when=("push",)),
    Key("disturbances", "joint", "joint", REQUIRED, "", "a joint name or index", when=_JOINT_TORQUES),
    Key("disturbances", "value", "number", REQUIRED, "Nm", "the torque (pulse: its peak)", when=_JOINT_TORQUES),
    Key("disturbances", "t_start", "number", REQUIRED, "s", "when it starts", when=("ramp", "pulse")),
    Key("disturbances", "t_rise", "number", REQUIRED, "s", "0 -> value over t_rise, then held", when=("ramp",), positive=True),
    Key("disturbances", "width", "number", REQUIRED, "s", "the half-sine's width", when=("pulse",), positive=True),
)

# the table each section is, its title in the docs, and where it appears
SECTIONS = {
    "": "the top level",
    "robot": "[robot], and [plant] robot = { ... }",
    "controller": "[controller]",
    "trajectory": "[trajectory]",
    "plant": "[plant]",
    "payload": "[plant] payload = { ... }",
    "friction": "[plant] friction, [plant.elastic] motor_friction and [controller] friction (adaptive) = { ... }",
    "measurement": "[plant] measurement = { ... }",
    "elastic": "[plant.elastic]",
    "disturbances": "[[disturbances]]",
    "hardware": "[hardware]",
}


def _spec(section: str, name: str, variant) -> Key:
    """The row of KEYS for a key of a section (and the section's type)."""
    rows = [k for k in KEYS if k.section == section and k.name == name and (not k.when or variant in k.when)]
    if len(rows) != 1:  # a loader that reads a key the table lacks (or has twice) is our defect
        raise LookupError(f"scenario_file.KEYS: {len(rows)} rows for {section}.{name} (type {variant!r})")
    return rows[0]


class _Table:
    """A TOML table read key by key through KEYS; leftovers are unknown keys.
    path names it in messages ("plant.robot", "disturbances[0]"), section is its
    row set in KEYS, sizes gives the lengths "n" and "m"; its type (once read) is
    the variant that picks the rows."""

    def __init__(self, path: str, data, section: str = "", sizes=None):
        if not isinstance(data, dict):
            raise ScenarioFileError(f"{path}: expected a table, got {type(data).__name__}")
        self.path, self.data, self.used = path, data, set()
        self.section, self.sizes, self.variant = section, dict(sizes or {}), None

    def key(self, k):
        return f"{self.path}.{k}" if self.path else k

    def has(self, k):
        return k in self.data

    def get(self, k, **override):
        """The value of key k, read as its row in KEYS says; `override` replaces
        the row's fields (e.g. a Derived default computed by the loader)."""
        spec = dataclasses.replace(_spec(self.section, k, self.variant), **override)
        required = spec.default is REQUIRED
        if k not in self.data and (spec.default is None or isinstance(spec.default, Derived)):
            return None
        default = None if required or isinstance(spec.default, Derived) else spec.default
        n = None if not spec.shape else (int(spec.shape) if spec.shape.isdigit() else self.sizes[spec.shape])
        kind = spec.kind
        if kind == "number":
            v = self.number(k, default, required, positive=spec.positive)
        elif kind == "whole number":
            v = self.integer(k, default)
        elif kind == "string":
            v = self.string(k, default, required, choices=spec.choices or None)
        elif kind == "boolean":
            v = self.boolean(k, default)
        elif kind in ("vector", "list"):
            d = None if default is None else (default if np.ndim(default) == 0 else list(default))
            v = self.vector(k, n, d, required, scalar_ok=kind == "vector")
        elif kind == "matrix":
            v = self.matrix(k, n, required)
        elif kind == "table":
            v = self.table(k, required, spec.table)
        else:  # "tables", "names", "joint", "numbers", "boolean or vector": the loader checks the value
            v = self.raw(k, default, required)
        if k == "type" and v is not None:
            self.variant = v
        return v

    def raw(self, k, default=None, required=False):
        if k not in self.data:
            if required:
                raise ScenarioFileError(f"{self.key(k)}: required key is missing")
            return default
        self.used.add(k)
        return self.data[k]

    def number(self, k, default=None, required=False, positive=False):
        v = self.raw(k, default, required)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ScenarioFileError(f"{self.key(k)}: expected a number, got {v!r}")
        if positive and not v > 0:
            raise ScenarioFileError(f"{self.key(k)}: expected a number > 0, got {v!r}")
        return float(v)

    def integer(self, k, default=None):
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioFileError(f"{self.key(k)}: expected a whole number, got {v!r}")
        return v

    def string(self, k, default=None, required=False, choices=None):
        v = self.raw(k, default, required)
        if v is None:
            return None
        if not isinstance(v, str):
            raise ScenarioFileError(f"{self.key(k)}: expected a string, got {v!r}")
        if choices is not None and v not in choices:
            raise ScenarioFileError(f"{self.key(k)}: expected one of {', '.join(map(repr, choices))}, got {v!r}")
        return v

    def boolean(self, k, default=None):
        v = self.raw(k, default)
        if not isinstance(v, bool):
            raise ScenarioFileError(f"{self.key(k)}: expected true or false, got {v!r}")
        return v

    def vector(self, k, n=None, default=None, required=False, scalar_ok=True):
        v = self.raw(k, default, required)
        if v is None:
            return None
        if scalar_ok and isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v) if n is None else np.full(n, float(v))
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.ndim != 1 or (n is not None and a.size != n):
            want = f"a list of {n} numbers" if n is not None else "a list of numbers"
            raise ScenarioFileError(f"{self.key(k)}: expected {want}{' or a number' if scalar_ok else ''}, got {v!r}")
        return a

    def matrix(self, k, cols, required=False):
        v = self.raw(k, None, required)
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.ndim != 2 or a.shape[1] != cols:
            raise ScenarioFileError(f"{self.key(k)}: expected a list of lists of {cols} numbers, got {v!r}")
        return a

    def table(self, k, required=False, section=""):
        v = self.raw(k, None, required)
        return None if v is None else _Table(self.key(k), v, section, self.sizes)

    def done(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            where = self.path or "the top level"
            raise ScenarioFileError(f"{self.key(unknown[0])}: unknown key in {where}")


# the loader ------------------------------------------------------------------------------

def resolve_robot(name, *, inertia=None, locked_joints=(), ee_frame=None, armature=None, physical=None) -> Robot:
    """The one place a robot is found by name: a built-in name ('lwr4plus' or an
    example-robot-data arm, 'fr3' (the Franka FR3 with its hand), 'fr3_arm' (without);
    BUILTIN_ROBOTS) or a URDF file path. locked_joints and
    ee_frame apply to built-in names too (locked in addition to a built-in's own,
    e.g. the Panda's fingers); inertia ("identified" | "cad") to lwr4plus only;
    physical ("check" | "warn" | "ignore", gtc.Robot.from_urdf) defaults to each
    model's own default."""
    name = str(name)
    locked = [str(j) for j in locked_joints]
    if inertia is not None and name != "lwr4plus":
        raise ValueError(f"inertia: applies to the built-in 'lwr4plus' only, got inertia = {inertia!r} for {name!r}")
    if name == "lwr4plus":
        return Robot.lwr4plus("identified" if inertia is None else inertia, armature=armature, physical=physical,
                              locked_joints=locked, ee_frame=ee_frame)
    physical = "check" if physical is None else physical
    if name in ("fr3", "fr3_arm"):  # with / without the Franka Hand at the flange
        if locked or ee_frame is not None:
            raise ValueError(f"robot: {name!r} has no joints to lock and its end effector is the flange (link8); "
                             f"got locked_joints = {locked!r}, ee_frame = {ee_frame!r}")
        return Robot.fr3(hand=name == "fr3", armature=armature, physical=physical)
    if name in examples.NAMES:
        return Robot.example(name, armature=armature, locked_joints=locked, ee_frame=ee_frame, physical=physical)
    # not a built-in name: a path; a bare word that is no file is most likely a mistyped name
    path = Path(name)
    if not path.exists() and path.suffix.lower() != ".urdf" and len(path.parts) == 1:
        raise ValueError(f"robot: expected a built-in name ({', '.join(map(repr, BUILTIN_ROBOTS))}) "
                         f"or a URDF file path, got {name!r}")
    return Robot.from_urdf(path, locked_joints=locked, ee_frame=ee_frame, armature=armature, physical=physical)


def _robot(t: _Table, base: Path) -> Robot:
    arm = t.get("armature")
    locked = t.get("locked_joints")
    if not isinstance(locked, list) or not all(isinstance(x, str) for x in locked):
        raise ScenarioFileError(f"{t.key('locked_joints')}: expected a list of joint names, got {locked!r}")
    ee_frame = t.get("ee_frame")
    if t.has("urdf"):
        path = Path(t.get("urdf"))
        name = path if path.is_absolute() else base / path
        inertia = None
    else:
        name = t.get("model")
        inertia = t.get("inertia") if name == "lwr4plus" else None
    physical = t.get("physical")
    t.done()
    return resolve_robot(name, inertia=inertia, locked_joints=locked, ee_frame=ee_frame, armature=arm, physical=physical)


def _controller(t: _Table, robot: Robot, dt: float = 1e-3):
    t.sizes["n"] = robot.nv
    kind = t.get("type")
    if kind in ("adaptive_gtc", "adaptive_slotine_li"):
        return _adaptive(t, robot, dt, kind)
    if kind == "task_gtc":
        from ..control.task import TaskGTC

        joints = t.get("joints")
        if not isinstance(joints, list) or not all(isinstance(j, (str, int)) for j in joints):
            raise ScenarioFileError(f"{t.key('joints')}: expected a list of joint names or indices, got {joints!r}")
        frame = t.get("frame")
        orientation = t.get("orientation")
        position = t.get("position")
        t.sizes["m"] = 3 * position + 3 * orientation + len(joints)
        ctrl = TaskGTC(robot, frame=frame, position=position, orientation=orientation, joints=joints,
                       K=t.get("K"), Omega=t.get("Omega"), H=t.get("H"), damped_fallback=t.get("damped_fallback"))
        t.done()
        return ctrl
    if kind in ("computed_torque", "pd_gravity"):
        g1, g2 = ("Kp", "Kd") if kind == "computed_torque" else ("K", "D")
        a, b = t.get(g1), t.get(g2)
        t.done()
        cls = control.ComputedTorque if kind == "computed_torque" else control.PDGravity
        return cls(robot, **{g1: a, g2: b})
    allow = t.get("allow_uncertified")
    if kind == "pd_plus":
        K, D = t.get("K"), t.get("D")
        t.done()
        return control.PDPlus(robot, K=K, D=D, allow_uncertified=allow)
    Omega = t.get("Omega")
    alpha = t.get("alpha")
    H = control.InertiaScaled(alpha, t.get("beta")) if alpha is not None else t.get("H")
    if kind == "slotine_li":
        t.done()
        return control.SlotineLi(robot, Omega=Omega, H=H, allow_uncertified=allow)
    if t.has("K_over_H"):
        if isinstance(H, control.InertiaScaled):
            raise ScenarioFileError(f"{t.key('K_over_H')}: needs a diagonal H, not alpha")
        K = t.get("K_over_H") * H
    else:
        K = t.get("K")
    t.done()
    return control.GTC(robot, K=K, Omega=Omega, H=H, allow_uncertified=allow)


def _names(t: _Table, k: str):
    v = t.get(k)
    if v is None:
        return None
    if not isinstance(v, list) or not all(isinstance(x, (str, int)) and not isinstance(x, bool) for x in v):
        raise ScenarioFileError(f"{t.key(k)}: expected a list of names, got {v!r}")
    return v


def _friction(t: _Table) -> plant.Friction:
    f = plant.Friction(t.get("viscous"), t.get("coulomb"), t.get("velocity_scale"))
    t.done()
    return f


def _adaptive(t: _Table, robot: Robot, dt: float, kind: str):
    from ..control import adaptive

    kw = dict(law=t.get("law"), dt=dt, Omega=t.get("Omega"), H=t.get("H"), allow_uncertified=t.get("allow_uncertified"))
    if kind == "adaptive_gtc":
        kw["K"] = t.get("K_over_H") * kw["H"] if t.has("K_over_H") else t.get("K")
    for k in ("Gamma", "gamma", "lower", "upper"):
        if t.has(k):
            kw[k] = t.get(k)
    kw["bodies"], kw["parameters"] = _names(t, "bodies"), _names(t, "parameters")
    kw["armature"] = t.get("armature")
    if t.has("friction"):
        kw["friction"] = _friction(t.get("friction"))
    kw["dead_zone"], kw["sigma"] = t.get("dead_zone"), t.get("sigma")
    floor = t.get("nearest_physical")
    if floor is not None:
        # only the bodies that adapt start from their nearest physical model: the others are the fixed model
        links = _core.body_links(robot._core)
        chosen = list(range(len(links))) if kw["bodies"] is None else adaptive._body_indices(kw["bodies"], len(links), links)
        if not chosen:
            raise ScenarioFileError(f"{t.key('nearest_physical')}: applies to the adapted bodies, and bodies = [] adapts none")
        try:
            kw["theta0"] = adaptive.nearest_physical(robot.inertial_parameters(), floor, bodies=chosen)
        except ValueError as e:  # the floor's bound: name the key
            raise ScenarioFileError(f"{t.key('nearest_physical')}: {e}") from None
    t.done()
    cls = adaptive.AdaptiveGTC if kind == "adaptive_gtc" else adaptive.AdaptiveSlotineLi
    return cls(robot, **kw)


def _trajectory(t: _Table, n: int, duration: float):
    t.sizes["n"] = n
    kind = t.get("type")
    if kind in ("cartesian_line", "cartesian_circle"):
        from ..control.task import CartesianCircle, CartesianLine

        jv = t.get("joint_values")
        if not isinstance(jv, list):
            raise ScenarioFileError(f"{t.key('joint_values')}: expected a list of numbers, got {jv!r}")
        if kind == "cartesian_line":
            e0, e1 = t.get("euler_start"), t.get("euler_end")
            tr = CartesianLine(t.get("p_start"), t.get("p_end"), t.get("duration", default=duration), e0, e1, [float(x) for x in jv])
        else:
            tr = CartesianCircle(t.get("center"), t.get("radius"), t.get("normal"), t.get("duration", default=duration),
                                 t.get("start_angle"), t.get("sweep"), t.get("euler"), [float(x) for x in jv])
        t.done()
        if tr.nv != n:
            raise ScenarioFileError(f"trajectory: expected {n} task coordinates (m = n), got {tr.nv}")
        return tr
    if kind == "hold":
        tr = trajectory.Hold(t.get("q"))
    elif kind == "sum_of_cosines":
        tr = trajectory.SumOfCosines(t.get("q0"), t.get("amplitudes"), t.get("periods"), t.get("duration", default=duration))
    else:
        cls = trajectory.CosineBlend if kind == "cosine_blend" else trajectory.Quintic
        tr = cls(t.get("q_start"), t.get("q_end"), t.get("duration", default=duration))
    t.done()
    return tr


def _plant(t: _Table, robot: Robot, base: Path) -> plant.PlantSpec:
    """[plant] for the controller's `robot` (the plant's arm unless [plant] robot is given)."""
    n = robot.nv
    t.sizes["n"] = n
    kw = {}
    if t.has("robot"):
        kw["robot"] = _robot(t.get("robot"), base)
    for k in ("mass_scale", "inertia_scale"):
        if t.has(k):
            kw[k] = t.get(k)
    if t.has("payload"):
        p = t.get("payload")
        kw["payload"] = plant.Payload(p.get("mass"), tuple(p.get("com")), None, p.get("link"))
        p.done()
    if t.has("friction"):
        kw["friction"] = _friction(t.get("friction"))
    if t.has("torque_limits"):
        v = t.get("torque_limits")
        kw["torque_limits"] = v if isinstance(v, bool) else t.vector("torque_limits", n)
    if t.has("measurement"):
        m = t.get("measurement")
        kw["measurement"] = plant.Measurement(m.get("q_noise_std"), m.get("velocity"), m.get("qd_noise_std"),
                                              m.get("velocity_cutoff"), m.get("delay_ticks"))
        m.done()
    for k in ("integrator", "substeps", "engine", "model"):
        if t.has(k):
            kw[k] = t.get(k)
    if t.has("elastic"):
        if kw.get("model") != "elastic":
            raise ScenarioFileError(f"{t.key('elastic')}: needs model = \"elastic\" in the same table")
        kw["elastic"] = _elastic(t.get("elastic"), kw.get("robot", robot))
    t.done()
    return plant.PlantSpec(**kw)


def _elastic(t: _Table, plant_robot: Robot) -> plant.ElasticJoints:
    """[plant.elastic] for the plant's arm: base = "lwr4plus" (the default) only on the LWR IV+,
    as PlantSpec.elastic_joints (the table's values are that arm's)."""
    n = plant_robot.nv
    base = t.get("base")
    if base == "lwr4plus" and not plant._is_lwr4plus(plant_robot):
        given = "the default" if not t.has("base") else "given"
        raise ScenarioFileError(f"{t.key('base')}: 'lwr4plus' ({given}) holds the LWR IV+'s joint values, the plant's arm is "
                                f"{plant_robot.name!r} ({n} joints): use base = \"none\" with stiffness and motor_inertia")
    kw = {}
    for k in ("stiffness", "motor_inertia"):
        if base == "none" or t.has(k):
            kw[k] = t.get(k, default=REQUIRED)
    for k in ("damping", "shaped_inertia", "torque_damping", "gear_ratio"):
        if t.has(k):
            kw[k] = t.get(k)
    if t.has("motor_friction"):
        kw["motor_friction"] = _friction(t.get("motor_friction"))
    for k in ("torque_rate", "torque_derivative_cutoff", "max_step_omega"):
        if t.has(k):
            kw[k] = t.get(k)
    if t.has("torque_noise_std"):
        v = t.get("torque_noise_std")
        if v < 0:
            raise ScenarioFileError(f"{t.key('torque_noise_std')}: expected a number >= 0 [Nm], got {v!r}")
        kw["torque_noise_std"] = v
    for k in ("torque_derivative", "position_sensor", "integrator"):
        if t.has(k):
            kw[k] = t.get(k)
    for k in ("encoder_counts", "substeps"):
        if t.has(k):
            v = t.get(k)
            if v < 0:
                raise ScenarioFileError(f"{t.key(k)}: expected a whole number >= 0, got {v!r}")
            kw[k] = v
    scale = t.get("stiffness_scale")
    t.done()
    try:
        ej = plant.ElasticJoints.lwr4plus(**kw) if base == "lwr4plus" else plant.ElasticJoints(**kw)
    except ValueError as e:  # a library check: name the table
        raise ScenarioFileError(f"{t.path}: {e}") from None
    if scale != 1.0:
        try:
            ej = dataclasses.replace(ej, stiffness=ej.arrays(n)["stiffness"] * scale)
        except ValueError as e:  # e.g. the scaled stiffness above its bound
            raise ScenarioFileError(f"{t.key('stiffness_scale')}: {e}") from None
    return ej


def _disturbance(t: _Table, robot: Robot):
    kind = t.get("type")
    if kind == "push":
        d = disturbances.FramePush(
            t.get("frame"), tuple(t.get("force")), t.get("stiffness"), t.get("damping"),
            None if not t.has("anchor") else tuple(t.get("anchor")),
            t.get("t_start"), t.get("t_end"), t.get("shape"), t.get("rise"),
        )
    else:
        joint = t.get("joint")
        if not isinstance(joint, (str, int)) or isinstance(joint, bool):
            raise ScenarioFileError(f"{t.key('joint')}: expected a joint name or index, got {joint!r}")
        try:
            disturbances._joint_index(robot, joint)
        except ValueError as e:
            raise ScenarioFileError(f"{t.key('joint')}: {str(e).removeprefix('joint: ')}") from None
        value = t.get("value")
        if kind == "step":
            d = disturbances.Step(joint, value, t.get("t_start"), t.get("t_end"))
        elif kind == "ramp":
            d = disturbances.Ramp(joint, value, t.get("t_start"), t.get("t_rise"), t.get("t_end"))
        else:
            d = disturbances.Pulse(joint, value, t.get("t_start"), t.get("width"))
    t.done()
    return d


def _hardware(t: _Table) -> FrankaSpec:
    kw = {k: t.get(k) for k in FrankaSpec.__dataclass_fields__ if t.has(k)}
    t.done()
    for k in ("torque_limits", "collision_torque", "collision_force"):
        if kw.get(k) is not None:
            kw[k] = tuple(float(x) for x in kw[k])
    try:
        return FrankaSpec(**kw)
    except ValueError as e:
        raise ScenarioFileError(f"hardware.{e}") from None


def load_scenario(path, *, duration=None) -> Scenario:
    """Read a scenario file; `duration` [s] overrides the file's (e.g. for a short check)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise
    except tomllib.TOMLDecodeError as e:
        raise ScenarioFileError(f"{path}: not valid TOML: {e}") from None
    top = _Table("", data)
    name = top.get("name", default=path.stem)
    file_duration = top.get("duration")
    dt = top.get("dt")
    seed = top.get("seed")
    observer_gain = top.get("observer_gain")
    max_error = top.get("max_error")
    q0 = None
    try:
        robot = _robot(top.get("robot"), path.parent)
        top.sizes["n"] = robot.nv
        if top.has("q0"):
            q0 = top.get("q0")
        ctrl = _controller(top.get("controller"), robot, dt)
        traj = _trajectory(top.get("trajectory"), robot.nv, file_duration)
        plant_spec = _plant(top.get("plant"), robot, path.parent) if top.has("plant") else plant.PlantSpec()
        dist = top.get("disturbances")
        if not isinstance(dist, list):
            raise ScenarioFileError(f"disturbances: expected an array of tables ([[disturbances]]), got {dist!r}")
        dist = [_disturbance(_Table(f"disturbances[{i}]", d, "disturbances"), robot) for i, d in enumerate(dist)]
        hardware = _hardware(top.get("hardware")) if top.has("hardware") else None
    except ScenarioFileError:
        raise
    except ValueError as e:  # a library check: prefix the file
        raise ScenarioFileError(f"{path}: {e}") from None
    top.done()
    try:
        return Scenario(
            robot=robot, controller=ctrl, trajectory=traj, duration=file_duration if duration is None else float(duration),
            plant=plant_spec, disturbances=tuple(dist), dt=dt, seed=seed, observer_gain=observer_gain,
            max_error=max_error, name=name, q0=q0, hardware=hardware,
        )
    except ValueError as e:  # e.g. seed out of range: the key is the scenario's own
        raise ScenarioFileError(f"{path}: {e}") from None
