"""Issue 25 item 6: is the elastic stability answer about elasticity? The rule that decides
it on planted data either side, a quick run of gtc.paper.stability checked against
independent recomputations, the rigid plant's stability.paper_gains as a finding, and the
report's stability table with each plant's own case labels."""

from __future__ import annotations

import re

import numpy as np
import pytest

import gtc
from gtc.analysis import tuning
from gtc.paper import elastic as el
from gtc.paper import experiments as ex
from gtc.paper import report
from gtc.paper import rules
from gtc.paper import stability as sb
from gtc.paper import verdicts as v

EPS = 1e-9
CASES = ("Exp. 1 k = 0", "Exp. 1 k = 100")


# the rule, planted either side -------------------------------------------------------------


def _planted(**changes):
    """Inertia decides: the invented armature unstable, B_theta stable, its runs stable, the
    elastic plant (2 B_theta x 3 K_J, 2 gain sets) stable exactly where the rigid plant with that
    armature is."""
    d = dict(rigid_invented=[1.0, 0.9], rigid_shaped=[1.0 - EPS, 0.99], runs_stable=[True, True],
             elastic_radius=np.full((2, 3, 2), 0.99), rigid_at_shaped=np.full((2, 2), 0.98))
    return d | changes


def _grid(value, ratio, stiffness, case=0):
    """The planted elastic grid with one radius changed."""
    g = np.full((2, 3, 2), 0.99)
    g[ratio, stiffness, case] = value
    return g


def _rigid_at(value, ratio, case=1):
    r = np.full((2, 2), 0.98)
    r[ratio, case] = value
    return r


def test_inertia_decides_on_planted_data_either_side():
    assert rules.inertia_decides(**_planted())
    # the invented armature just stable: the armature does not change the answer
    assert not rules.inertia_decides(**_planted(rigid_invented=[1.0 - EPS, 0.9]))
    # the rigid plant with armature B_theta at the limit, or one of its runs not stable
    assert not rules.inertia_decides(**_planted(rigid_shaped=[1.0, 0.99]))
    assert not rules.inertia_decides(**_planted(runs_stable=[True, False]))
    # the elastic plant stable where the rigid plant with that armature is not: the springs stabilize
    assert not rules.inertia_decides(**_planted(rigid_at_shaped=_rigid_at(1.0, 1)))
    assert rules.inertia_decides(**_planted(rigid_at_shaped=_rigid_at(1.0 - EPS, 1)))
    assert not rules.inertia_decides(**_planted(rigid_at_shaped=_rigid_at(1.2, 1)))  # well above 1, not only at it
    assert not rules.inertia_decides(**_planted(rigid_shaped=[1.2, 0.99]))
    # an elastic plant well above 1 where the rigid plant is unstable too: not the springs stabilizing
    high = np.full((2, 3, 2), 0.99)
    high[1, :, 0] = 1.5
    assert rules.inertia_decides(**_planted(rigid_at_shaped=_rigid_at(1.0, 1), elastic_radius=high))
    # ... unless the elastic plant is unstable there too, at every K_J (radius 1 is not stable)
    soft = np.full((2, 3, 2), 0.99)
    soft[1, :, 0] = 1.0
    assert rules.inertia_decides(**_planted(rigid_at_shaped=_rigid_at(1.0, 1), elastic_radius=soft))
    soft[1, 2, 0] = 1.0 - EPS  # one K_J stable at that B_theta: there the springs stabilize
    assert not rules.inertia_decides(**_planted(rigid_at_shaped=_rigid_at(1.0, 1), elastic_radius=soft))
    # the springs destabilizing (elastic unstable where the rigid plant is stable) is not elasticity stabilizing
    assert rules.inertia_decides(**_planted(elastic_radius=_grid(1.5, 0, 1, case=1)))


def _verdict(**changes):
    d = _planted(**changes)
    return v.stability_inertia_or_elasticity(CASES, d["rigid_invented"], d["rigid_shaped"], d["runs_stable"], (0.1, 1.0),
                                             (1e4, 1.5e4, 2e4), d["elastic_radius"], d["rigid_at_shaped"], [0.03, 0.05],
                                             [0.8, 0.3], ("a1", "a2"), 1, invented_armature=[0.05, 0.05])


def test_inertia_or_elasticity_verdict_names_the_answer_and_the_numbers():
    ok = _verdict()
    assert ok.status == "holds" and ok.key == "stability.inertia_or_elasticity" and ok.paper_claim is False
    assert ok.measured.startswith("inertia:")
    assert "Exp. 1 k = 100: 0.9000 / 0.9900" in ok.measured and "0.1 B: 10000: 0.99000, 15000: 0.99000, 20000: 0.99000 (0.98000)" in ok.measured
    assert "a1 0.03 (B_theta 0.8), a2 <= 0.05 (B_theta 0.3)" in ok.measured and "destabilize at no grid point" in ok.measured
    el_ = _verdict(rigid_at_shaped=_rigid_at(1.0, 1))
    assert el_.status == "does not hold" and el_.measured.startswith("elasticity")
    neither = _verdict(rigid_invented=[0.99, 0.9])
    assert neither.status == "does not hold" and neither.measured.startswith("neither")
    worse = _verdict(elastic_radius=_grid(1.5, 0, 2, case=1))
    assert worse.status == "holds" and "destabilize at B_theta = 0.1 B, K_J = 20000 (Exp. 1 k = 100: 1.50000)" in worse.measured


# stability.paper_gains: a finding on the rigid plant, a verdict on the elastic one ---------------


def test_rigid_paper_gains_is_a_finding_about_the_assumed_armature():
    rigid = v.stability_paper_gains("rigid", CASES, [1.13, 1.16], [True], 1)
    assert rigid.status == "finding" and rigid.holds is None
    assert "assumed armature" in rigid.claim and "not a verdict on the paper" in rigid.note
    assert "not stable with the invented armature" in rigid.measured and "1.16000 (Exp. 1 k = 100)" in rigid.measured
    assert v.stability_paper_gains("rigid", CASES, [0.9, 0.8], [True], 1).holds is None
    # the elastic plant keeps its verdict, either side of 1
    assert v.stability_paper_gains("elastic", CASES, [0.99, 1.0 - EPS], [True, True], 1).status == "holds"
    assert v.stability_paper_gains("elastic", CASES, [0.99, 1.0], [True, True], 1).status == "does not hold"


# a quick run of the study, against independent recomputations -------------------------------


@pytest.fixture(scope="module")
def quick_study():
    return sb.study(quick=True)


def _number(text, pattern):
    return float(re.search(pattern, text).group(1))


def test_quick_study_numbers_match_independent_analyses(quick_study):
    s = quick_study
    setup, esetup = ex.paper_setup(quick=True), el.elastic_setup(quick=True)
    Bt = np.asarray(esetup.elastic.shaped_inertia, float)
    assert np.allclose(Bt, 0.25 * np.asarray(esetup.elastic.motor_inertia)) and np.allclose(s.shaped_inertia, Bt)
    # (a) the rigid plant with armature B_theta, Exp. 1 k = 100, straight from tuning
    i = s.cases.index("Exp. 1 k = 100")
    plant = gtc.Robot.lwr4plus("cad", armature=Bt)
    direct = tuning.sampled_data_margin(plant, setup.H_tracking, setup.Omega, setup.dt, K=100 * setup.H_tracking,
                                        delay_ticks=1, samples=s.samples, warn=False)
    assert s.rigid_shaped[i] == pytest.approx(direct.radius.max(), rel=1e-12)
    invented = tuning.sampled_data_margin(gtc.Robot.lwr4plus("cad", armature=ex.ARMATURE), setup.H_tracking, setup.Omega,
                                          setup.dt, K=100 * setup.H_tracking, delay_ticks=1, samples=s.samples, warn=False)
    assert s.rigid_invented[i] == pytest.approx(invented.radius.max(), rel=1e-12) and invented.radius.max() > 1
    # (c) the elastic plant at B_theta = 0.1 B, K_J = 1e4 with D designed by hand: 2 * 0.7 sqrt(K_J B_theta) - D_J
    B = np.asarray(esetup.elastic.motor_inertia, float)
    joints = gtc.ElasticJoints.lwr4plus(torque_noise_std=el.TORQUE_NOISE, stiffness=1e4, shaped_inertia=0.1 * B,
                                        torque_damping=1.4 * np.sqrt(1e4 * 0.1 * B) - 0.5)
    worst = max(tuning.sampled_data_margin(setup.controller_robot, H, setup.Omega, setup.dt, K=k * H, delay_ticks=1,
                                           samples=s.samples, warn=False, plant="elastic", elastic=joints,
                                           plant_robot=robot, velocity="filtered_difference",
                                           velocity_cutoff=200.0).radius.max()
                for H, ks, robot in ((setup.H_tracking, (-25.0, -15.0, 0.0, 10.0, 30.0, 100.0), gtc.Robot.lwr4plus("cad")),
                                     (setup.H_interaction, (0.0, 100.0), gtc.Robot.lwr4plus("identified")))
                for k in ks)
    a, b = s.shaped_ratios.index(0.1), s.stiffnesses.index(1e4)
    assert s.elastic_worst[a, b] == pytest.approx(worst, rel=1e-12)
    # the documented point is what stability.paper_gains reports on the elastic plant
    doc = el.stability(esetup)
    np.testing.assert_allclose(s.elastic_radius[s.shaped_ratios.index(0.25), s.stiffnesses.index(1.5e4)], doc.radius,
                               rtol=1e-12)
    # (b) the threshold armature: stable at it, unstable just below it (joint by joint)
    j = s.joint_names.index("e1")
    assert s.invented_armature[j] < s.threshold_armature[j] < Bt[j]

    def e1_worst(a_e1):
        arm = np.array(ex.ARMATURE, float)
        arm[j] = a_e1
        return el.stability(sb.rigid_setup(arm, quick=True), samples=s.samples).joint_radius[:, j].max()

    assert e1_worst(s.threshold_armature[j]) < 1.0 <= e1_worst(0.99 * s.threshold_armature[j])


def test_quick_study_printed_numbers_are_its_arrays(quick_study):
    s = quick_study
    text = "\n".join(sb.lines(s))
    i = s.cases.index("Exp. 1 k = 0")
    row = re.search(r"Exp\. 1 k = 0 +([\d.]+) +([\d.]+) +([\d.]+)", text)
    a, b = s.shaped_ratios.index(0.25), s.stiffnesses.index(1.5e4)
    np.testing.assert_allclose([float(x) for x in row.groups()],
                               [s.rigid_invented[i], s.rigid_shaped[i], s.elastic_radius[a, b, i]], atol=5e-6)
    grid = re.search(r"\n0\.1 +([\d.]+) +([\d.]+) +([\d.]+) +([\d.]+)", text)
    np.testing.assert_allclose([float(x) for x in grid.groups()],
                               list(s.elastic_radius[0].max(axis=-1)) + [s.rigid_at_shaped[0].max()], atol=5e-6)
    assert _number(text, r"e1 ([\d.]+) \(") == pytest.approx(s.threshold_armature[s.joint_names.index("e1")], rel=2e-3)
    # the delayed runs: with armature B_theta none saturates; with the invented one they sit at the torque limits
    assert s.run_stable[1].all() and not s.run_stable[0].any() and (s.run_saturated[0] > 0).all()
    verdict = sb.verdict(s)
    assert verdict.status == "holds" and verdict.measured.startswith("inertia:")
    assert f"rigid, invented armature {s.rigid_invented.max():.5f}" in verdict.measured
    assert f"rigid, armature B_theta {s.rigid_shaped.max():.5f}" in verdict.measured


# the report's stability table: each plant under its own labels ----------------------------------


def _stab(plant, cases, radius):
    return el.Stability(plant, tuple(cases), np.array(radius), ("a1",) * len(cases), np.array([True]), 1, 1e-3)


def test_stability_table_gives_each_plant_its_own_case_labels():
    rigid = _stab("rigid", ("Exp. 1 k = 0", "Exp. 1 k = 100"), [1.13, 1.16])
    elastic = _stab("elastic", ("Exp. 1 k = 100", "Exp. 3 k = 0"), [0.99, 0.98])
    _, _, table = report._section_stability([rigid, elastic])
    rows = re.findall(r"<tr>(.*?)</tr>", table)[1:]
    cells = [re.findall(r"<td>(.*?)</td>", r) for r in rows]
    by_label = {c[0]: c[1:] for c in cells}
    assert by_label["Exp. 1 k = 0"] == ["Exp. 1 k = 0: 1.13000 (a1), rate +122.22 1/s", "-"]
    assert by_label["Exp. 1 k = 100"][1].startswith("Exp. 1 k = 100: 0.99000")
    assert by_label["Exp. 3 k = 0"] == ["-", "Exp. 3 k = 0: 0.98000 (a1), rate -20.20 1/s"]
