"""How a scenario runs on a robot: the [hardware] table of a scenario file, as data.

    [hardware]
    robot_ip = "172.16.0.2"     # the command line's --robot-ip overrides it
    realtime = "auto"           # auto: "ignore" on a loopback address (a simulator), "enforce" elsewhere
    max_torque_rate = 990.0     # [Nm/s] (FCI stops the robot above 1000)
    torque_limits = [87, 87, 87, 87, 12, 12, 12]   # [Nm] on the command tau_d
    max_start_distance = 0.5    # [rad]: farther from the trajectory's start is refused
    start_speed = 0.2           # [rad/s]: peak joint speed of the move to the start
    ramp_down = 0.5             # [s]: the damped fade of the command to zero at the end
    recover = false             # automatic_error_recovery() before the motion
    model_check = "refuse"      # the start-up model comparison: refuse, warn or off
    gravity_tolerance = 2.0     # [Nm]: |g(q) - tau_J at rest| per joint
    mass_tolerance = 0.1        # ||M - M_robot||_F / ||M_robot||_F (armature excluded)
    collision_torque = [...]    # optional: set_collision_behavior thresholds [Nm] (7)
    collision_force = [...]     # optional: [N, Nm] (6)

Nothing here imports the robot's client: a scenario with a [hardware] table
loads and simulates on a machine without pylibfranka.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from ..models.fr3 import TORQUE_LIMITS
from .command import FCI_MAX_TORQUE_RATE

REALTIME = ("auto", "enforce", "ignore")
MODEL_CHECKS = ("refuse", "warn", "off")


def _positive(name: str, v, unit: str, upper: Optional[float] = None) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{name}: expected a number {unit}, got {v!r}")
    v = float(v)
    if not (math.isfinite(v) and v > 0) or (upper is not None and v > upper):
        bound = f"in (0, {upper:g}]" if upper is not None else "> 0"
        raise ValueError(f"{name}: expected a finite number {bound} {unit}, got {v!r}")
    return v


def _vector(name: str, v, n: int, unit: str, upper=None) -> tuple:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ValueError(f"{name}: expected {n} numbers {unit}, got {v!r}")
    return tuple(_positive(f"{name}[{i}]", x, unit, None if upper is None else upper[i]) for i, x in enumerate(v))


@dataclass(frozen=True)
class FrankaSpec:
    """The [hardware] table (module docstring): how gtc.hardware.run drives an FR3."""

    robot_ip: Optional[str] = None
    realtime: str = "auto"
    max_torque_rate: float = 990.0  # [Nm/s]
    torque_limits: tuple = TORQUE_LIMITS  # [Nm]
    max_start_distance: float = 0.5  # [rad]
    start_speed: float = 0.2  # [rad/s]
    ramp_down: float = 0.5  # [s]
    recover: bool = False
    model_check: str = "refuse"
    gravity_tolerance: float = 2.0  # [Nm]
    mass_tolerance: float = 0.1
    collision_torque: Optional[tuple] = None  # [Nm], 7
    collision_force: Optional[tuple] = None  # [N, Nm], 6

    def __post_init__(self):
        if self.robot_ip is not None and (not isinstance(self.robot_ip, str) or not self.robot_ip.strip()):
            raise ValueError(f"robot_ip: expected a host name or IP address, got {self.robot_ip!r}")
        if self.realtime not in REALTIME:
            raise ValueError(f"realtime: expected one of {', '.join(map(repr, REALTIME))}, got {self.realtime!r}")
        if self.model_check not in MODEL_CHECKS:
            raise ValueError(f"model_check: expected one of {', '.join(map(repr, MODEL_CHECKS))}, got {self.model_check!r}")
        if not isinstance(self.recover, bool):
            raise ValueError(f"recover: expected true or false, got {self.recover!r}")
        set_ = lambda k, v: object.__setattr__(self, k, v)
        set_("max_torque_rate", _positive("max_torque_rate", self.max_torque_rate, "[Nm/s]", FCI_MAX_TORQUE_RATE))
        set_("torque_limits", _vector("torque_limits", list(self.torque_limits), 7, "[Nm]", TORQUE_LIMITS))
        for k, unit in (("max_start_distance", "[rad]"), ("start_speed", "[rad/s]"), ("ramp_down", "[s]"),
                        ("gravity_tolerance", "[Nm]"), ("mass_tolerance", "(relative)")):
            set_(k, _positive(k, getattr(self, k), unit))
        if self.collision_torque is not None:
            set_("collision_torque", _vector("collision_torque", list(self.collision_torque), 7, "[Nm]"))
        if self.collision_force is not None:
            set_("collision_force", _vector("collision_force", list(self.collision_force), 6, "[N, Nm]"))
        if (self.collision_torque is None) != (self.collision_force is None):
            raise ValueError("collision_torque, collision_force: give both (set_collision_behavior takes both) or neither, "
                             f"got collision_torque = {self.collision_torque!r}, collision_force = {self.collision_force!r}")

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}
