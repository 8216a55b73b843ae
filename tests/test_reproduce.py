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
    "exp1.velocity_unchanged": "holds",
    "exp1.velocity_unchanged.true": "does not hold",
    "exp1.negative_k_position": "holds",
    "exp1.negative_k_velocity": "does not hold",
    "exp1.stable": "holds",
    "exp1.zero_stiffness.exact_model": "holds",
    "exp1.zero_stiffness.cad_gravity": "does not hold",
    "exp1.zero_stiffness.gravity_sweep": "finding",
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
    "exp3.zero_stiffness.exact_model": "holds",
    "exp3.zero_stiffness.cad_gravity": "does not hold",
    "theory.decay": "holds",
    "theory.gamma": "holds",
    "theory.gamma_boundary": "holds",
    "stability.paper_gains": "finding",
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
}

# the same on the elastic plant (gtc.paper.elastic: one tick of delay, no armature, the joint
# torque loop): no task space and no adaptation (rigid-plant studies), its own motor-side check,
# the velocity study and the stability study
EXPECTED_ELASTIC = {k: v for k, v in EXPECTED.items() if not k.startswith(("task.", "adapt."))} | {
    "exp1.zero_stiffness.exact_model": "does not hold",
    "exp3.stiffness.motor_side": "holds",
    "theory.decay": "finding",
    "stability.paper_gains": "holds",
    "velocity.claim": "does not hold",
    "stability.inertia_or_elasticity": "holds",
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
    for v in saved:  # every verdict says how it was decided, and what kind it is
        assert v["rule"] and v["measured"]
        assert v["paper_claim"] is (v["key"] not in {"exp1.zero_stiffness.gravity_sweep", "exp1.delay", "exp2.superposition",
                                                     "exp3.observer", "task.tracks", "task.stiffer",
                                                     "stability.paper_gains", "stability.inertia_or_elasticity"}
                                  and not v["key"].startswith("adapt."))
    kinds = {v["key"]: v["kind"] for v in saved}
    assert {k for k, x in kinds.items() if x == "identity"} == {"exp3.stiffness.model", "theory.decay", "theory.gamma",
                                                                 "task.tracks"}
    assert {v["key"]: v["kind"] for v in saved_elastic}["theory.decay"] == "finding"  # its premise fails there


@pytest.fixture(scope="module")
def full_report(tmp_path_factory):
    """The full run (three seeds, six trajectory periods, every sweep point), as `gtc reproduce`."""
    out = tmp_path_factory.mktemp("full") / "report"
    return reproduce(out, quick=False, progress=None)


def test_the_full_run_gives_the_expected_verdicts(full_report):
    """The statuses the site's table states are the full run's, not only the quick run's."""
    assert {v.key: v.status for v in full_report["verdicts"]} == EXPECTED
    assert {v.key: v.status for v in full_report["elastic_verdicts"]} == EXPECTED_ELASTIC
    setup = full_report["data"]["rigid"]["e1"]
    assert len(setup.seeds) == 3 and setup.per_period_q.shape[2] == 5  # six periods, the first left out


def _my_drift(x) -> bool:
    """An independent reading of the drift rule on (seeds, periods): every seed rises every
    period, and the mean's last increase is at least half its first."""
    x = np.asarray(x, float)
    if x.shape[1] < 2 or not all(x[s, p + 1] > x[s, p] for s in range(x.shape[0]) for p in range(x.shape[1] - 1)):
        return False
    m = x.mean(axis=0)
    return (m[-1] - m[-2]) >= 0.5 * (m[1] - m[0])


def test_the_printed_numbers_are_the_raw_results(quick_report):
    """The counts and ranges a verdict prints, recomputed here from the measurements behind it."""
    from gtc.paper.adaptation import LABELS

    rigid, elastic = quick_report["data"]["rigid"], quick_report["data"]["elastic"]
    by = {v.key: v for v in quick_report["verdicts"]}
    by_el = {v.key: v for v in quick_report["elastic_verdicts"]}
    # exp1.stable: the finished count over the certified k
    for b, e1 in ((by, rigid["e1"]), (by_el, elastic["e1"])):
        cert = [j for j, k in enumerate(e1.k_values) if k > -e1.Omega]
        n = sum(bool(e1.finished[j, s]) for j in cert for s in range(len(e1.seeds)))
        assert b["exp1.stable"].measured.startswith(f"{n} of {len(cert) * len(e1.seeds)} runs finished")
        # the gravity-error sweep: each scale's status from the per-period arrays
        sweep = b["exp1.zero_stiffness.gravity_sweep"].measured
        for c, x, f in zip(e1.gravity_scales, e1.gravity_per_period_q, e1.gravity_finished):
            word = "drifts" if (_my_drift(x) or not all(f)) else "bounded"
            assert f"scale {c:g}: {word}" in sweep
    # adapt.sweep_stable: finished per law over the certified k, and at zero stiffness
    ad = rigid["ad"]
    k = np.asarray(ad.k_values, float)
    text = by["adapt.sweep_stable"].measured
    for i, label in enumerate(LABELS[1:]):
        f = np.asarray(ad.sweep_finished[i])
        assert f"{label}: {int(f[k > -ad.Omega].sum())}/{f[k > -ad.Omega].size} finished" in text
        assert f"{label}: {int(f[k <= -ad.Omega].sum())}/{f[k <= -ad.Omega].size}" in text
    # velocity.claim: the negative-K / SLC ratio range of the true velocity error
    vs = elastic["vs"]
    kv = list(vs.k_values)
    mean = np.asarray(vs.rms_qd, float).mean(axis=2)
    ratios = [mean[i, j] / mean[i, kv.index(0.0)] for i in range(mean.shape[0]) for j, kk in enumerate(kv) if kk < 0]
    assert f"{min(ratios):.3f}-{max(ratios):.3f}" in by_el["velocity.claim"].measured
    # exp2.deflection: the measured deflection less the twin's offset, over the prediction
    e2 = rigid["e2"]
    for i in range(2):
        r = (e2.measured[i] - e2.offset[i]) / e2.predicted[i, 1]
        lo, hi = f"{r.min():.4f}", f"{r.max():.4f}"
        assert f"ratio {lo if lo == hi else lo + '-' + hi}" in by["exp2.deflection"].measured
    # Exp. 3's zero-stiffness sag on the CAD plant, every seed
    e3 = rigid["e3"]
    lo, hi = f"{np.min(e3.sag):.2f}", f"{np.max(e3.sag):.2f}"
    assert f"sags {lo if lo == hi else lo + '-' + hi} rad" in by["exp3.zero_stiffness.cad_gravity"].measured


def test_every_seed_draws_its_own_plant_within_the_documented_ranges():
    from gtc.models import lwr4plus_elastic as lp
    from gtc.paper.elastic import elastic_setup

    setup = ex.paper_setup(quick=True)
    a, b = setup.for_seed(1), setup.for_seed(2)
    assert a.drawn != b.drawn and setup.for_seed(1).drawn == a.drawn  # per seed, reproducible
    for s in (a, b):
        for name, (lo, hi) in ex.DRAW_RANGES.items():
            assert all(lo <= f <= hi for f in s.drawn[name])
        assert ex.CAD_MISMATCH_RANGE[0] <= s.drawn["cad_mismatch"] <= ex.CAD_MISMATCH_RANGE[1]
    np.testing.assert_allclose(a.plant_robot.armature, np.array(ex.ARMATURE) * a.drawn["armature"])
    np.testing.assert_allclose(a.friction.viscous, np.array(ex.VISCOUS) * a.drawn["viscous"])
    # the plant's gravity error is the drawn fraction of the CAD set's
    q = setup.exp3_q
    g_model, g_cad = setup.controller_robot.gravity(q), ex.Robot.lwr4plus("cad").gravity(q)
    np.testing.assert_allclose(a.plant_robot.gravity(q), g_model + a.drawn["cad_mismatch"] * (g_cad - g_model), atol=1e-9)
    # the elastic plant draws K_J and B_theta over gtc.models.lwr4plus_elastic's ranges
    el = elastic_setup(quick=True).for_seed(1)
    p = el.elastic.arrays(7)
    for name in ex.ELASTIC_DRAWN:
        par = lp._BY_NAME[name]
        assert (np.asarray(par.low) <= p[name]).all() and (p[name] <= np.asarray(par.high)).all()
    # and the torque loop's damping is redesigned for them (damping ratio 0.7 of the locked-link loop)
    zeta = (p["torque_damping"] + p["damping"]) / (2 * np.sqrt(p["stiffness"] * p["shaped_inertia"]))
    np.testing.assert_allclose(zeta, lp.TORQUE_LOOP_DAMPING_RATIO)
    with pytest.raises(ValueError, match="for_seed: expected the nominal setup"):
        a.for_seed(3)
    # a setup without draws varies the noise only
    import dataclasses
    nominal = dataclasses.replace(setup, plant_draws=False)
    assert nominal.for_seed(1) is nominal


def test_verdict_text_comes_from_the_setup_and_the_data(quick_report):
    setup = ex.paper_setup(quick=True)
    by_key = {v.key: v for v in quick_report["verdicts"]}
    assert f"gain {setup.observer_gain:g} 1/s" in by_key["exp3.observer"].claim
    g_id, g_cad = setup.controller_robot.gravity(setup.exp3_q), setup.plant_robot.gravity(setup.exp3_q)
    mismatch = np.linalg.norm(g_cad - g_id) / np.linalg.norm(g_id)
    assert f"{100 * mismatch:.1f} % at the start" in by_key["exp3.zero_stiffness.cad_gravity"].note
    # the adaptation section (nominal plant) names the same mismatch
    assert f"{100 * mismatch:.1f} %" in by_key["adapt.sag"].measured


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
    block = text[text.index(".. verdicts:begin"):text.index(".. verdicts:end")]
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


def test_the_site_table_is_written_from_the_full_run(full_report, tmp_path):
    """docs/tutorials/reproduce.rst's verdict block is what write_verdict_table makes of the full
    run (`python -m gtc.paper.report --table RUN` regenerates it), claims and statuses alike."""
    from pathlib import Path

    from gtc.paper.report import load_columns, verdict_table_rst, write_verdict_table

    doc = Path(__file__).resolve().parents[1] / "docs" / "tutorials" / "reproduce.rst"
    assert verdict_table_rst(full_report["columns"]) in doc.read_text()
    # the writer round-trips through the run's JSON files and touches nothing else of the page
    copy = tmp_path / "page.rst"
    copy.write_text("intro\n\n.. verdicts:begin (x)\n\nSTALE-BLOCK\n\n.. verdicts:end\n\nafter\n")
    assert write_verdict_table(copy, load_columns(full_report["out"]))
    text = copy.read_text()
    assert text.startswith("intro\n\n.. verdicts:begin (x)\n") and text.endswith(".. verdicts:end\n\nafter\n")
    assert "STALE-BLOCK" not in text and verdict_table_rst(full_report["columns"]) in text
    assert not write_verdict_table(copy, load_columns(full_report["out"]))  # unchanged the second time
    with pytest.raises(ValueError, match="doc: expected a file with '.. verdicts:begin'"):
        write_verdict_table(_plain(tmp_path), full_report["columns"])


def _plain(tmp_path):
    p = tmp_path / "plain.rst"
    p.write_text("no block here\n")
    return p
