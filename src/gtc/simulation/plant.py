"""The simulated plant: its model, friction, torque limits, measurement, pushes.

    plant = gtc.PlantSpec(
        robot=gtc.Robot.lwr4plus("cad", armature=...),   # default: the controller's model
        mass_scale=1.1, payload=gtc.Payload(1.5),          # model mismatch
        friction=gtc.Friction(viscous=0.5, coulomb=0.3),
        torque_limits=True,                                # saturate at the robot's limits
        measurement=gtc.Measurement(q_noise_std=1e-4, velocity="filtered_difference", delay_ticks=1),
    )

Every part is off by default: the default plant is the controller's own model,
perfectly measured, integrated with RK4 once per control period (its accelerations
from CRBA + L D L^T; forward_dynamics="aba" gives Pinocchio's ABA, the same to rounding).

The elastic plant (``model="elastic"``): the same options on an arm with
elastic joints behind a joint torque controller (gtc::ElasticPlant):

    plant = gtc.PlantSpec(
        robot=gtc.Robot.lwr4plus("cad"),                   # the link side, no armature
        model="elastic",
        elastic=gtc.ElasticJoints.lwr4plus(torque_noise_std=0.05),   # the parameter table's values
        measurement=gtc.Measurement(q_noise_std=2e-5, velocity="filtered_difference", delay_ticks=1),
    )
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Optional, Sequence, Union

import numpy as np

from .. import _checks
from .._core import MAX_STEPS_PER_TICK, ModelError
from ..models._urdf import perturbed_urdf  # the URDF edit lives with the models (gtc.models.fr3 uses it too)
from ..models.robot import Robot

Vec = Union[float, Sequence[float], np.ndarray]

VELOCITY_SENSORS = ("true", "noisy", "filtered_difference")
INTEGRATORS = ("rk4", "semi_implicit_euler")
# how the Pinocchio plant computes qdd = M^-1 (tau - C qd - g): "cholesky" (CRBA +
# L D L^T of M + one RNEA pass, the default: cheaper on 7-joint arms) or "aba"
# (Pinocchio's articulated-body algorithm); equal to rounding, they differ in
# cost only (benchmarks/RESULTS.md)
FORWARD_DYNAMICS = ("aba", "cholesky")
ENGINES = ("pinocchio", "mujoco")
MODELS = ("rigid", "elastic")
POSITION_SENSORS = ("motor", "link")
TORQUE_DERIVATIVES = ("filtered_difference", "true")
ELASTIC_INTEGRATORS = ("trapezoidal", "rk4")
# MAX_STEPS_PER_TICK (100000, gtc::kMaxStepsPerTick in elastic_plant.hpp): the work
# bound of both plants, integrator steps per control period (the rigid plant's
# substeps; the elastic plant's torque-loop periods times its substeps, checked when
# it is built, where dt is known). Each step is at least one forward dynamics (about
# 1 us on a 7-joint arm): about 0.1 s of computing per control tick at the bound.
_MAX_COUNTS = 2**63 - 1  # encoder_counts is a 64-bit integer in the core
# the stiffest joint spring [Nm/rad]: 100 Nm deflect it by 1e-10 rad, rigid for every
# purpose of a simulation (use model="rigid" with the rotor inertia as armature); and
# the strongest joint or torque-loop damper [Nms/rad], for the same reason (100 Nm move
# it at 1e-10 rad/s). The bounds keep the spring mode's analysis finite (the sampled-data
# check's lifted loop, expm of K_J h / B and D_J h / B: numpy's "infs or NaNs" above them)
MAX_STIFFNESS = 1e12
MAX_DAMPING = 1e12
# the heaviest motor (B = N^2 J_m, reflected) or shaped inertia [kg m^2], beyond any
# joint's (the LWR's are 1.2 to 3.4); far above it the torque loop's gain B / B_theta
# and the analysis overflow
MAX_INERTIA = 1e6
_BOUNDED = {"stiffness": (MAX_STIFFNESS, "Nm/rad", "MAX_STIFFNESS: stiffer is rigid for every purpose; use model='rigid' "
                          "with the rotor inertia as armature"),
            "damping": (MAX_DAMPING, "Nms/rad", "MAX_DAMPING: a stronger damper locks the joint for every purpose"),
            "torque_damping": (MAX_DAMPING, "Nms/rad", "MAX_DAMPING: a stronger damper locks the joint for every purpose"),
            "motor_inertia": (MAX_INERTIA, "kg m^2", "MAX_INERTIA: beyond any joint's rotor"),
            "shaped_inertia": (MAX_INERTIA, "kg m^2", "MAX_INERTIA: beyond any joint's rotor")}


def _bounded_whole(name: str, v, minimum: int, maximum: int, why: str) -> int:
    """A whole number in [minimum, maximum] (ValueError naming `name`; `why` says what the maximum is)."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer, float, np.floating)) \
            or (isinstance(v, (float, np.floating)) and not np.isfinite(v)) or int(v) != v or v < minimum:
        raise ValueError(f"{name}: expected a whole number >= {minimum}, got {_checks.show(v)}")
    if v > maximum:
        raise ValueError(f"{name}: expected a whole number <= {maximum} ({why}), got {_checks.show(v)}")
    return int(v)


def _nonneg_values(name: str, x, strict: bool = False) -> None:
    """x: a scalar or a vector of finite values >= 0 (> 0 if strict; its size is
    checked against the robot when the plant is built), else ValueError naming `name`."""
    a = _checks.real_array(name, x, "a scalar or (nv,) of numbers")
    if a.ndim > 1:
        raise ValueError(f"{name}: expected a scalar or shape (nv,), got {a.shape}")
    v = a.reshape(-1)
    bad = np.flatnonzero(~(np.isfinite(v) & ((v > 0) if strict else (v >= 0))))
    if bad.size:
        raise ValueError(f"{name}{'' if a.ndim == 0 else f'[{bad[0]}]'}: expected a finite value {'>' if strict else '>='} 0, "
                         f"got {v[bad[0]]}")


def _nonneg(name: str, x, n: int) -> np.ndarray:
    a = _checks.diagonal(name, x, n, what="")
    bad = np.flatnonzero(~(np.isfinite(a) & (a >= 0)))
    if bad.size:
        raise ValueError(f"{name}[{bad[0]}]: expected a finite value >= 0, got {a[bad[0]]}")
    return a


@dataclass(frozen=True)
class Friction:
    """Joint friction: -viscous qd - coulomb tanh(qd / velocity_scale) [Nm]."""

    viscous: Vec = 0.0  # [Nms/rad]
    coulomb: Vec = 0.0  # [Nm]
    velocity_scale: float = 0.01  # [rad/s]: the smooth zone around zero velocity

    def __post_init__(self):
        _nonneg_values("friction.viscous", self.viscous)
        _nonneg_values("friction.coulomb", self.coulomb)
        _checks.finite_number("friction.velocity_scale", self.velocity_scale, minimum=0.0, strict=True, unit="[rad/s]")


@dataclass(frozen=True)
class Measurement:
    """What the controller sees: q + N(0, q_noise_std^2); a velocity that is
    "true", "noisy" (qd + N(0, qd_noise_std^2)) or "filtered_difference"
    (first-order low-pass at velocity_cutoff [Hz] of the measured-position
    difference); both delayed by delay_ticks control periods."""

    q_noise_std: float = 0.0  # [rad]
    velocity: str = "true"
    qd_noise_std: float = 0.0  # [rad/s]
    velocity_cutoff: float = 100.0  # [Hz]
    delay_ticks: int = 0

    def __post_init__(self):
        if not isinstance(self.velocity, str) or self.velocity not in VELOCITY_SENSORS:
            raise ValueError(f"velocity: expected one of {', '.join(map(repr, VELOCITY_SENSORS))}, got {self.velocity!r}")
        _checks.finite_number("q_noise_std", self.q_noise_std, minimum=0.0, unit="[rad]")
        _checks.finite_number("qd_noise_std", self.qd_noise_std, minimum=0.0, unit="[rad/s]")
        _checks.finite_number("velocity_cutoff", self.velocity_cutoff, minimum=0.0, strict=True, unit="[Hz]")
        _checks.whole("delay_ticks", self.delay_ticks, 0)


@dataclass(frozen=True)
class Payload:
    """An unmodelled load fixed to a link (default: the end-effector frame's link):
    mass [kg], centre of mass in that link's frame [m], inertia about the CoM
    (ixx, iyy, izz) [kg m^2] (default: a 5 cm solid sphere)."""

    mass: float
    com: Sequence[float] = (0.0, 0.0, 0.05)
    inertia: Optional[Sequence[float]] = None
    link: Optional[str] = None


def _positive(name: str, x, n: int) -> np.ndarray:
    a = _checks.diagonal(name, x, n, what="")
    bad = np.flatnonzero(~(np.isfinite(a) & (a > 0)))
    if bad.size:
        raise ValueError(f"{name}[{bad[0]}]: expected a finite value > 0, got {a[bad[0]]}")
    return a


def _finite_number(name: str, v, positive: bool = True) -> float:
    v = _checks.number(name, v)
    if not (np.isfinite(v) and (v > 0 if positive else v >= 0)):
        raise ValueError(f"{name}: expected a finite value {'> 0' if positive else '>= 0'}, got {v}")
    return v


@dataclass(frozen=True)
class ElasticJoints:
    """Elastic joints (Spong) behind a joint torque controller, per joint:

        M(q) qdd + C qd + g = tau_J + tau_ext - tau_f,link      (PlantSpec.friction: link side)
        B theta_dd + tau_J  = tau_m - tau_f,motor               (motor_friction)
        tau_J = K_J (theta - q) + D_J (theta_d - qd)
        tau_m = B B_theta^-1 (u - D K_J^-1 tau_J_dot~) + (I - B B_theta^-1) tau_J~   at torque_rate

    u is the controller's torque (held over dt), tau_J~ the torque sensor
    (noise torque_noise_std [Nm]), tau_J_dot~ its derivative estimate. With the
    link locked the torque loop is B_theta theta_dd + tau_J + D K_J^-1 tau_J_dot = u.
    The controller measures q~ = theta~ - tau_J~ / K_J ("motor", the LWR) or a
    link encoder ("link"); encoder_counts quantizes the encoder (per revolution
    of its shaft: the motor's, gear_ratio N turns per joint turn, or the link's),
    0 is exact. See cpp/include/gtc/elastic_plant.hpp for the integration
    (substeps = 0: chosen from the stiffest spring mode).
    gtc.ElasticJoints.lwr4plus() holds the LWR IV+ values of
    gtc.models.lwr4plus_elastic (each with its source and status)."""

    stiffness: Vec  # K_J [Nm/rad], > 0
    motor_inertia: Vec  # B = N^2 J_m [kg m^2], > 0
    damping: Vec = 0.0  # D_J [Nms/rad]
    motor_friction: Optional[Friction] = None  # motor side, its velocity_scale shared with the link's
    shaped_inertia: Optional[Vec] = None  # B_theta [kg m^2]; None: B (no inertia shaping)
    torque_damping: Vec = 0.0  # D [Nms/rad]
    torque_rate: float = 3000.0  # [Hz]; torque_rate * dt must be a whole number
    torque_noise_std: float = 0.0  # [Nm]
    torque_derivative: str = "filtered_difference"  # or "true": K_J (theta_d - qd)
    torque_derivative_cutoff: float = 500.0  # [Hz]
    position_sensor: str = "motor"  # or "link"
    encoder_counts: int = 0  # per revolution of the encoder shaft; 0: exact
    gear_ratio: Vec = 1.0  # N, motor turns per joint turn (the motor encoder's quantum)
    integrator: str = "trapezoidal"  # or "rk4" (explicit, for comparison)
    substeps: int = 0  # integrator steps per torque-loop period; 0: automatic
    max_step_omega: float = 1.0  # automatic substeps: h omega_max <= this

    def __post_init__(self):
        for name, choices in (("torque_derivative", TORQUE_DERIVATIVES), ("position_sensor", POSITION_SENSORS),
                              ("integrator", ELASTIC_INTEGRATORS)):
            v = getattr(self, name)
            if v not in choices:
                raise ValueError(f"elastic.{name}: expected one of {', '.join(map(repr, choices))}, got {v!r}")
        for name in _BOUNDED:
            _upper_bound(name, getattr(self, name))
        _finite_number("elastic.torque_rate", self.torque_rate)
        _finite_number("elastic.torque_noise_std", self.torque_noise_std, positive=False)
        _finite_number("elastic.torque_derivative_cutoff", self.torque_derivative_cutoff)
        _finite_number("elastic.max_step_omega", self.max_step_omega)
        _bounded_whole("elastic.encoder_counts", self.encoder_counts, 0, _MAX_COUNTS, "the core's 64-bit integer")
        _bounded_whole("elastic.substeps", self.substeps, 0, MAX_STEPS_PER_TICK,
                       "the work bound: integrator steps per control period, gtc.simulation.plant.MAX_STEPS_PER_TICK")
        if self.motor_friction is not None and not isinstance(self.motor_friction, Friction):
            raise ValueError(f"elastic.motor_friction: expected a gtc.Friction, got {type(self.motor_friction).__name__}")

    @classmethod
    def lwr4plus(cls, **changes) -> "ElasticJoints":
        """The LWR IV+ of gtc.models.lwr4plus_elastic (K_J from the paper, B and N
        iiwa estimates, the rest documented assumptions); keywords replace fields."""
        from ..models import lwr4plus_elastic as p

        base = cls(
            stiffness=p.value("stiffness"), motor_inertia=p.value("motor_inertia"), damping=p.value("damping"),
            motor_friction=Friction(p.value("motor_viscous"), p.value("motor_coulomb"), 0.01),
            shaped_inertia=p.value("shaped_inertia"), torque_damping=p.value("torque_damping"),
            torque_rate=float(p.value("torque_rate")[0]),
            torque_derivative_cutoff=float(p.value("torque_derivative_cutoff")[0]),
            gear_ratio=p.value("gear_ratio"),
        )
        return dataclasses.replace(base, **changes)

    def arrays(self, n: int) -> dict:
        """The per-joint parameters as checked (n,) arrays (messages name elastic.<field>[i])."""
        fr = self.motor_friction
        for name in _BOUNDED:
            _upper_bound(name, getattr(self, name))
        return {
            "stiffness": _positive("elastic.stiffness", self.stiffness, n),
            "motor_inertia": _positive("elastic.motor_inertia", self.motor_inertia, n),
            "damping": _nonneg("elastic.damping", self.damping, n),
            "motor_viscous": np.zeros(n) if fr is None else _nonneg("elastic.motor_friction.viscous", fr.viscous, n),
            "motor_coulomb": np.zeros(n) if fr is None else _nonneg("elastic.motor_friction.coulomb", fr.coulomb, n),
            "shaped_inertia": np.zeros(0) if self.shaped_inertia is None else _positive("elastic.shaped_inertia", self.shaped_inertia, n),
            "torque_damping": _nonneg("elastic.torque_damping", self.torque_damping, n),
            "gear_ratio": _positive("elastic.gear_ratio", self.gear_ratio, n),
        }


def _upper_bound(field: str, x) -> None:
    """Refuse an elastic.<field> value above its bound in _BOUNDED (a value check only:
    shapes, signs and types are arrays()'s)."""
    maximum, unit, why = _BOUNDED[field]
    if np.iscomplexobj(x):
        return  # not real numbers: arrays() names it
    try:
        v = np.asarray(x, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        return  # not numbers: arrays() names it
    big = np.flatnonzero(v > maximum)
    if big.size:
        i = int(big[0])
        raise ValueError(f"elastic.{field}{'' if np.ndim(x) == 0 else f'[{i}]'}: expected at most {maximum:g} {unit} "
                         f"(gtc.simulation.plant.{why}), got {v[i]:g}")


def _is_lwr4plus(robot: Robot) -> bool:
    from ..models.lwr4plus import JOINT_NAMES

    return tuple(robot.joint_names) == JOINT_NAMES and robot.name == "kuka_lwr4plus"


@dataclass(frozen=True)
class PlantSpec:
    """The simulated arm of a Scenario: its model, what it adds (payload, friction,
    torque limits), what the controller measures, and how it is integrated.

    Parameters
    ----------
    robot
        The plant's gtc.Robot; None: the controller's model. Give it the rotor inertia
        (``armature``) of a torque-controlled arm.
    mass_scale, inertia_scale
        Every link mass, and every link inertia about its centre of mass, times this
        (> 0): a model error in one number.
    payload
        A Payload (mass [kg], centre of mass [m], inertia [kg m^2]) fixed to a link.
    friction
        Joint Friction: viscous [Nms/rad] and Coulomb [Nm].
    torque_limits
        False (default): none; True: the plant robot's URDF limits; or values [Nm],
        a scalar or (nv,). A saturated torque counts in ``Result.saturated_ticks``.
    measurement
        What the controller sees: a Measurement (position noise [rad], the velocity
        sensor and its filter cut-off [Hz], delay in control ticks).
    integrator, substeps
        The rigid plant's integrator (``"rk4"``, ...) and its steps per control period.
    engine
        ``"pinocchio"`` (default) or ``"mujoco"``, the independent cross-check (rigid
        plant only).
    forward_dynamics
        The Pinocchio plant's method: ``"cholesky"`` (default) or ``"aba"``.
    model
        ``"rigid"`` (default, eq. 1) or ``"elastic"``: elastic joints behind a joint
        torque loop (docs: "The elastic plant").
    elastic
        The ElasticJoints of ``model="elastic"``; None: the LWR IV+'s values.

    Examples
    --------
    >>> import gtc
    >>> plant = gtc.PlantSpec(robot=gtc.Robot.lwr4plus("cad", armature=0.05), mass_scale=1.05,
    ...                       friction=gtc.Friction(viscous=0.5, coulomb=0.2), torque_limits=True,
    ...                       measurement=gtc.Measurement(q_noise_std=1e-5, velocity="filtered_difference", delay_ticks=1))
    >>> plant.model, plant.measurement.delay_ticks
    ('rigid', 1)
    """

    robot: Optional[Robot] = None  # None: the controller's model
    mass_scale: float = 1.0  # every link mass times this
    inertia_scale: float = 1.0  # every link inertia (about its CoM) times this
    payload: Optional[Payload] = None
    friction: Optional[Friction] = None
    torque_limits: Union[bool, Vec] = False  # True: the plant robot's limits; or values [Nm]
    measurement: Measurement = field(default_factory=Measurement)
    integrator: str = "rk4"
    substeps: int = 1  # integrator steps per control period
    engine: str = "pinocchio"  # or "mujoco": the independent cross-check (rigid body only)
    forward_dynamics: str = "cholesky"  # the Pinocchio plant's method: "cholesky" or "aba" (FORWARD_DYNAMICS)
    model: str = "rigid"  # or "elastic": elastic joints behind a joint torque controller
    elastic: Optional[ElasticJoints] = None  # model="elastic"; None: ElasticJoints.lwr4plus() on the LWR

    def __post_init__(self):
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator: expected one of {', '.join(map(repr, INTEGRATORS))}, got {self.integrator!r}")
        if self.engine not in ENGINES:
            raise ValueError(f"engine: expected one of {', '.join(map(repr, ENGINES))}, got {self.engine!r}")
        if self.forward_dynamics not in FORWARD_DYNAMICS:
            raise ValueError(
                f"forward_dynamics: expected one of {', '.join(map(repr, FORWARD_DYNAMICS))}, got {self.forward_dynamics!r}"
            )
        if self.engine == "mujoco" and self.forward_dynamics != PlantSpec.forward_dynamics:
            raise ValueError(f"forward_dynamics: applies to the 'pinocchio' engine only, got {self.forward_dynamics!r} with engine 'mujoco'")
        for name in ("mass_scale", "inertia_scale"):
            _checks.finite_number(name, getattr(self, name), minimum=0.0, strict=True)
        _bounded_whole("substeps", self.substeps, 1, MAX_STEPS_PER_TICK,
                       "the work bound: integrator steps per control period, gtc.simulation.plant.MAX_STEPS_PER_TICK")
        if not isinstance(self.torque_limits, bool) and self.torque_limits is not None:
            _nonneg_values("torque_limits", self.torque_limits, strict=True)  # [Nm]: a limit of 0 allows no torque
        if self.model not in MODELS:
            raise ValueError(f"model: expected one of {', '.join(map(repr, MODELS))}, got {self.model!r}")
        if self.elastic is not None and not isinstance(self.elastic, ElasticJoints):
            raise ValueError(f"elastic: expected a gtc.ElasticJoints, got {type(self.elastic).__name__}")
        if self.model == "rigid" and self.elastic is not None:
            raise ValueError("elastic: given, but model is 'rigid': set model='elastic' to use it")
        if self.model == "elastic":
            if self.engine != "pinocchio":
                raise ValueError(f"engine: the elastic plant runs on 'pinocchio' only, got {self.engine!r}")
            if self.integrator != "rk4" or self.substeps != 1:
                raise ValueError("integrator, substeps: apply to the rigid plant; the elastic plant has its own "
                                 f"(elastic.integrator, elastic.substeps), got {self.integrator!r}, {self.substeps}")

    def elastic_joints(self, plant_robot: Robot) -> ElasticJoints:
        """The elastic joints of model="elastic": the given ones, or the LWR IV+'s
        table when the plant is the built-in LWR."""
        if self.elastic is not None:
            return self.elastic
        if _is_lwr4plus(plant_robot):
            return ElasticJoints.lwr4plus()
        raise ValueError(f"elastic: required for model='elastic' on {plant_robot.name!r} (the built-in values, "
                         "gtc.ElasticJoints.lwr4plus(), are the LWR IV+'s)")

    def plant_robot(self, controller_robot: Robot) -> Robot:
        """The plant's model: the given one or the controller's, perturbed."""
        base = self.robot if self.robot is not None else controller_robot
        if self.mass_scale == 1.0 and self.inertia_scale == 1.0 and self.payload is None:
            return base
        if base.urdf is None:
            raise ValueError("plant: mass_scale, inertia_scale and payload need a robot built from a URDF")
        xml = perturbed_urdf(base.urdf, self.mass_scale, self.inertia_scale, self.payload, base)
        try:
            return base.rebuilt(xml, source=f"{base.source}, perturbed")
        except ModelError as e:  # the perturbation made the model unusable: name what the user set
            given = [f"{k} = {getattr(self, k)!r}" for k in ("mass_scale", "inertia_scale", "payload")
                     if getattr(self, k) != getattr(PlantSpec, k)]
            raise ValueError(f"{', '.join(k.split(' =')[0] for k in given)}: the perturbed plant model is refused "
                             f"({', '.join(given)}): {e}") from None
