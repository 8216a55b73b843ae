"""The FR3 loop's error paths that franky-sim cannot produce (a reflex, a robot that
leaves Move, a machine without real-time scheduling, error recovery), on
gtc.hardware.standin, an in-process stand-in of pylibfranka's interface: a robot
that holds still and reports what it is told. The end-to-end behaviour is tested
against franky-sim in test_franka.py; this file needs no simulator and no pylibfranka."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

import gtc
from gtc.hardware import franka, standin
from gtc.hardware.franka import RealtimeWarning, RobotRunError
from gtc.simulation.scenario_file import load_scenario

pytest.importorskip("franky_sim", reason="the FR3 URDF is located in franky-sim (gtc[franka])")

EXAMPLE = Path(__file__).parent.parent / "examples" / "fr3_tracking.toml"


@pytest.fixture
def sc():
    return load_scenario(EXAMPLE, duration=0.5)


def test_a_reflex_is_one_line_with_the_log_up_to_that_tick(sc):
    client, calls = standin.client(sc.robot, sc.trajectory.q0, reflex_at=700)
    with pytest.warns(RealtimeWarning):
        with pytest.raises(RobotRunError, match=r"the robot stopped the motion \(ControlException: .*joint_reflex") as info:
            gtc.run(sc, robot_ip="127.0.0.2", client=client)
    assert "\n" not in str(info.value)
    log = info.value.result.hardware_log
    assert log["tick"].size == 700 and len(calls["written"]) == 700  # every tick it wrote is logged
    assert calls["recovery"] == 0  # never without being asked


def test_a_robot_that_leaves_move_stops_the_run(sc):
    client, calls = standin.client(sc.robot, sc.trajectory.q0, leave_move_at=600)
    with pytest.warns(RealtimeWarning):
        res = gtc.run(sc, robot_ip="127.0.0.2", raise_on_failure=False, client=client)
    assert not res.success and "left Move mode" in res.message and "cartesian_reflex" in res.message
    assert len(calls["written"]) == 600  # nothing is sent once the robot is out of Move


def test_automatic_error_recovery_only_on_request(sc):
    client, calls = standin.client(sc.robot, sc.trajectory.q0)
    with pytest.warns(RealtimeWarning):
        res = gtc.run(sc, robot_ip="127.0.0.2", hardware=dataclasses.replace(sc.hardware, recover=True), client=client)
    assert res.success and calls["recovery"] == 1
    assert calls["written"][-1][1] is True and all(not f for _, f in calls["written"][:-1])  # motion_finished once, last


def test_realtime_modes(monkeypatch, sc):
    # auto: kIgnore on loopback, with a warning
    client, calls = standin.client(sc.robot, sc.trajectory.q0)
    with pytest.warns(RealtimeWarning, match="loopback address"):
        gtc.run(sc, robot_ip="127.0.0.2", client=client)
    assert calls["config"] == standin.RealtimeConfig.kIgnore
    # auto elsewhere: kEnforce, silently
    client, calls = standin.client(sc.robot, sc.trajectory.q0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RealtimeWarning)
        gtc.run(sc, robot_ip="robot.invalid", client=client)
    assert calls["config"] == standin.RealtimeConfig.kEnforce
    # ignore on request elsewhere: warned about what it risks
    client, calls = standin.client(sc.robot, sc.trajectory.q0)
    with pytest.warns(RealtimeWarning, match="communication_constraints_violation"):
        gtc.run(sc, robot_ip="robot.invalid", hardware=dataclasses.replace(sc.hardware, realtime="ignore"), client=client)
    assert calls["config"] == standin.RealtimeConfig.kIgnore
    # a machine without real-time scheduling: says what it lacks, not libfranka's bare exception
    client, _ = standin.client(sc.robot, sc.trajectory.q0, realtime_exception=True)
    monkeypatch.setattr(franka, "realtime_capabilities", lambda: ["a real-time kernel (PREEMPT_RT)"])
    with pytest.raises(RobotRunError, match=r"realtime: libfranka refused .* this machine lacks a real-time kernel \(PREEMPT_RT\)"):
        gtc.run(sc, robot_ip="robot.invalid", client=client)


@pytest.mark.parametrize("change, match", [
    (dict(dt=2e-3), r"dt: the FR3 runs its control loop at 1 kHz: expected dt = 0.001 s, got 0.002 s"),
    (dict(log_every=10), "log_every: a robot run logs every tick"),
    (dict(disturbances=(gtc.FramePush("link8", (0, 0, 5.0)),)), "disturbances: a push is simulated physics"),
    (dict(trajectory=gtc.SumOfCosines([0, 0, 0, -1.5708, 0, 1.5708, 0.7854], [[0, 0, 0, 0.8, 0, 0, 0]], [1.0], 1.0)),
     r"trajectory: breaks a limit of the robot model, joint joint4: position -0.1\d+ beyond its limit -0.1169"),
])
def test_scenarios_a_robot_cannot_run_are_refused_before_connecting(monkeypatch, sc, change, match):
    monkeypatch.setattr(franka, "_client", lambda: pytest.fail("connected"))
    with pytest.raises(ValueError, match=match):
        gtc.run(dataclasses.replace(sc, **change), robot_ip="127.0.0.2")


def test_no_robot_ip_is_refused(sc):
    with pytest.raises(ValueError, match="robot_ip: expected the robot's address"):
        gtc.run(dataclasses.replace(sc, hardware=dataclasses.replace(sc.hardware, robot_ip=None)))


def test_the_loop_benchmark_reads_through_run_py():
    """make bench runs benchmarks/fr3_loop.py as a FOREIGN program: its pair lines
    become rows (the loop tick against GTC.torque, the law's share inside the tick)."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent.parent / "benchmarks"))
    try:
        import run
    finally:
        sys.path.pop(0)
    rows, note = run.foreign_rows("benchmarks/fr3_loop.py", "FR3 loop (gtc.hardware)", quick=True)
    assert note == "" and len(rows) == 3
    loop, paced, share = rows
    assert loop["robot"] == "fr3" and loop["rounds"] == 8 and loop["a"]["median"] > loop["b"]["median"] > 0
    assert paced["rounds"] == 2 and paced["a"]["median"] > 0  # one paced round in four
    assert share["pair"]["contains"] and 0 < share["ratio"]["median"] < 1


class Broken:
    """A controller whose `after`-th call raises an error no law should raise."""

    def __init__(self, inner, after):
        self.inner, self.after, self.calls = inner, after, 0

    def torque(self, q, qd, q_des, qd_des, qdd_des):
        self.calls += 1
        if self.calls > self.after:
            raise KeyError("a bug in a user's controller")
        return self.inner.torque(q, qd, q_des, qd_des, qdd_des)


def test_any_error_in_the_law_ends_with_the_ramp_down(sc):
    """Not only ValueError: whatever the law raises, the robot gets the damped
    ramp-down and motion_finished, never a silent stop of the command stream."""
    ctrl = Broken(sc.controller, after=800)
    client, calls = standin.client(sc.robot, sc.trajectory.q0)
    with pytest.warns(RealtimeWarning):
        res = gtc.run(dataclasses.replace(sc, controller=ctrl), robot_ip="127.0.0.2", raise_on_failure=False,
                      client=client)
    assert "controller error" in res.message and "KeyError" in res.message and "ramp-down" in res.message
    assert ctrl.calls == 801 and calls["written"][-1][1] is True
    ramp = res.hardware_log["phase"] == 2
    assert ramp.sum() == int(np.ceil(sc.hardware.ramp_down / 1e-3)) + 1


def test_a_time_varying_beta_and_a_callable_controller_get_the_phase_time(sc):
    """H = (alpha + beta(t)) M needs t in every phase, a callable controller gets t first."""
    seen = []
    ctrl = gtc.GTC(sc.robot, K=10.0, Omega=10.0, H=gtc.InertiaScaled(10.0, lambda t: seen.append(t) or 0.0))
    client, _ = standin.client(sc.robot, sc.trajectory.q0)
    with pytest.warns(RealtimeWarning):
        res = gtc.run(dataclasses.replace(sc, controller=ctrl), robot_ip="127.0.0.2", client=client)
    assert res.success and len(seen) > 1000 and min(seen) == 0.0 and max(seen) >= 0.499
    times = []

    def law(t, q, qd, q_des, qd_des, qdd_des):
        times.append(t)
        return sc.robot.gravity(q)  # the robot adds gravity itself: tau_d = 0

    client, calls = standin.client(sc.robot, sc.trajectory.q0)
    with pytest.warns(RealtimeWarning):
        res = gtc.run(dataclasses.replace(sc, controller=law), robot_ip="127.0.0.2", client=client)
    assert res.success and len(times) == len(calls["written"]) and min(times) == 0.0 and max(times) >= 0.499
    assert np.allclose([tau for tau, _ in calls["written"]], 0.0)


def test_s_v_and_the_observer_come_from_the_log(sc):
    """s, V and tau_ext_hat are computed from the logged ticks after the run (the loop runs
    the law alone): s is (8) of the logged errors, V is (15) >= 0, and on a robot that
    holds still with tau_J = g(q) the observer sees no external torque."""
    client, _ = standin.client(sc.robot, sc.trajectory.q0)
    with pytest.warns(RealtimeWarning):
        res = gtc.run(sc, robot_ip="127.0.0.2", client=client)
    Omega = sc.controller.Omega
    np.testing.assert_allclose(res.s, (res.qd - res.qd_des) + Omega * (res.q - res.q_des), atol=1e-12)
    assert np.all(np.isfinite(res.V)) and np.all(res.V >= 0) and res.V[-1] > 0  # the arm stays while q_des moves
    np.testing.assert_allclose(res.tau_ext_hat, 0.0, atol=1e-9)
