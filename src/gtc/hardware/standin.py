"""An in-process stand-in of pylibfranka's interface: a robot that holds still.

    client = standin.client(robot, q0)                  # a module-like object with Robot, Torques, ...
    gtc.hardware.franka.run(scenario, robot_ip="standin", client=client)

It answers every call of the loop (read_once, load_model from `robot`,
start_torque_control, readOnce at 1 ms per tick, writeOnce), records what it is
sent, and can be told to fail: a reflex at a tick, leaving Move at a tick, or a
machine without real-time scheduling. Its arm does not move. It exists to measure
the loop's own cost without a network (benchmarks/fr3_loop.py) and to test the
error paths a simulator does not produce (tests/test_franka_errors.py); the
physics of a run is tested against franky-sim.
"""

from __future__ import annotations

import enum
import time
from typing import Optional

import numpy as np


class RobotMode(enum.Enum):
    Idle = 0
    Move = 1
    Reflex = 2


class ControlException(RuntimeError):
    pass


class RealtimeException(RuntimeError):
    pass


class RealtimeConfig:
    kIgnore, kEnforce = "ignore", "enforce"


class Duration:
    def __init__(self, s: float):
        self.s = s

    def to_sec(self) -> float:
        return self.s


class Torques:
    def __init__(self, tau):
        self.tau, self.motion_finished = list(tau), False


class State:
    """The fields of pylibfranka's RobotState that gtc reads, of an arm at rest at q."""

    def __init__(self, robot, q):
        self.q, self.dq = list(q), [0.0] * robot.nv
        self.tau_J = list(robot.gravity(np.asarray(q, dtype=float)))
        self.tau_J_d = [0.0] * robot.nv
        self.O_ddP_O = [0.0, 0.0, -9.81]
        self.m_ee, self.m_load = 0.73, 0.0
        self.robot_mode = RobotMode.Idle
        self.current_errors = self.last_motion_errors = ""
        self.control_command_success_rate = 1.0


def client(robot, q0, *, reflex_at: Optional[int] = None, leave_move_at: Optional[int] = None,
           realtime_exception: bool = False, period: float = 0.0):
    """(a module-like client, its record): the record counts automatic_error_recovery
    calls ("recovery"), keeps the RealtimeConfig it was given ("config") and every
    command written ("written": (tau, motion_finished)). period [s] > 0: readOnce
    returns no sooner than period after the previous one (sleeping, as a loop waits
    for the robot's next state), so that the loop runs paced like on a robot, with
    its caches cooling between ticks; 0: back to back."""
    record = {"recovery": 0, "config": None, "written": []}

    class Model:
        def gravity(self, s):
            return list(robot.gravity(np.asarray(s.q)))

        def mass(self, s):
            return list((robot.mass_matrix(np.asarray(s.q)) - np.diag(robot.armature)).ravel(order="F"))

        def coriolis(self, s):
            q, qd = np.asarray(s.q), np.asarray(s.dq)
            return list(robot.coriolis_matrix(q, qd) @ qd)

    class Control:
        def __init__(self):
            self.k, self.last = 0, None
            self.state = State(robot, q0)
            self.state.robot_mode = RobotMode.Move

        def readOnce(self):
            if period > 0 and self.last is not None:
                while time.perf_counter() - self.last < period:
                    time.sleep(min(2e-4, period / 5))
            self.last = time.perf_counter()
            if reflex_at is not None and self.k == reflex_at:
                raise ControlException("libfranka: Move command aborted: motion aborted by reflex! [\"joint_reflex\"]")
            if leave_move_at is not None and self.k >= leave_move_at:
                self.state.robot_mode = RobotMode.Reflex
                self.state.current_errors = "[\"cartesian_reflex\"]"
            d = Duration(0.0 if self.k == 0 else 1e-3)
            self.k += 1
            return self.state, d

        def writeOnce(self, cmd):
            record["written"].append((cmd.tau, cmd.motion_finished))
            self.state.tau_J_d = cmd.tau

    class Robot:
        def __init__(self, ip, config):
            if realtime_exception and config == RealtimeConfig.kEnforce:
                raise RealtimeException("libfranka: Running kernel does not have realtime capabilities.")
            record["config"] = config

        def automatic_error_recovery(self):
            record["recovery"] += 1

        def read_once(self):
            return State(robot, q0)

        def load_model(self):
            return Model()

        def start_torque_control(self):
            return Control()

    ns = dict(Robot=Robot, Torques=Torques, RealtimeConfig=RealtimeConfig, ControlException=ControlException,
              RealtimeException=RealtimeException, RobotMode=RobotMode, __version__="stand-in")
    return type("standin_pylibfranka", (), ns), record
