"""gtc reproduce: a quick run writes every figure and table, and every verdict
comes out as in the full run (quick mode runs fewer seeds and trajectory
periods, no rule changes). The rules themselves are tested on planted data in
tests/test_verdicts.py."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from gtc.paper import experiments as ex
from gtc.paper.report import reproduce

# the verdicts of the full `gtc reproduce` (rigid LWR plant), one per rule; the quick
# run must give the same status for every one of them
EXPECTED = {
    "exp1.position_falls": "holds",
    "exp1.velocity_unchanged": "does not hold",
    "exp1.negative_k_position": "holds",
    "exp1.negative_k_velocity": "does not hold",
    "exp1.stable": "holds",
    "exp1.zero_stiffness_position": "does not hold",
    "exp1.zero_stiffness_velocity": "does not hold",
    "exp1.zero_stiffness_exact_model": "finding",
    "exp1.delay": "finding",
    "exp2.deflection": "holds",
    "exp2.superposition": "holds",
    "exp3.stable": "holds",
    "exp3.remaining": "holds",
    "exp3.smaller": "holds",
    "exp3.faster": "holds",
    "exp3.stiffness.model": "holds",
    "exp3.stiffness.mismatched": "holds",
    "exp3.observer": "holds",
    "exp3.sag": "finding",
    "theory.decay": "holds",
    "theory.gamma": "holds",
    "theory.gamma_boundary": "holds",
    "task.tracks": "holds",
    "task.stiffer": "holds",
    "adapt.sag": "holds",
    "adapt.payload_position": "holds",
    "adapt.payload_velocity": "does not hold",
    "adapt.payload_mass": "holds",
    "adapt.sweep_stable": "holds",
    "adapt.sweep_position_falls": "holds",
    "adapt.sweep_velocity_unchanged": "does not hold",
    "adapt.sweep_position_lower": "holds",
    "adapt.sweep_velocity_lower": "does not hold",
    "stability.paper_gains": "finding",  # the rigid plant's answer is about its assumed armature (issue 25 item 6)
}

# the same on the elastic plant (gtc.paper.elastic: one tick of delay, no armature, the joint
# torque loop), no task space and no adaptation (a rigid-plant study), plus its own motor-side check
EXPECTED_ELASTIC = {k: v for k, v in EXPECTED.items() if not k.startswith(("task.", "adapt."))} | {
    "exp2.deflection": "does not hold",
    "theory.decay": "does not hold",
    "stability.paper_gains": "holds",
    "exp3.stiffness.motor_side": "holds",
    "velocity.claim": "does not hold",  # the velocity study (gtc.paper.velocity): none of its variants
    "stability.inertia_or_elasticity": "holds",  # gtc.paper.stability: inertia, not elasticity
}


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    return reproduce(out, quick=True, progress=None)


def test_quick_run_writes_every_figure_and_table(quick_report):
    from gtc import Result

    out = quick_report["out"]
    for f in ["report.html", "verdicts.json", "exp1_rms.csv", "fig2a_trajectory.png", "fig2bc_errors.png", "fig1b_rms.png",
              "fig3_external_torques.png", "fig5_interaction.png", "fig6_zero_stiffness.png", "theory.png", "task_space.png",
              "adaptation_pi_hat.png", "adaptation_errors.png"]:
        assert (out / f).stat().st_size > 100, f
    html = (out / "report.html").read_text()
    assert "Verdicts" in html and "Gaz" in html and "pin (Pinocchio)" in html and "armature" in html
    for img in ["fig2a_trajectory.png", "fig3_external_torques.png", "fig5_interaction.png", "theory.png",
                "adaptation_pi_hat.png"]:
        assert f"src='{img}'" in html
    # every run of the first seed: exp1 7, exp2 4, exp3 3, theory 4, task space 2, adaptation 4 + 3
    assert len(list((out / "raw").iterdir())) == 7 + 4 + 3 + 4 + 2 + 4 + 3
    # an adaptive run keeps its estimate per tick, readable back
    payload = Result.load(out / "raw" / "adaptation_payload_natural")
    assert payload.pi_hat.shape == (payload.t.size, len(payload.parameter_names))
    assert "Run time of this section" in html and quick_report["adaptation_elapsed"] > 0
    task = np.load(out / "raw" / "task_K_x_500" / "results.npz")
    assert task["x_err"].shape == task["q"].shape
    # the per-seed table has a column per seed and quantity
    header = (out / "exp1_rms.csv").read_text().splitlines()[0].split(",")
    assert len(header) == 1 + 3 * len(ex.paper_setup(quick=True).seeds) + 1
    # a gtc folder: every file in its manifest, nothing left beside it, raw runs readable
    from gtc import Result, _results_dir

    assert _results_dir.read_manifest(out)["kind"] == "report" and _results_dir.foreign_files(out) == []
    # the elastic plant's figures and raw runs (exp1 7, exp2 4, exp3 3, theory 4) beside the rigid ones
    for f in ["fig1b_rms.png", "fig3_external_torques.png", "fig5_interaction.png", "theory.png", "velocity_study.png"]:
        assert (out / "elastic" / f).stat().st_size > 100, f
        assert f"src='elastic/{f}'" in html
    assert len(list((out / "elastic" / "raw").iterdir())) == 7 + 4 + 3 + 4
    assert "elastic plant</th>" in html and "B_theta" in html
    assert "Answer: none of them" in html  # the velocity study's answer, from its data
    study = np.load(out / "elastic" / "velocity_study.npz")
    assert study["rms_qd"].shape == (len(study["labels"]), 3, len(ex.paper_setup(quick=True).seeds))
    assert sorted(p.name for p in out.parent.iterdir()) == [out.name]
    loaded = Result.load(out / "raw" / "task_K_x_500")
    np.testing.assert_array_equal(loaded.x_err, task["x_err"])
    assert loaded.task_labels and loaded.joint_names == tuple(str(n) for n in task["joint_names"])


def test_quick_run_gives_the_full_runs_verdicts(quick_report):
    got = {v.key: v.status for v in quick_report["verdicts"]}
    assert got == EXPECTED
    saved = json.loads((quick_report["out"] / "verdicts.json").read_text())
    assert {v["key"]: v["status"] for v in saved} == EXPECTED
    assert {v.key: v.status for v in quick_report["elastic_verdicts"]} == EXPECTED_ELASTIC
    saved_elastic = json.loads((quick_report["out"] / "verdicts_elastic.json").read_text())
    assert {v["key"]: v["status"] for v in saved_elastic} == EXPECTED_ELASTIC
    for v in saved:  # every verdict says how it was decided
        assert v["rule"] and v["measured"]
        assert v["paper_claim"] is (v["key"] not in {"exp1.zero_stiffness_exact_model", "exp1.delay", "exp2.superposition",
                                                     "exp3.observer", "exp3.sag", "task.tracks", "task.stiffer",
                                                     "stability.paper_gains"}
                                  and not v["key"].startswith("adapt."))


def test_verdict_text_comes_from_the_setup_and_the_data(quick_report):
    setup = ex.paper_setup(quick=True)
    by_key = {v.key: v for v in quick_report["verdicts"]}
    assert f"gain {setup.observer_gain:g} 1/s" in by_key["exp3.observer"].claim
    g_id, g_cad = setup.controller_robot.gravity(setup.exp3_q), setup.plant_robot.gravity(setup.exp3_q)
    mismatch = np.linalg.norm(g_cad - g_id) / np.linalg.norm(g_id)
    assert f"{100 * mismatch:.1f} %" in by_key["exp3.sag"].measured
    # the adaptation section measures the same sag and names the same mismatch
    assert f"{100 * mismatch:.1f} %" in by_key["adapt.sag"].measured
    sag3 = float(by_key["exp3.sag"].measured.split("sags ")[1].split(" rad")[0])  # 2 decimals
    sag = float(by_key["adapt.sag"].measured.split("at the end ")[1].split(" rad")[0].split("-")[0])
    assert abs(sag - sag3) <= 0.005


def test_reproduce_command_and_bad_parts(tmp_path):
    res = subprocess.run([sys.executable, "-m", "gtc", "reproduce", "--quick", "--only", "exp2", "--out", str(tmp_path / "r")],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "Exp. 2" in res.stdout and "report:" in res.stdout
    bad = subprocess.run([sys.executable, "-m", "gtc", "reproduce", "--only", "exp4", "--out", str(tmp_path / "x")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "only: expected some of exp1, exp2, exp3, theory, task, adaptation, got exp4" in bad.stderr
    bad = subprocess.run([sys.executable, "-m", "gtc", "reproduce", "--plants", "rigid,soft", "--out", str(tmp_path / "x")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "--plants: expected some of rigid, elastic, got 'rigid,soft'" in bad.stderr
    with pytest.raises(ValueError, match="plants: expected some of rigid, elastic, got none"):
        reproduce(tmp_path / "y", plants=(), progress=None)


def test_site_verdict_table_agrees_with_the_expected_verdicts():
    """The site's table of verdicts (docs/tutorials/reproduce.rst), a column per plant, is
    the one the quick run is held to ("-": the plant has no such verdict)."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "tutorials" / "reproduce.rst").read_text()
    block = text[text.index(".. verdicts:"):]
    table = []  # the list-table's rows, each a list of its cells
    for line in block[block.index(".. list-table::"):].splitlines()[1:]:
        s = line.strip()
        if s.startswith("* - "):
            table.append([s[4:]])
        elif s.startswith("- ") and table:
            table[-1].append(s[2:])
        elif s and not s.startswith(":"):
            break
    header, body = table[0], table[1:]
    assert header[:3] == ["rigid", "elastic", "key"] and body
    rows = {"rigid": {}, "elastic": {}}
    for rigid, elastic, key, *_ in body:
        for plant, status in (("rigid", rigid), ("elastic", elastic)):
            if status != "\\-":  # reStructuredText's escaped "-"
                rows[plant][key] = status
    assert rows["rigid"] == EXPECTED
    assert rows["elastic"] == EXPECTED_ELASTIC
