"""The FR3 loop's error paths that franky-sim cannot produce (a reflex, a robot that
leaves Move, a machine without real-time scheduling, error recovery), on an
in-process stand-in of pylibfranka's interface: a robot that holds still and
reports what it is told. The end-to-end behaviour is tested against franky-sim in
test_franka.py; this file needs no simulator and no pylibfranka."""

from __future__ import annotations

import dataclasses
import enum
import warnings
from pathlib import Path

import numpy as np
import pytest

import gtc
from gtc.hardware import franka
from gtc.hardware.franka import RealtimeWarning, RobotRunError
from gtc.simulation.scenario_file import load_scenario

pytest.importorskip("franky_sim", reason="the FR3 URDF is located in franky-sim (gtc[franka])")

EXAMPLE = Path(__file__).parent.parent / "examples" / "fr3_tracking.toml"


class Mode(enum.Enum):
    Idle = 0
    Move = 1
    Reflex = 2


class FakeState:
    def __init__(self, robot, q):
        self.q, self.dq = list(q), [0.0] * 7
        self.tau_J = list(robot.gravity(np.asarray(q)))
        self.tau_J_d = [0.0] * 7
        self.O_ddP_O = [0.0, 0.0, -9.81]
        self.m_ee, self.m_load = 0.73, 0.0
        self.robot_mode = Mode.Idle
        self.current_errors = self.last_motion_errors = ""
        self.control_command_success_rate = 1.0


class FakeDuration:
    def __init__(self, s):
        self.s = s

    def to_sec(self):
        return self.s


def fake_client(robot, q0, *, reflex_at=None, leave_move_at=None, realtime_exception=False):
    """A pylibfranka stand-in whose arm holds still at q0 (its model is `robot`)."""
    calls = {"recovery": 0, "config": None, "written": []}

    class ControlException(RuntimeError):
        pass

    class RealtimeException(RuntimeError):
        pass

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
            self.k = 0
            self.state = FakeState(robot, q0)
            self.state.robot_mode = Mode.Move

        def readOnce(self):
            if reflex_at is not None and self.k == reflex_at:
                raise ControlException("libfranka: Move command aborted: motion aborted by reflex! [\"joint_reflex\"]")
            if leave_move_at is not None and self.k >= leave_move_at:
                self.state.robot_mode = Mode.Reflex
                self.state.current_errors = "[\"cartesian_reflex\"]"
            d = FakeDuration(0.0 if self.k == 0 else 1e-3)
            self.k += 1
            return self.state, d

        def writeOnce(self, cmd):
            calls["written"].append((list(cmd.tau), cmd.motion_finished))
            self.state.tau_J_d = list(cmd.tau)

    class Robot:
        def __init__(self, ip, config):
            if realtime_exception and config == "enforce":
                raise RealtimeException("libfranka: Running kernel does not have realtime capabilities.")
            calls["config"] = config

        def automatic_error_recovery(self):
            calls["recovery"] += 1

        def read_once(self):
            return FakeState(robot, q0)

        def load_model(self):
            return Model()

        def start_torque_control(self):
            return Control()

    class Torques:
        def __init__(self, tau):
            self.tau, self.motion_finished = tau, False

    class RealtimeConfig:
        kIgnore, kEnforce = "ignore", "enforce"

    ns = dict(Robot=Robot, Torques=Torques, RealtimeConfig=RealtimeConfig, ControlException=ControlException,
              RealtimeException=RealtimeException, RobotMode=Mode, __version__="fake")
    return type("pylibfranka", (), ns), calls


@pytest.fixture
def sc():
    return load_scenario(EXAMPLE, duration=0.5)


def use(monkeypatch, client):
    monkeypatch.setattr(franka, "_client", lambda: client)


def test_a_reflex_is_one_line_with_the_log_up_to_that_tick(monkeypatch, sc):
    client, calls = fake_client(sc.robot, sc.trajectory.q0, reflex_at=700)
    use(monkeypatch, client)
    with pytest.warns(RealtimeWarning):
        with pytest.raises(RobotRunError, match=r"the robot stopped the motion \(ControlException: .*joint_reflex") as info:
            gtc.run(sc, robot_ip="127.0.0.2")
    assert "\n" not in str(info.value)
    log = info.value.result.hardware_log
    assert log["tick"].size == 700 and len(calls["written"]) == 700  # every tick it wrote is logged
    assert calls["recovery"] == 0  # never without being asked


def test_a_robot_that_leaves_move_stops_the_run(monkeypatch, sc):
    client, calls = fake_client(sc.robot, sc.trajectory.q0, leave_move_at=600)
    use(monkeypatch, client)
    with pytest.warns(RealtimeWarning):
        res = gtc.run(sc, robot_ip="127.0.0.2", raise_on_failure=False)
    assert not res.success and "left Move mode" in res.message and "cartesian_reflex" in res.message
    assert len(calls["written"]) == 600  # nothing is sent once the robot is out of Move


def test_automatic_error_recovery_only_on_request(monkeypatch, sc):
    client, calls = fake_client(sc.robot, sc.trajectory.q0)
    use(monkeypatch, client)
    with pytest.warns(RealtimeWarning):
        res = gtc.run(sc, robot_ip="127.0.0.2", hardware=dataclasses.replace(sc.hardware, recover=True))
    assert res.success and calls["recovery"] == 1
    assert calls["written"][-1][1] is True and all(not f for _, f in calls["written"][:-1])  # motion_finished once, last


def test_realtime_modes(monkeypatch, sc):
    # auto: kIgnore on loopback, with a warning
    client, calls = fake_client(sc.robot, sc.trajectory.q0)
    use(monkeypatch, client)
    with pytest.warns(RealtimeWarning, match="loopback address"):
        gtc.run(sc, robot_ip="127.0.0.2")
    assert calls["config"] == "ignore"
    # auto elsewhere: kEnforce, silently
    client, calls = fake_client(sc.robot, sc.trajectory.q0)
    use(monkeypatch, client)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RealtimeWarning)
        gtc.run(sc, robot_ip="robot.invalid")
    assert calls["config"] == "enforce"
    # ignore on request elsewhere: warned about what it risks
    client, calls = fake_client(sc.robot, sc.trajectory.q0)
    use(monkeypatch, client)
    with pytest.warns(RealtimeWarning, match="communication_constraints_violation"):
        gtc.run(sc, robot_ip="robot.invalid", hardware=dataclasses.replace(sc.hardware, realtime="ignore"))
    assert calls["config"] == "ignore"
    # a machine without real-time scheduling: says what it lacks, not libfranka's bare exception
    client, _ = fake_client(sc.robot, sc.trajectory.q0, realtime_exception=True)
    use(monkeypatch, client)
    monkeypatch.setattr(franka, "realtime_capabilities", lambda: ["a real-time kernel (PREEMPT_RT)"])
    with pytest.raises(RobotRunError, match=r"realtime: libfranka refused .* this machine lacks a real-time kernel \(PREEMPT_RT\)"):
        gtc.run(sc, robot_ip="robot.invalid")


@pytest.mark.parametrize("change, match", [
    (dict(dt=2e-3), r"dt: the FR3 runs its control loop at 1 kHz: expected dt = 0.001 s, got 0.002 s"),
    (dict(log_every=10), "log_every: a robot run logs every tick"),
    (dict(disturbances=(gtc.FramePush("link8", (0, 0, 5.0)),)), "disturbances: a push is simulated physics"),
])
def test_scenarios_a_robot_cannot_run_are_refused_before_connecting(monkeypatch, sc, change, match):
    monkeypatch.setattr(franka, "_client", lambda: pytest.fail("connected"))
    with pytest.raises(ValueError, match=match):
        gtc.run(dataclasses.replace(sc, **change), robot_ip="127.0.0.2")


def test_no_robot_ip_is_refused(sc):
    with pytest.raises(ValueError, match="robot_ip: expected the robot's address"):
        gtc.run(dataclasses.replace(sc, hardware=dataclasses.replace(sc.hardware, robot_ip=None)))
