"""GTC on a Franka FR3 end to end: gtc.hardware through pylibfranka against a live
franky-sim (an independent FR3 simulator on MuJoCo serving the robot's protocol
on a loopback address). franky-sim enforces neither the torque rate nor the
limits, so these tests check every logged tick themselves."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pylibfranka = pytest.importorskip("pylibfranka", reason="pylibfranka (gtc[franka]) is not installed")
pytest.importorskip("franky_sim", reason="franky-sim (gtc[franka]) is not installed")

import gtc  # noqa: E402
from gtc.hardware import CommandFilter, FrankaSpec  # noqa: E402
from gtc.hardware.franka import RobotRunError  # noqa: E402
from gtc.simulation.scenario_file import load_scenario  # noqa: E402

from franky import FrankySim  # noqa: E402

EXAMPLE = Path(__file__).parent.parent / "examples" / "fr3_tracking.toml"
START = np.array([0.0, 0.0, 0.0, -1.5708, 0.0, 1.5708, 0.7854])  # franky-sim's start pose


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    s = FrankySim(tmp_path_factory.mktemp("franky"))
    yield s
    s.stop()


def scenario(duration=3.0, **kw):
    sc = load_scenario(EXAMPLE, duration=duration)
    return dataclasses.replace(sc, **kw)


def check_every_tick(log: dict, spec: FrankaSpec):
    """The FCI rules on every logged tick of every phase (franky-sim checks none)."""
    tau_d, tau_J_d = log["tau_d"], log["tau_J_d"]
    assert np.all(np.isfinite(tau_d))
    assert np.all(np.abs(tau_d) <= np.asarray(spec.torque_limits) + 1e-12)
    # the rate against the robot's record of the last command, as FCI judges it
    assert np.max(np.abs(tau_d - tau_J_d)) <= spec.max_torque_rate * 1e-3 + 1e-9
    assert np.all(tau_d[0] == 0.0)  # nothing at the first tick
    # and against our own previous command (the two differ only after a lost packet)
    assert np.max(np.abs(np.diff(tau_d, axis=0))) <= 2 * spec.max_torque_rate * 1e-3 + 1e-9


def test_gtc_tracks_the_fr3_through_pylibfranka(sim, tmp_path):
    sc = scenario(3.0)
    res = gtc.run(sc, robot_ip=sim.address)
    assert res.success, res.message
    h = res.hardware
    # the whole trajectory, timed by the robot's clock
    assert res.t.size + h["lost_ticks"] >= 3000 and abs(res.t[-1] - 2.999) < 0.01
    # bounded tracking error with these soft gains (K_eff = 20 H) against MuJoCo's friction loss
    assert res.metrics["max_q_err"] < 0.05
    check_every_tick(res.hardware_log, sc.hardware)
    assert h["filter_check"] == [] and h["finished_cleanly"]
    # the ramp-down ends near zero command, at rest, with motion_finished on its last tick
    log = res.hardware_log
    assert log["phase"][-1] == 2 and np.max(np.abs(log["tau_d"][-1])) < 1.0 and np.max(np.abs(log["qd"][-1])) < 0.05
    # the command is the law without gravity: tau_cmd - g(q) = tau_d wherever no limit acted
    free = ~(log["rate_limited"] | log["saturated"]) & (log["phase"] == 1)
    g = np.array([sc.robot.gravity(q) for q in log["q"][free]])
    np.testing.assert_allclose(log["tau_cmd"][free] - g, log["tau_d"][free], atol=1e-9)
    # the loop's own cost and the success rate are logged
    assert res.loop_time.shape == res.t.shape and np.all(res.loop_time > 0)
    assert h["loop_time"]["p50_us"] > 0 and h["success_rate_min"] == pytest.approx(1.0)
    # a Result folder like simulate's: saved, loaded, tabulated, plotted
    res.save(tmp_path / "run", plot=True)
    back = gtc.Result.load(tmp_path / "run")
    np.testing.assert_array_equal(back.tau_d, res.tau_d)
    np.testing.assert_array_equal(back.hardware_log["tau_d"], log["tau_d"])
    assert back.hardware["model_check"]["problems"] == []
    df = back.to_pandas()
    assert "tau_d[joint1]" in df and "loop_time" in df and len(df) == res.t.size


def test_model_check_refuses_a_model_without_the_hand(sim):
    """The arm alone lacks the hand's 0.73 kg: its gravity misses what holds the arm
    (tau_J at rest) by about 3.9 Nm on joint 2, above the 2 Nm tolerance."""
    arm = gtc.Robot.fr3(hand=False)
    H = np.array([20, 20, 20, 20, 5, 4, 1.0])
    sc = scenario(1.0, robot=arm, controller=gtc.GTC(arm, K=10 * H, Omega=10.0, H=H), observer_gain=None)
    before = np.asarray(pylibfranka.Robot(sim.address, pylibfranka.RealtimeConfig.kIgnore).read_once().q)
    with pytest.raises(RobotRunError, match=r"model_check: .*gravity: .* on joint 2 .*gravity_tolerance 2 Nm"):
        gtc.run(sc, robot_ip=sim.address)
    after = np.asarray(pylibfranka.Robot(sim.address, pylibfranka.RealtimeConfig.kIgnore).read_once().q)
    assert np.max(np.abs(after - before)) < 1e-3  # refused before anything moved
    # warn runs it anyway
    spec = dataclasses.replace(sc.hardware, model_check="warn")
    with pytest.warns(UserWarning, match="model_check: gravity"):
        res = gtc.run(sc, robot_ip=sim.address, hardware=spec)
    assert res.success and res.hardware["model_check"]["problems"]


def test_a_far_start_is_refused_with_its_distance(sim):
    sc = scenario(1.0)
    far = dataclasses.replace(sc.trajectory, q0=sc.trajectory.q0 + np.array([0, 0, 0, 0, 0, 0, 0.9]))
    with pytest.raises(RobotRunError, match=r"max_start_distance: the robot is \+0\.\d+ rad from the trajectory's start on joint 7"):
        gtc.run(dataclasses.replace(sc, trajectory=far), robot_ip=sim.address)


class NaNAfter:
    """A controller that returns NaN from its `after`-th call on (a broken law)."""

    def __init__(self, inner, after):
        self.inner, self.after, self.calls = inner, after, 0

    def torque(self, q, qd, q_des, qd_des, qdd_des):
        self.calls += 1
        tau = self.inner.torque(q, qd, q_des, qd_des, qdd_des)
        return tau * np.nan if self.calls > self.after else tau


class RaiseAfter(NaNAfter):
    def torque(self, q, qd, q_des, qd_des, qdd_des):
        self.calls += 1
        if self.calls > self.after:
            raise ValueError("q_err: planted failure")
        return self.inner.torque(q, qd, q_des, qd_des, qdd_des)


@pytest.mark.parametrize("broken, message", [(NaNAfter, "non-finite torque"), (RaiseAfter, "controller error .*planted failure")])
def test_a_broken_law_never_reaches_the_robot(sim, broken, message):
    sc = scenario(2.0)
    ctrl = broken(sc.controller, after=1200)
    res = gtc.run(dataclasses.replace(sc, controller=ctrl), robot_ip=sim.address, raise_on_failure=False)
    assert not res.success and res.hardware["finished_cleanly"]
    assert ctrl.calls == 1201  # the law is not called again after it failed
    import re

    assert re.search(message, res.message) and "ramp-down" in res.message
    check_every_tick(res.hardware_log, sc.hardware)


def test_killing_the_simulator_mid_run_gives_one_line_and_the_partial_log(tmp_path):
    local = FrankySim(tmp_path)
    try:
        sc = scenario(4.0)
        threading.Timer(2.5, local.kill).start()
        with pytest.raises(RobotRunError) as info:
            gtc.run(sc, robot_ip=local.address)
    finally:
        local.stop()
    msg = str(info.value)
    assert "\n" not in msg and "the robot stopped the motion" in msg
    res = info.value.result
    assert res is not None and not res.success and 0 < res.t.size < 4000
    check_every_tick(res.hardware_log, sc.hardware)
    res.save(tmp_path / "partial")
    assert gtc.Result.load(tmp_path / "partial").t.size == res.t.size


def test_ctrl_c_finishes_cleanly_from_the_command_line(sim, tmp_path):
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "gtc.cli", "run", str(EXAMPLE), "--robot-ip", sim.address,
                             "--out", str(out), "--duration", "6"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    # interrupt once the track phase runs (its plan line is printed before the motion starts)
    deadline = time.monotonic() + 60
    for line in proc.stdout:
        if line.strip().startswith("plan:") or time.monotonic() > deadline:
            break
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted (Ctrl-C)" in stderr and "finished cleanly with the ramp-down" in stderr
    res = gtc.Result.load(out)
    assert not res.success and 0 < res.t.size < 6000
    h = json.loads((out / "hardware.json").read_text())
    assert h["finished_cleanly"] and h["filter_check"] == []
    log = res.hardware_log
    assert log["phase"][-1] == 2 and np.max(np.abs(log["tau_d"][-1])) < 1.0
    check_every_tick(log, load_scenario(EXAMPLE).hardware)


def test_command_filter_rules_either_side():
    flt = CommandFilter([87, 87, 87, 87, 12, 12, 12], 1000.0, 1e-3)
    out = np.zeros(7)
    prev = np.zeros(7)
    # within the rate: unchanged
    tau = np.full(7, 0.999)
    assert flt.step(tau, prev, out) == (True, False, False) and np.array_equal(out, tau)
    # just above: limited to 1 Nm per tick, counted
    tau = np.full(7, 1.001)
    assert flt.step(tau, prev, out) == (True, True, False)
    np.testing.assert_allclose(out, 1.0)
    assert flt.rate_limited.tolist() == [1] * 7
    # magnitude: 12 Nm on the wrist even when the rate would allow more
    prev = np.array([0, 0, 0, 0, 11.9995, 0, 0.0])
    tau = np.array([0, 0, 0, 0, 12.5, 0, 0.0])
    assert flt.step(tau, prev, out) == (True, False, True) and out[4] == 12.0
    prev = np.array([0, 0, 0, 0, 11.9990, 0, 0.0])
    assert flt.step(np.array([0, 0, 0, 0, 11.9999, 0, 0]), prev, out) == (True, False, False)
    # non-finite: the safe command, rate-limited, and said
    safe = np.full(7, -5.0)
    finite, _, _ = flt.step(np.full(7, np.nan), np.zeros(7), out, safe=safe)
    assert not finite and np.all(np.isfinite(out)) and np.allclose(out, -1.0) and flt.non_finite == 1
    # the log check finds a planted jump and a planted excess, and nothing in a clean series
    series = np.cumsum(np.full((5, 7), 0.9), axis=0)
    prevs = np.vstack([np.zeros(7), series[:-1]])
    assert flt.check(series, prevs) == []
    bad = series.copy()
    bad[3, 2] += 0.2
    assert "tick 3, joint 2" in flt.check(bad, prevs)[0]
    bad = series.copy()
    bad[4, 5] = 12.5
    assert any("above its limit at tick 4, joint 5" in f for f in flt.check(bad, np.clip(bad - 0.5, -99, 99)))


@pytest.mark.parametrize("kw, match", [
    ({"max_torque_rate": 1001.0}, r"max_torque_rate: expected a finite number in \(0, 1000\] \[Nm/s\], got 1001.0"),
    ({"torque_limits": (87, 87, 87, 87, 12, 12, 13)}, r"torque_limits\[6\]: expected a finite number in \(0, 12\]"),
    ({"realtime": "fast"}, "realtime: expected one of 'auto', 'enforce', 'ignore', got 'fast'"),
    ({"model_check": True}, "model_check: expected one of"),
    ({"ramp_down": 0.0}, r"ramp_down: expected a finite number > 0 \[s\], got 0.0"),
    ({"collision_torque": (20,) * 7}, "collision_torque, collision_force: give both"),
    ({"recover": "yes"}, "recover: expected true or false, got 'yes'"),
])
def test_hardware_spec_refuses_by_name(kw, match):
    with pytest.raises(ValueError, match=match):
        FrankaSpec(**kw)


def test_scenario_file_hardware_table(tmp_path):
    sc = load_scenario(EXAMPLE)
    assert sc.hardware.robot_ip == "127.0.0.2" and sc.hardware.max_torque_rate == 990.0
    bad = EXAMPLE.read_text().replace("max_torque_rate = 990.0", "max_torque_rate = 1500.0")
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(ValueError, match=r"hardware\.max_torque_rate: expected a finite number in \(0, 1000\]"):
        load_scenario(tmp_path / "bad.toml")
    (tmp_path / "unknown.toml").write_text(EXAMPLE.read_text().replace("ramp_down = 0.5", "ramp_dwn = 0.5"))
    with pytest.raises(ValueError, match=r"hardware\.ramp_dwn: unknown key"):
        load_scenario(tmp_path / "unknown.toml")
    # the same file simulates unchanged (the [hardware] table is ignored there)
    res = gtc.simulate(dataclasses.replace(sc, duration=0.05))
    assert res.success
