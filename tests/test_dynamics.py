"""gtc's dynamics against the `pin` Python bindings on an independently built
model, and against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import TRIALS


def rel(a, b):
    return np.linalg.norm(a - b) / max(1.0, np.linalg.norm(b))


def states(pair, rng, n=TRIALS):
    nv = pair.robot.nv
    for _ in range(n):
        yield (
            pair.robot.random_configuration(rng),
            rng.uniform(-2, 2, nv),
            rng.uniform(-2, 2, nv),
            rng.uniform(-5, 5, nv),
        )


def test_passivity_torque_equals_crba_coriolis_gravity(pair, rng):
    robot, model = pair.robot, pair.model
    data = model.createData()
    for q, qd, qd_ref, qdd_ref in states(pair, rng):
        pq = pair.pin_q(q)
        M = pin.crba(model, data, pq)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, pq, qd)
        g = pin.computeGeneralizedGravity(model, data, pq)
        expected = M @ qdd_ref + C @ qd_ref + g
        assert rel(robot.passivity_torque(q, qd, qd_ref, qdd_ref), expected) < 1e-10


def test_passivity_torque_with_qd_ref_equal_qd_is_rnea(pair, rng):
    data = pair.model.createData()
    for q, qd, _, a in states(pair, rng):
        expected = pin.rnea(pair.model, data, pair.pin_q(q), qd, a)
        assert rel(pair.robot.passivity_torque(q, qd, qd, a), expected) < 1e-12
        assert rel(pair.robot.inverse_dynamics(q, qd, a), expected) < 1e-12


def test_forward_dynamics_inverts_the_equation_of_motion(pair, rng):
    data = pair.model.createData()
    for q, qd, _, tau in states(pair, rng, 5):
        pq = pair.pin_q(q)
        M = pin.crba(pair.model, data, pq)
        M = np.triu(M) + np.triu(M, 1).T
        rhs = tau - pin.computeCoriolisMatrix(pair.model, data, pq, qd) @ qd - pin.computeGeneralizedGravity(pair.model, data, pq)
        assert rel(pair.robot.forward_dynamics(q, qd, tau), np.linalg.solve(M, rhs)) < 1e-9


def test_mass_coriolis_gravity_match_pin(pair, rng):
    data = pair.model.createData()
    for q, qd, _, _ in states(pair, rng, 5):
        pq = pair.pin_q(q)
        M = pair.robot.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        Mp = pin.crba(pair.model, data, pq)
        assert rel(M, np.triu(Mp) + np.triu(Mp, 1).T) < 1e-12
        assert np.linalg.eigvalsh(M).min() > 0
        assert rel(pair.robot.coriolis_matrix(q, qd), pin.computeCoriolisMatrix(pair.model, data, pq, qd)) < 1e-12
        assert rel(pair.robot.gravity(q), pin.computeGeneralizedGravity(pair.model, data, pq)) < 1e-12


def test_mdot_minus_2c_is_skew_symmetric(pair, rng):
    robot = pair.robot
    h = 1e-5  # central differences: error O(h^2) against a 1e-7 tolerance
    for q, qd, _, _ in states(pair, rng, 5):
        Mdot = (robot.mass_matrix(q + h * qd) - robot.mass_matrix(q - h * qd)) / (2 * h)
        N = Mdot - 2 * robot.coriolis_matrix(q, qd)
        assert np.linalg.norm(Mdot) > 1e-6  # the difference really moves
        assert np.linalg.norm(N + N.T) < 1e-7 * max(1.0, np.linalg.norm(Mdot))


@pytest.mark.parametrize("reference", ["local_world_aligned", "world", "local"])
def test_frame_jacobian_matches_pin_and_jdot_matches_finite_differences(pair, rng, reference):
    robot, model = pair.robot, pair.model
    data = model.createData()
    frame = robot.ee_frame
    ref = {
        "local_world_aligned": pin.LOCAL_WORLD_ALIGNED,
        "world": pin.WORLD,
        "local": pin.LOCAL,
    }[reference]
    h = 1e-6
    for q, qd, _, _ in states(pair, rng, 5):
        J = robot.frame_jacobian(q, frame, reference)
        Jp = pin.computeFrameJacobian(model, data, pair.pin_q(q), model.getFrameId(frame), ref)
        assert rel(J, Jp) < 1e-12
        # J_dot qd = d/dt (J(q(t)) qd) along q(t) = q + t qd
        fd = (robot.frame_jacobian(q + h * qd, frame, reference) - robot.frame_jacobian(q - h * qd, frame, reference)) @ qd / (2 * h)
        jdot_qd = robot.frame_jdot_qd(q, qd, frame, reference)
        assert np.linalg.norm(jdot_qd) > 1e-6
        assert np.linalg.norm(jdot_qd - fd) < 1e-6 * max(1.0, np.linalg.norm(fd))


def test_out_argument_is_filled_in_place():
    import gtc

    robot = gtc.Robot.lwr4plus()
    x = np.linspace(-0.5, 0.5, 7)
    out = np.empty(7)
    res = robot.passivity_torque(x, x, -x, x, out=out)
    assert res is out
    np.testing.assert_array_equal(out, robot.passivity_torque(x, x, -x, x))
    with pytest.raises(ValueError, match=r"out: expected shape \(7,\), got \(6,\)"):
        robot.passivity_torque(x, x, x, x, out=np.empty(6))
