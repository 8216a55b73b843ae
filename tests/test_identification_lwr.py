"""gtc.paper.identification.lwr_study: identify the LWR's CAD plant through the
identified-set controller, and the zero-stiffness sag with the identified model."""

import numpy as np
import pytest

pytest.importorskip("cvxpy")

from gtc.identification import samples_from_result, stacked_regressor  # noqa: E402
from gtc.paper.identification import lwr_study  # noqa: E402


@pytest.fixture(scope="module")
def study():
    return lwr_study(quick=True)


def test_the_sags_are_the_final_deviation_of_the_raw_positions(study):
    setup, res = study["setup"], study["results"]
    for key in ("prior", "identified", "no_mismatch"):
        r = res[f"sag_{key}"]
        # the hold is Exp. 3's: its pose, its duration, every tick run to the end
        np.testing.assert_array_equal(r.q_des[-1], setup.exp3_q)
        assert r.success and r.t[-1] == pytest.approx(setup.exp3_duration - setup.dt)
        assert study["sag"][key] == pytest.approx(np.linalg.norm(r.q[-1] - setup.exp3_q), rel=1e-12)
    assert study["sag_ratio"] == pytest.approx(study["sag"]["identified"] / study["sag"]["prior"], rel=1e-12)
    assert study["sag_disappears"] == (study["sag_ratio"] < study["disappears_below"])


def test_the_identified_sag_is_smaller_than_the_priors(study):
    sag = study["sag"]
    assert sag["identified"] < sag["prior"]
    # generous: measured 0.476 rad -> 2.0 mrad (ratio 0.0043) on the quick study; 0.1 leaves 20x of margin
    assert sag["identified"] < 0.1 * sag["prior"]


def test_the_identified_model_is_physically_consistent(study):
    model, ident = study["model"], study["identification"]
    assert all(v > 0 for v in study["min_eigenvalue"])
    assert model.physical_violations == ()
    e = ident.extras(ident.theta)
    assert all(np.all(e[k] >= 0) for k in ("armature", "viscous", "coulomb"))
    # the controller's model is the written one: its armature from the side file, its bodies the estimate's
    np.testing.assert_allclose(model.armature, e["armature"], rtol=1e-12, atol=0)
    N = 10 * model.nv
    np.testing.assert_allclose(model.inertial_parameters()[:N], ident.theta[:N], rtol=1e-9, atol=1e-12)


def test_the_base_error_compares_what_the_torque_sees(study):
    # both vectors on the prior's base: Y theta = Y_b pi_b(theta) on samples the base was not built
    # from, for the CAD plant's theta and the estimate's, so the error is the whole torque-visible gap
    setup, ident = study["setup"], study["identification"]
    base, robot = ident.base, setup.controller_robot
    theta_cad = setup.plant_robot.inertial_parameters(armature=True, friction=True)
    n = robot.nv
    theta_cad[-2 * n:-n], theta_cad[-n:] = setup.friction.viscous, setup.friction.coulomb
    rng = np.random.default_rng(11)
    q = np.array([robot.random_configuration(rng) for _ in range(30)])
    qd, qdd = rng.standard_normal((2, 30, n))
    Y = stacked_regressor(robot, q, qd, qdd, coulomb_velocity=ident.coulomb_velocity)
    for theta in (theta_cad, ident.theta):
        np.testing.assert_allclose(base.regressor(Y) @ base.project(theta), Y @ theta, rtol=0,
                                   atol=1e-9 * np.abs(Y @ theta).max())
    ref = base.project(theta_cad)
    for key, theta in (("prior", ident.theta_prior), ("ols", ident.theta_ols), ("consistent", ident.theta)):
        err = np.linalg.norm(base.project(theta) - ref) / np.linalg.norm(ref)
        assert study["base_error"][key] == pytest.approx(err, rel=1e-12)
    # generous: measured 0.62 (prior) -> 0.011 (consistent); half the prior's leaves 25x of margin
    assert study["base_error"]["consistent"] < 0.5 * study["base_error"]["prior"]
    assert study["armature"]["plant"] == pytest.approx(list(setup.plant_robot.armature))
    # by construction: the first joint's rotor and link 1 turn about the same vertical axis only, so its
    # armature is seen only together with link 1's inertia about that axis
    assert study["armature"]["alone"][0] is False


def test_the_held_out_torque_rms_is_the_written_models_prediction(study):
    # the consistent estimate's held-out RMS, recomputed from the held-out Result with the written
    # model's own dynamics (M qdd + C qd + g, armature in M) plus its side file's friction
    model, ident, v = study["model"], study["identification"], study["validation"]
    run = samples_from_result(study["results"]["held_out"])
    e = ident.extras(ident.theta)
    pred = np.array([model.mass_matrix(q) @ a + model.coriolis_matrix(q, qd) @ qd + model.gravity(q)
                     for q, qd, a in zip(run.q, run.qd, run.qdd)])
    pred += e["viscous"] * run.qd + e["coulomb"] * np.tanh(run.qd / ident.coulomb_velocity)
    rms = np.sqrt(np.mean((pred - run.tau) ** 2, axis=0))
    np.testing.assert_allclose(v["consistent"]["rms"], rms, rtol=1e-6)
    # generous: measured 1.78 Nm (prior) -> 0.042 Nm (consistent); a quarter leaves 10x of margin
    assert v["consistent"]["rms_all"] < 0.25 * v["prior"]["rms_all"]
