"""Identification (gtc.identification, gtc identify): the stacked regressor, the derivative
filter, base parameters and OLS, the physically consistent estimate, the identified URDF."""

import dataclasses
import warnings

import numpy as np
import pytest

import gtc
from gtc.identification import (ExcitationError, RunError, base_parameters, differentiate, identify, load_run,
                                samples_from_result, stacked_regressor, validate)
from gtc.identification.derivatives import edge
from gtc.identification.output import read_side_file, side_file

ARMS = {
    "lwr4plus": lambda **kw: gtc.Robot.lwr4plus("cad", **kw),
    "panda": lambda **kw: gtc.Robot.example("panda", **kw),
    "fr3": lambda **kw: gtc.Robot.fr3(**kw),
}


def _samples(robot, T, seed=0):
    rng = np.random.default_rng(seed)
    q = np.array([robot.random_configuration(rng) for _ in range(T)])
    qd, qdd = rng.standard_normal((2, T, robot.nv))
    return q, qd, qdd


# the stacked regressor ----------------------------------------------------------------


@pytest.mark.parametrize("arm", sorted(ARMS))
@pytest.mark.parametrize("armature, friction", [(False, False), (True, False), (True, True), (False, True)])
def test_stacked_regressor_is_the_per_sample_regressor(arm, armature, friction):
    robot = ARMS[arm]()
    q, qd, qdd = _samples(robot, 25)
    Y = stacked_regressor(robot, q, qd, qdd, armature=armature, friction=friction, coulomb_velocity=0.05)
    n = robot.nv
    assert Y.shape == (25 * n, 10 * n + (n if armature else 0) + (2 * n if friction else 0))
    for t in range(25):
        Yt = robot.passivity_regressor(q[t], qd[t], qd[t], qdd[t], armature=armature, friction=friction,
                                       coulomb_velocity=0.05)
        np.testing.assert_allclose(Y[t * n:(t + 1) * n], Yt, rtol=0, atol=1e-12 * max(1.0, np.abs(Yt).max()))


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_stacked_regressor_matches_pinocchio(arm):
    pin = pytest.importorskip("pinocchio")
    robot = ARMS[arm]()
    model = pin.buildModelFromXML(robot.urdf)
    locked = robot._build_args.get("locked_joints") or []
    if locked:
        q_lock = pin.neutral(model)
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in locked], q_lock)
    data = model.createData()
    q, qd, qdd = _samples(robot, 20, seed=3)
    Y = stacked_regressor(robot, q, qd, qdd, armature=False, friction=False)
    n = robot.nv
    for t in range(20):
        Yp = pin.computeJointTorqueRegressor(model, data, q[t], qd[t], qdd[t])
        scale = max(1.0, np.abs(Yp).max())
        assert np.abs(Y[t * n:(t + 1) * n] - Yp).max() <= 1e-12 * scale


def test_stacked_regressor_fills_out_in_place_or_refuses_it_naming_it():
    robot = gtc.Robot.fr3()
    q, qd, qdd = _samples(robot, 30, seed=4)
    Y = stacked_regressor(robot, q, qd, qdd)
    out = np.full_like(Y, np.nan)
    assert stacked_regressor(robot, q, qd, qdd, out=out) is out
    np.testing.assert_array_equal(out, Y)
    small = np.empty((30 * 7, 70))
    assert stacked_regressor(robot, q, qd, qdd, armature=False, friction=False, out=small) is small
    np.testing.assert_array_equal(small, Y[:, :70])
    with pytest.raises(ValueError, match=r"out: expected shape \(210, 91\), got \(210, 70\)"):
        stacked_regressor(robot, q, qd, qdd, out=small)
    with pytest.raises(TypeError, match=r"out: expected a writable C-contiguous float64 array of shape \(210, 91\), "
                                        r"got an array of dtype float32"):
        stacked_regressor(robot, q, qd, qdd, out=out.astype(np.float32))
    read_only = out.copy()
    read_only.flags.writeable = False
    for bad in (read_only, np.asfortranarray(out), out.reshape(-1)):
        with pytest.raises(TypeError, match=r"out: expected a writable C-contiguous float64 array"):
            stacked_regressor(robot, q, qd, qdd, out=bad)
    with pytest.raises(TypeError, match=r"out: .* got an object of type list"):
        stacked_regressor(robot, q, qd, qdd, out=[])


def test_the_identification_benchmark_reads_through_run_py():
    """make bench runs benchmarks/identify.py as a FOREIGN program: its pair lines become
    rows (the stacking against pinocchio's regressor with the issue's 1.5x target; the
    stacking with a fresh output)."""
    import sys
    from pathlib import Path

    pytest.importorskip("pinocchio")
    sys.path.insert(0, str(Path(__file__).parent.parent / "benchmarks"))
    try:
        import run
    finally:
        sys.path.pop(0)
    assert ("benchmarks/identify.py", "Identification (regressor stacking)") in run.FOREIGN
    rows, note = run.foreign_rows("benchmarks/identify.py", "Identification (regressor stacking)", quick=True)
    assert note == "" and len(rows) == 2
    stack, fresh = rows
    assert stack["robot"] == "fr3" and stack["rounds"] == 6 and stack["pair"]["target"] == ["<=", 1.5]
    assert "from Python" in stack["pair"]["b"] and stack["a"]["median"] > 0 and stack["b"]["median"] > 0
    assert stack["side_check"] == "" and fresh["pair"]["target"] is None


def test_stacked_regressor_refuses_bad_input_naming_it():
    robot = gtc.Robot.lwr4plus("cad")
    q, qd, qdd = _samples(robot, 5)
    with pytest.raises(ValueError, match=r"qd: expected shape \(T, 7\)"):
        stacked_regressor(robot, q, qd[:, :6], qdd)
    with pytest.raises(ValueError, match=r"q, qd, qdd: expected the same number of samples, got 5, 4, 5"):
        stacked_regressor(robot, q, qd[:4], qdd)
    qdd[3, 2] = np.nan
    with pytest.raises(ValueError, match=r"non-finite one at sample 3"):
        stacked_regressor(robot, q, qd, qdd)
    with pytest.raises(ValueError, match=r"coulomb_velocity: expected a finite value > 0"):
        stacked_regressor(robot, q, qd, qd, coulomb_velocity=0.0)


# velocities and accelerations -----------------------------------------------------------


def _sines(dt=1e-3, seconds=4.0):
    t = np.arange(0.0, seconds, dt)[:, None]
    a, w = np.array([0.5, 0.3, 0.2]), 2 * np.pi * np.array([0.3, 0.7, 1.1])
    return t, a * np.sin(w * t), a * w * np.cos(w * t), -a * w ** 2 * np.sin(w * t)


@pytest.mark.parametrize("noise, tol_q, tol_qd, tol_qdd", [(0.0, 1e-5, 5e-5, 5e-4), (1e-4, 1e-4, 2e-3, 2e-2)])
def test_differentiate_recovers_the_derivatives_of_sines(noise, tol_q, tol_qd, tol_qdd):
    dt = 1e-3
    t, q, qd, qdd = _sines(dt)
    rng = np.random.default_rng(0)
    qf, v, acc = differentiate(q + noise * rng.standard_normal(q.shape), dt, cutoff=10.0)
    inner = slice(edge(dt, 10.0), -edge(dt, 10.0))  # what identification keeps
    rel = lambda x, ref: np.abs(x - ref)[inner].max() / np.abs(ref).max()
    assert rel(qf, q) < tol_q and rel(v, qd) < tol_qd and rel(acc, qdd) < tol_qdd
    # and the filter is not the identity: the noise's derivative (~ noise / dt^2) is cut
    if noise:
        raw = np.gradient(np.gradient(q + noise * rng.standard_normal(q.shape), dt, axis=0), dt, axis=0)
        assert rel(raw, qdd) > 100 * tol_qdd


def test_differentiate_refuses_bad_settings():
    _, q, _, _ = _sines()
    with pytest.raises(ValueError, match=r"cutoff: expected below the Nyquist frequency 1 / \(2 dt\) = 500 Hz, got 600 Hz"):
        differentiate(q, 1e-3, cutoff=600.0)
    with pytest.raises(ValueError, match=r"q: expected more than 15 samples for the zero-phase filter, got 10"):
        differentiate(q[:10], 1e-3)
    q[7, 1] = np.inf
    with pytest.raises(ValueError, match=r"q: expected finite values, got a non-finite one at sample 7"):
        differentiate(q, 1e-3)


# simulated runs -----------------------------------------------------------------------------


def _run(robot, *, seconds=2.0, seed=1, friction=True, scale=0.2, hold=False, slow_joint=None, save=None):
    """A rich excitation (three harmonics per joint) on plant = model (semi-implicit Euler,
    so the logged qd differences are the plant's own accelerations)."""
    n = robot.nv
    rng = np.random.default_rng(seed)
    q0 = 0.5 * (np.clip(robot.position_lower, -3, 3) + np.clip(robot.position_upper, -3, 3))
    if hold:
        traj = gtc.Hold(q0)
    else:
        amps = rng.uniform(-scale, scale, (3, n))
        if slow_joint is not None:
            amps[:, slow_joint] *= 0.02
        traj = gtc.SumOfCosines(q0, amps, np.array([seconds, seconds / 2, seconds / 4]), seconds)
    fr = gtc.Friction(viscous=np.linspace(0.3, 0.8, n), coulomb=np.linspace(0.5, 1.5, n)) if friction else None
    ctrl = gtc.GTC(robot, K=100.0, Omega=30.0, H=2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = gtc.simulate(gtc.Scenario(robot, ctrl, traj, seconds, name="excite",
                                        plant=gtc.PlantSpec(integrator="semi_implicit_euler", friction=fr)))
    if save is not None:
        res.save(save)
    return res, fr


def _true_theta(robot, fr):
    theta = robot.inertial_parameters(armature=True, friction=True)
    n = robot.nv
    if fr is not None:
        theta[-2 * n:-n], theta[-n:] = fr.viscous, fr.coulomb
    return theta


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_noise_free_data_recover_the_base_parameters(arm):
    robot = ARMS[arm](armature=np.linspace(0.05, 0.15, 7))
    res, fr = _run(robot)
    ident = identify([samples_from_result(res, derivatives="logged")], robot, consistent=False)
    truth = ident.base.project(_true_theta(robot, fr))
    err = np.linalg.norm(ident.ols.theta_base - truth) / np.linalg.norm(truth)
    assert err < 1e-8, err
    assert ident.ols.unexcited == [] and ident.ols.sigma < 1e-8
    assert ident.base.rank < len(ident.base.names)  # the combinations are not the parameters


def test_base_parameters_span_every_sample():
    # Y theta depends on theta only through theta_base, for samples the QR never saw
    robot = gtc.Robot.fr3()
    base = base_parameters(robot)
    Y = stacked_regressor(robot, *_samples(robot, 30, seed=11))
    theta = np.random.default_rng(2).standard_normal(len(base.names))
    np.testing.assert_allclose(Y @ theta, base.regressor(Y) @ base.project(theta), rtol=0, atol=1e-9 * np.abs(Y @ theta).max())


def test_ols_standard_errors_match_the_spread_of_the_estimates():
    from gtc.identification import least_squares

    robot = gtc.Robot.fr3()
    base = base_parameters(robot)
    Y = stacked_regressor(robot, *_samples(robot, 150, seed=4))
    tau0 = Y @ robot.inertial_parameters(armature=True, friction=True)
    rng = np.random.default_rng(0)
    fits = [least_squares(Y, tau0 + 0.5 * rng.standard_normal(tau0.size), base) for _ in range(40)]
    spread = np.std([f.theta_base for f in fits], axis=0, ddof=1)
    se = np.median([f.std_error for f in fits], axis=0)
    ratio = spread / se
    assert 0.7 < np.median(ratio) < 1.3 and np.all((ratio > 0.4) & (ratio < 1.8)), ratio
    assert abs(np.median([f.sigma for f in fits]) - 0.5) < 0.02
    # and the truth is recovered without noise
    exact = least_squares(Y, tau0, base)
    truth = base.project(robot.inertial_parameters(armature=True, friction=True))
    assert np.linalg.norm(exact.theta_base - truth) / np.linalg.norm(truth) < 1e-10


def test_a_hold_is_refused_naming_what_it_cannot_see():
    robot = gtc.Robot.lwr4plus("cad", armature=0.1)
    res, _ = _run(robot, hold=True, friction=False)
    with pytest.raises(ExcitationError, match=r"the data do not excite \d+ of the 62 base parameter direction\(s\): .*more in ExcitationError.unexcited") as e:
        identify([samples_from_result(res, derivatives="logged")], robot, consistent=False)
    for name in ("viscous[", "coulomb[", "armature[", "I_zz"):
        assert any(name in u for u in e.value.unexcited), name
    flagged = identify([samples_from_result(res, derivatives="logged")], robot, consistent=False, allow_unexcited=True)
    assert flagged.ols.unexcited == e.value.unexcited and np.all(np.isinf(flagged.ols.std_error))


def test_the_consistent_estimate_is_physical_where_ols_is_not():
    # planted: torque noise, and link 7 barely moved by its joint (2% of the others' amplitude)
    robot = gtc.Robot.lwr4plus("cad", armature=0.1)
    res, fr = _run(robot, slow_joint=6)
    run = samples_from_result(res, derivatives="logged")
    rng = np.random.default_rng(5)
    run = dataclasses.replace(run, tau=run.tau + 0.3 * rng.standard_normal(run.tau.shape))
    ident = identify([run], robot, lambdas=(1e-3, 1.0), folds=2)
    assert ident.min_eigenvalues(ident.theta_prior).min() > 0  # the truth is physical
    assert ident.min_eigenvalues(ident.theta_ols).min() < 0  # OLS is not
    assert ident.min_eigenvalues(ident.theta).min() >= 1e-6 * (1 - 1e-6)  # the consistent one is, by construction
    extras = ident.extras(ident.theta)
    assert all(np.all(extras[k] >= 0) for k in extras)
    assert set(ident.lambda_scores) == {1e-3, 1.0} and ident.lam in ident.lambda_scores
    # and it predicts as well as OLS (within 1%) on the data's own torque
    v = validate(ident, run)
    assert v["consistent"]["rms_all"] < 1.01 * v["ols"]["rms_all"]
    # the friction it finds is the plant's (joints 1-6, to 10%)
    np.testing.assert_allclose(extras["viscous"][:6], fr.viscous[:6], rtol=0.1)
    np.testing.assert_allclose(extras["coulomb"][:6], fr.coulomb[:6], rtol=0.1)


def test_the_validation_figure_plots_the_validations_own_arrays(tmp_path):
    from gtc._results_dir import ResultsDirError, file_kind
    from gtc.identification.plots import plot_validation, validation_figure, validation_series

    robot = gtc.Robot.lwr4plus("cad", armature=0.1)
    train, _ = _run(robot, seconds=1.0, seed=1)
    held, _ = _run(robot, seconds=1.0, seed=2)
    ident = identify([samples_from_result(train, derivatives="logged")], robot, consistent=False)
    run = samples_from_result(held, cutoff=20.0)  # filtered: the edge samples are dropped, t starts later
    v = validate(ident, run)
    e = edge(run.dt, 20.0)
    np.testing.assert_allclose(v["t"], np.asarray(held.t)[e:len(held.t) - e], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(v["predicted"]["ols"], ident.predict(run, ident.theta_ols))
    # the rms in the table is that of the returned series
    for k in ("prior", "ols", "consistent"):
        rms = np.sqrt(np.mean((v["predicted"][k] - v["measured"]) ** 2, axis=0))
        np.testing.assert_allclose(v[k]["rms"], rms, rtol=1e-12)
    # the plotted series are views of validate's arrays, and the figure draws exactly them
    series = validation_series(v)
    assert [s["joint"] for s in series] == list(robot.joint_names)
    fig = validation_figure(series)
    for j, (s, ax) in enumerate(zip(series, fig.axes)):
        assert s["t"] is v["t"] and np.shares_memory(s["measured"], v["measured"])
        np.testing.assert_array_equal(s["measured"], run.tau[:, j])
        lines = ax.get_lines()
        assert [ln.get_label().split()[0] for ln in lines] == ["measured", "prior", "ols", "consistent"]
        for ln, k in zip(lines, ("measured", "prior", "ols", "consistent")):
            ref = v["measured"][:, j] if k == "measured" else v["predicted"][k][:, j]
            np.testing.assert_array_equal(ln.get_ydata(), ref)
            np.testing.assert_array_equal(ln.get_xdata(), v["t"])
    # written through gtc's one writer: its marker is found, it is replaced, a user's file is refused
    out = tmp_path / "validation.png"
    for _ in range(2):
        plot_validation(v, out)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and file_kind(out) == "identify-plot"
    mine = tmp_path / "mine.png"
    mine.write_bytes(b"\x89PNG\r\n\x1a\nmine")
    with pytest.raises(ResultsDirError, match=r"path: .*mine\.png' is a file gtc did not write"):
        plot_validation(v, mine)
    assert mine.read_bytes() == b"\x89PNG\r\n\x1a\nmine"
    with pytest.raises(ValueError, match=r"path: expected a file name ending in \.png, got '.*\.jpg'"):
        plot_validation(v, tmp_path / "v.jpg")
    with pytest.raises(ValueError, match=r"v: expected the output of gtc.identification.validate \(with 't'\)"):
        validation_series({"joint_names": []})


def test_the_consistent_estimate_fits_noise_free_data_from_a_wrong_prior():
    from gtc.simulation.plant import perturbed_urdf

    robot = gtc.Robot.lwr4plus("cad", armature=0.1)
    res, fr = _run(robot)
    # the prior: masses 1.3x, inertias 0.7x, no armature
    prior = robot.rebuilt(perturbed_urdf(robot.urdf, 1.3, 0.7, None, robot), armature=0.0)
    ident = identify([samples_from_result(res, derivatives="logged")], prior, lambdas=(1e-7, 1e-3), folds=2)
    truth = ident.base.project(_true_theta(robot, fr))
    rel = lambda th: np.linalg.norm(ident.base.project(th) - truth) / np.linalg.norm(truth)
    assert rel(ident.theta_prior) > 0.5 and rel(ident.theta) < 1e-5 and ident.lam == 1e-7
    assert ident.min_eigenvalues(ident.theta).min() > 0
    with pytest.raises(ValueError, match=r"lambdas: expected a finite value > 0, got -1"):
        identify([samples_from_result(res, derivatives="logged")], prior, lambdas=(1e-3, -1))


# output and the command --------------------------------------------------------------------


@pytest.mark.parametrize("arm", ["panda", "fr3"])
def test_identified_urdf_and_side_file_round_trip(arm, tmp_path):
    from gtc.identification.output import write_identified

    robot = ARMS[arm]()
    n = robot.nv
    theta = robot.inertial_parameters(armature=True, friction=True)
    theta[10 * n:] = np.random.default_rng(0).uniform(0.01, 0.2, 3 * n)
    k = 10 * n
    urdf, side = write_identified(tmp_path / "identified.urdf", robot, theta, nv=n, armature=theta[k:k + n],
                                  viscous=theta[k + n:k + 2 * n], coulomb=theta[k + 2 * n:], coulomb_velocity=0.01,
                                  source="test")
    assert side == tmp_path / "identified.gtc.json" == side_file(urdf)
    loaded = gtc.Robot.from_urdf(tmp_path / "identified.urdf")
    np.testing.assert_array_equal(loaded.armature, theta[k:k + n])
    np.testing.assert_allclose(loaded.inertial_parameters(), theta[:k], rtol=0, atol=1e-12)
    assert loaded.ee_frame == robot.ee_frame and loaded.nv == n
    assert read_side_file(urdf)["viscous"] == list(theta[k + n:k + 2 * n])
    # an explicit armature wins over the side file's
    np.testing.assert_array_equal(gtc.Robot.from_urdf(urdf, armature=0.5).armature, np.full(n, 0.5))


def test_a_bad_side_file_is_refused_naming_it(tmp_path):
    robot = gtc.Robot.lwr4plus("cad")
    (tmp_path / "arm.urdf").write_text(robot.urdf)
    (tmp_path / "arm.gtc.json").write_text('{"format": "gtc-identified-1", "joint_names": ["a"], "armature": [-1], '
                                           '"viscous": [0], "coulomb": [0]}')
    with pytest.raises(ValueError, match=r"side file '.*arm\.gtc\.json': 'armature' expected 1 finite values >= 0"):
        gtc.Robot.from_urdf(tmp_path / "arm.urdf")


def test_gtc_identify_writes_the_model_and_validates(tmp_path, capsys):
    from gtc.cli import main

    robot = gtc.Robot.lwr4plus("cad", armature=0.1)
    _run(robot, seconds=2.0, seed=1, save=tmp_path / "train")
    _run(robot, seconds=2.0, seed=2, save=tmp_path / "held_out")
    out = tmp_path / "identified.urdf"
    rc = main(["identify", str(tmp_path / "train"), "-o", str(out), "--validate", str(tmp_path / "held_out"),
               "--lambdas", "1e-3,1,100", "--plots", str(tmp_path / "validation.png")])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "base parameters of 91" in text and "torque prediction on" in text and "lambda" in text
    from gtc._results_dir import file_kind

    assert f"wrote {tmp_path / 'validation.png'}" in text and file_kind(tmp_path / "validation.png") == "identify-plot"
    for col in ("prior", "ols", "consistent"):
        assert col in text
    side = read_side_file(out)
    np.testing.assert_array_equal(gtc.Robot.from_urdf(out).armature, side["armature"])
    # filtered derivatives of a noise-free 2 s run: armature within 10% of the plant's 0.1 on joints 2-6
    # (joint 1's armature and link 1's I_zz enter as one base parameter: the split is the prior's)
    np.testing.assert_allclose(side["armature"][1:6], 0.1, rtol=0.1)


def test_gtc_identify_names_a_corrupt_or_short_run(tmp_path, capsys):
    from gtc.cli import main

    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "results.npz").write_bytes(b"not an npz")
    assert main(["identify", str(bad), "-o", str(tmp_path / "x.urdf")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad / "results.npz") in err[0] and "cannot be read as a gtc result" in err[0]

    robot = gtc.Robot.lwr4plus("cad", armature=0.1)
    _run(robot, seconds=0.3, save=tmp_path / "short")  # 300 ticks: 150 at each end for the 20 Hz filter
    assert main(["identify", str(tmp_path / "short"), "-o", str(tmp_path / "x.urdf")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(tmp_path / "short" / "results.npz") in err[0] and "too short for identification" in err[0]
    with pytest.raises(RunError, match=r"too short"):
        load_run(tmp_path / "short")


# excitation ----------------------------------------------------------------------------------


def test_gtc_excite_writes_a_runnable_scenario_within_the_limits(tmp_path, capsys):
    from pathlib import Path

    from gtc.cli import main
    from gtc.simulation.scenario_file import load_scenario

    src = Path(__file__).resolve().parents[1] / "examples" / "fr3_tracking.toml"
    out = tmp_path / "excite.toml"
    rc = main(["excite", str(src), "-o", str(out), "--harmonics", "2", "--samples", "60", "--iterations", "8",
               "--period", "4", "--periods", "2"])
    text = capsys.readouterr().out
    assert rc == 0, text
    first, last = (float(x) for x in text.split("cond(Y_base) ")[1].split()[0:3:2])
    assert last < first  # the optimization improved on its start
    sc, orig = load_scenario(out), load_scenario(src)
    assert sc.duration == 8.0 and isinstance(sc.trajectory, gtc.SumOfCosines) and sc.trajectory.amplitudes.shape == (2, 7)
    np.testing.assert_array_equal(sc.trajectory.q0, orig.trajectory.q0)
    assert sc.hardware == orig.hardware and sc.robot.name == orig.robot.name
    assert gtc.check_limits(sc.robot, sc.trajectory, np.arange(0.0, sc.duration, 1e-3)) == []
    with pytest.raises(ValueError, match=r"q0: joint .* is not inside its limits less the margin"):
        from gtc.identification.excitation import excite

        excite(sc.robot, sc.robot.position_upper, harmonics=1, samples=10, iterations=1)


def test_identify_and_excite_never_overwrite_a_users_file(tmp_path, capsys):
    """gtc identify -o and gtc excite -o go through gtc's one writer: a user's file is
    refused before any work, gtc's own output of the same kind is replaced."""
    from pathlib import Path

    from gtc.cli import main

    robot = gtc.Robot.lwr4plus("cad", armature=0.1)
    _run(robot, seconds=1.0, seed=1, save=tmp_path / "train")
    mine = tmp_path / "mine.urdf"
    mine.write_text("<robot name='mine'/>")
    assert main(["identify", str(tmp_path / "train"), "-o", str(mine)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "-o:" in err[0] and "a file gtc did not write" in err[0]
    assert mine.read_text() == "<robot name='mine'/>"
    # a user's side file next to a new name is refused too
    (tmp_path / "new.gtc.json").write_text("{}")
    assert main(["identify", str(tmp_path / "train"), "-o", str(tmp_path / "new.urdf")]) == 2
    assert "-o (side file):" in capsys.readouterr().err and not (tmp_path / "new.urdf").exists()
    # a user's figure under --plots is refused before any work, and --plots needs --validate
    (tmp_path / "mine.png").write_bytes(b"mine")
    assert main(["identify", str(tmp_path / "train"), "-o", str(tmp_path / "p.urdf"), "--validate", str(tmp_path / "train"),
                 "--plots", str(tmp_path / "mine.png")]) == 2
    err = capsys.readouterr().err
    assert "--plots:" in err and "a file gtc did not write" in err and not (tmp_path / "p.urdf").exists()
    assert (tmp_path / "mine.png").read_bytes() == b"mine"
    assert main(["identify", str(tmp_path / "train"), "-o", str(tmp_path / "p.urdf"), "--plots", str(tmp_path / "v.png")]) == 2
    assert "--plots: expected --validate RUN_DIR too" in capsys.readouterr().err
    # gtc's own identified model is replaced, and still loads
    out = tmp_path / "identified.urdf"
    for _ in range(2):
        assert main(["identify", str(tmp_path / "train"), "-o", str(out), "--lambdas", "1"]) == 0
    capsys.readouterr()
    assert gtc.Robot.from_urdf(out).nv == 7
    # an excitation onto a user's file is refused before the optimization
    src = Path(__file__).resolve().parents[1] / "examples" / "fr3_tracking.toml"
    (tmp_path / "mine.toml").write_text("# mine\n")
    assert main(["excite", str(src), "-o", str(tmp_path / "mine.toml")]) == 2
    assert "a file gtc did not write" in capsys.readouterr().err and (tmp_path / "mine.toml").read_text() == "# mine\n"


def test_a_robot_runs_lost_ticks_are_filled_and_long_gaps_refused():
    """A tick the robot's clock skipped (a lost packet) has no row: short, rare gaps are
    interpolated before the filter; the estimate is that of the full run to the
    interpolation's error. Long or many gaps, or 'logged' derivatives, are refused."""
    import dataclasses

    from gtc.identification.identify import RunError, samples_from_result

    robot = gtc.Robot.lwr4plus("cad", armature=0.1)
    res, _ = _run(robot, seconds=1.0, seed=1)
    full = samples_from_result(res)
    keep = np.ones(res.t.size, dtype=bool)
    keep[[300, 301, 500, 777]] = False  # a gap of two ticks and two of one
    cut = dataclasses.replace(res, **{k: v[keep] for k, v in res.arrays().items()})
    gappy = samples_from_result(cut)
    assert gappy.q.shape == full.q.shape
    np.testing.assert_allclose(gappy.tau, full.tau, atol=0.05 * np.abs(full.tau).max())
    np.testing.assert_allclose(gappy.q, full.q, atol=1e-4)
    keep[100:110] = False  # ten ticks in a row
    with pytest.raises(RunError, match=r"tick\(s\) missing from t \(longest gap 10\); expected every tick, or gaps of at most 5"):
        samples_from_result(dataclasses.replace(res, **{k: v[keep] for k, v in res.arrays().items()}))
    with pytest.raises(RunError, match=r"derivatives='logged' needs every tick"):
        samples_from_result(cut, derivatives="logged")
