"""gtc compare: the numbers it reports are those of the runs, computed independently here."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import gtc
from gtc.viz.compare import compare_results


@pytest.fixture(scope="module")
def runs():
    robot = gtc.Robot.lwr4plus("cad", armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    traj = gtc.SumOfCosines(np.zeros(7) + 0.3, np.full((1, 7), 0.1), [0.3], 0.3)
    sc = gtc.Scenario(robot=robot, controller=gtc.GTC(robot, K=10 * H, Omega=30.0, H=H), trajectory=traj, duration=0.3,
                      plant=gtc.PlantSpec(friction=gtc.Friction(viscous=0.5, coulomb=0.3)), observer_gain=25.0)
    a = gtc.simulate(sc)
    # a planted second run: the same log with every position error doubled
    b = dataclasses.replace(a, q=a.q_des + 2 * a.q_err, name="doubled")
    return a, b


def test_numbers_are_the_runs_own(runs):
    a, b = runs
    n = compare_results({"a": a, "b": b})
    rms = lambda e: np.sqrt(np.mean(e**2, axis=0))
    np.testing.assert_allclose(n["runs"]["a"]["rms_q_err_per_joint"], rms(a.q - a.q_des), rtol=1e-12)
    np.testing.assert_allclose(n["runs"]["b"]["rms_q_err_ratio_to_first"], 2.0, rtol=1e-12)
    assert n["runs"]["a"]["rms_q_err"] == pytest.approx(np.sqrt(np.mean(np.sum((a.q - a.q_des) ** 2, axis=1))))
    # the observer's mean |estimate| sees the friction the controller's model lacks
    np.testing.assert_allclose(n["runs"]["a"]["mean_abs_tau_ext_hat_per_joint"], np.mean(np.abs(a.tau_ext_hat), axis=0))
    assert n["runs"]["a"]["source"] == "simulation"


def test_refusals_name_what_is_wrong(runs, tmp_path):
    a, _ = runs
    with pytest.raises(ValueError, match="results: expected at least two runs to compare, got 1"):
        compare_results({"a": a})
    other = dataclasses.replace(a, joint_names=tuple(f"j{i}" for i in range(7)))
    with pytest.raises(ValueError, match=r"results: 'b' has joints \['j0'"):
        compare_results({"a": a, "b": other})
    a.save(tmp_path / "a")
    res = subprocess.run([sys.executable, "-m", "gtc", "compare", str(tmp_path / "a"), "--out", str(tmp_path / "c")],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "RESULT_DIR: expected at least two result folders to compare, got 1" in res.stderr
    res = subprocess.run([sys.executable, "-m", "gtc", "compare", str(tmp_path / "a"), str(tmp_path / "a"),
                          "--labels", "x", "--out", str(tmp_path / "c")], capture_output=True, text=True)
    assert res.returncode == 2 and "--labels: expected 2 distinct comma-separated labels" in res.stderr


def test_page_and_numbers_on_disk(runs, tmp_path):
    a, b = runs
    a.save(tmp_path / "a")
    b.save(tmp_path / "b")
    res = subprocess.run([sys.executable, "-m", "gtc", "compare", str(tmp_path / "a"), str(tmp_path / "b"),
                          "--out", str(tmp_path / "c"), "--note", "planted: doubled"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    numbers = json.loads((tmp_path / "c" / "compare.json").read_text())
    assert numbers["notes"] == ["planted: doubled"]
    np.testing.assert_allclose(numbers["runs"]["b"]["rms_q_err_ratio_to_first"], 2.0, rtol=1e-9)
    page = (tmp_path / "c" / "compare.html").read_text()
    assert "planted: doubled" in page and "data:image/png;base64," in page  # one self-contained page
    assert "http://" not in page and "https://" not in page
    # a folder holding a user's file is refused before any work
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    res = subprocess.run([sys.executable, "-m", "gtc", "compare", str(tmp_path / "a"), str(tmp_path / "b"),
                          "--out", str(tmp_path / "mine")], capture_output=True, text=True)
    assert res.returncode == 2 and "holds files gtc did not write (notes.txt)" in res.stderr
    assert (tmp_path / "mine" / "notes.txt").read_text() == "mine"
