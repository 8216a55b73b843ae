"""Identification (gtc.identification): the stacked regressor, the derivative filter."""

import numpy as np
import pytest

import gtc
from gtc.identification import differentiate, stacked_regressor
from gtc.identification.derivatives import edge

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
