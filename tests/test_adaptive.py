"""The adaptive GTC: its torque against the law written with an independent
regressor, the Lyapunov functions with their parameter terms on the ideal
closed-loop vector field at random states (pin's M, C, g; no integration), the
discrete steps against the continuous laws, physical consistency, options,
refusals, and the rollout's estimate log."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import TRIALS, build_pair
from test_controllers import pin_terms, random_case, random_spd

import gtc
from gtc.control import adaptive
from gtc.models import lwr4plus

ARMS = ["lwr4plus", "panda", "kinova", "ur5"]
PHYSICAL_ARMS = ["lwr4plus-cad", "panda", "kinova", "ur5"]  # the identified LWR set is not physical


def rel(a, b):
    return np.linalg.norm(a - b) / max(1.0, np.linalg.norm(b))


def pin_regressor(pair, q, qd, qd_ref, qdd_ref):
    """Y of the passivity form from Pinocchio's RNEA regressor, polarized (independent of gtc)."""
    data, z, pq = pair.model.createData(), np.zeros(pair.robot.nv), pair.pin_q(q)
    return (pin.computeJointTorqueRegressor(pair.model, data, pq, (qd + qd_ref) / 2, qdd_ref).copy()
            - pin.computeJointTorqueRegressor(pair.model, data, pq, (qd - qd_ref) / 2, z).copy()
            + pin.computeJointTorqueRegressor(pair.model, data, pq, z, z).copy())


def true_theta(pair) -> np.ndarray:
    """The plant's parameters from the pin model: bodies, then its armature."""
    bodies = [pair.model.inertias[i].toDynamicParameters() for i in range(1, pair.model.njoints)]
    return np.concatenate(bodies + [np.asarray(pair.model.armature)])


def closed_loop(pair, ctrl, x, tau_ext):
    """The rate of the estimate and dV_GTC/dt on the ideal closed loop: the plant (1)
    with pin's M, C, g, driven by the controller's torque at the current estimate."""
    M, C, g = pin_terms(pair, x["q"], x["qd"])
    rate = ctrl.parameter_rate(**x)
    tau = ctrl.torque(**x)  # the torque of the current estimate, then one step
    it = ctrl.internals
    qdd = np.linalg.solve(M, tau + tau_ext - C @ x["qd"] - g)
    s, s_dot = it["s"], qdd - it["qdd_ref"]
    V_dot = s @ M @ s_dot + 0.5 * s @ (C + C.T) @ s + it["q_err"] @ (ctrl.K * it["qd_err"])
    return V_dot, rate, it


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    return build_pair(request.param)


@pytest.fixture(scope="module", params=PHYSICAL_ARMS)
def physical_arm(request):
    return build_pair(request.param)


# the law ---------------------------------------------------------------------------


def test_torque_is_the_regressor_law_with_the_estimate(arm, rng):
    n = arm.robot.nv
    N = arm.model.njoints - 1
    for _ in range(5):
        x = random_case(arm, rng)
        K, Omega, h = rng.uniform(1, 500, n), rng.uniform(1, 40, n), rng.uniform(1, 50, n)
        ctrl = gtc.AdaptiveGTC(arm.robot, K=K, Omega=Omega, H=h, Gamma=0.01, armature=True)
        theta = true_theta(arm) * rng.uniform(0.5, 1.5, 10 * N + n) + rng.normal(0, 0.01, 10 * N + n)
        ctrl.reset(theta)
        q_err, qd_err = x["q"] - x["q_des"], x["qd"] - x["qd_des"]
        qd_ref, qdd_ref, s = x["qd_des"] - Omega * q_err, x["qdd_des"] - Omega * qd_err, qd_err + Omega * q_err
        Y = pin_regressor(arm, x["q"], x["qd"], qd_ref, qdd_ref)
        expected = Y @ theta[:10 * N] + theta[10 * N:] * qdd_ref - K * q_err - h * s
        assert rel(ctrl.torque(**x), expected) < 1e-10
        # the gradient rate against the same independent regressor
        ctrl.reset(theta)
        Ya = np.hstack([Y, np.diag(qdd_ref)])
        assert rel(ctrl.parameter_rate(**x), -0.01 * Ya.T @ s) < 1e-10


def test_identity_gradient_law_lyapunov_function_does_not_increase(arm, rng):
    # V_a = V_GTC + 1/2 theta_tilde^T Gamma^-1 theta_tilde:
    # dV_a/dt = s^T tau_ext - s^T H s - q_err^T K Omega q_err, whatever the estimate
    n = arm.robot.nv
    theta = true_theta(arm)
    for trial in range(TRIALS):
        x = random_case(arm, rng)
        Omega, K = rng.uniform(1, 40, n), rng.uniform(0, 500, n) * (trial % 3 != 0)  # every third: Slotine-Li
        full = trial % 2 == 1
        h = random_spd(rng, n, 20.0) if full else rng.uniform(1, 50, n)
        kw = dict(bodies=[2, 4], parameters=["mass", "first_moment"]) if trial % 4 == 3 else {}
        probe = gtc.AdaptiveGTC(arm.robot, K=K, Omega=Omega, H=h, Gamma=1.0, **kw)
        pa = len(probe.adapted)
        Gamma = random_spd(rng, pa, 0.05) if full else np.diag(rng.uniform(1e-3, 1e-1, pa))
        ctrl = gtc.AdaptiveGTC(arm.robot, K=K, Omega=Omega, H=h, Gamma=Gamma, allow_uncertified=True, **kw)
        theta_hat = theta.copy()
        theta_hat[ctrl.adapted] += rng.normal(0, 0.2, pa) * (np.abs(theta[ctrl.adapted]) + 0.01)
        ctrl.reset(theta_hat)
        tau_ext = rng.uniform(-10, 10, n)
        V_dot, rate, it = closed_loop(arm, ctrl, x, tau_ext)
        tilde = (theta_hat - theta)[ctrl.adapted]
        V_a_dot = V_dot + tilde @ np.linalg.solve(Gamma, rate[ctrl.adapted])
        H = h if full else np.diag(h)
        s, q_err = it["s"], it["q_err"]
        expected = s @ tau_ext - s @ H @ s - q_err @ (K * Omega * q_err)
        assert V_a_dot == pytest.approx(expected, rel=1e-8, abs=1e-8)
        # and the parameter term is really there: V_GTC alone does not satisfy it
        assert abs(V_dot - expected) > 1e-6 * max(1.0, abs(expected))
        # parameters that do not adapt have no rate
        fixed = np.setdiff1d(np.arange(theta.size), ctrl.adapted)
        assert np.all(rate[fixed] == 0.0)


def bregman(P, Q):
    """D(P || Q) = log det(Q P^-1) + tr(Q^-1 P) - dim: the log-det Bregman divergence
    (Q may be complex, for the complex-step derivative)."""
    sign, logabs = np.linalg.slogdet(Q)
    return np.log(sign) + logabs - np.linalg.slogdet(P)[1] + np.trace(np.linalg.solve(Q, P)) - P.shape[0]


def bregman_rate(P, Q, dQ):
    """d/dt D(P || Q(t)) along dQ = dQ/dt by the complex step, Im D(P || Q + i h dQ) / h:
    no subtraction, so exact to rounding even for the ill-conditioned Q of light links."""
    h = 1e-30 * np.linalg.norm(Q) / max(np.linalg.norm(dQ), 1e-300)
    return np.imag(bregman(P, Q + 1j * h * dQ)) / h


def physical_perturbation(P, rng, size=0.3):
    """A random positive definite P_hat near P: A P A^T with A near the identity."""
    A = np.eye(P.shape[0]) + size * rng.normal(size=P.shape) / P.shape[0]
    return A @ P @ A.T


def test_identity_natural_law_bregman_lyapunov_function_does_not_increase(physical_arm, rng):
    # V_b = V_GTC + sum_b gamma_b D(P_b || P_hat_b) (Lee, Kwon, Park):
    # dV_b/dt = s^T tau_ext - s^T H s - q_err^T K Omega q_err; dD/dt by the complex step
    # of D along the estimate's rate (pin converts the rate into dP)
    pair = physical_arm
    n, N = pair.robot.nv, pair.model.njoints - 1
    theta = true_theta(pair)
    P_true = [pair.model.inertias[b + 1].toPseudoInertia().toMatrix() for b in range(N)]
    for _ in range(TRIALS):
        x = random_case(pair, rng)
        Omega, K, h = rng.uniform(1, 40, n), rng.uniform(1, 500, n), rng.uniform(1, 50, n)
        gamma = rng.uniform(0.1, 10, N)
        P_hat = [physical_perturbation(P, rng) for P in P_true]
        theta_hat = theta.copy()
        for b in range(N):
            theta_hat[10 * b:10 * b + 10] = pin.PseudoInertia.FromMatrix(P_hat[b]).toDynamicParameters()
        ctrl = gtc.AdaptiveGTC(pair.robot, K=K, Omega=Omega, H=h, law="natural", gamma=gamma, theta0=theta_hat)
        tau_ext = rng.uniform(-10, 10, n)
        V_dot, rate, it = closed_loop(pair, ctrl, x, tau_ext)
        D_dot = 0.0
        for b in range(N):
            dP = pin.PseudoInertia.FromDynamicParameters(rate[10 * b:10 * b + 10]).toMatrix()
            D_dot += gamma[b] * bregman_rate(P_true[b], P_hat[b], dP)
            assert bregman(P_true[b], P_hat[b]) > 0  # a divergence: positive away from P
        s, q_err = it["s"], it["q_err"]
        expected = s @ tau_ext - s @ (h * s) - q_err @ (K * Omega * q_err)
        scale = max(1.0, abs(expected), abs(V_dot))
        assert V_dot + D_dot == pytest.approx(expected, abs=1e-9 * scale)
        assert abs(V_dot - expected) > 1e-4 * scale


def test_identity_natural_law_with_scalar_columns():
    # armature adapts as a 1x1 pseudo-inertia: gamma D(a || a_hat), D = log(a_hat / a) + a / a_hat - 1
    rng = np.random.default_rng(7)
    a = np.array([0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
    robot = gtc.Robot.lwr4plus("cad", armature=a)
    model = pin.buildModelFromXML(lwr4plus.urdf("cad"))
    model.armature = a
    from conftest import Pair

    pair = Pair(robot, model)
    theta = true_theta(pair)
    n = 7
    for _ in range(5):
        x = random_case(pair, rng)
        theta_hat = theta.copy()
        theta_hat[60:70] = pin.PseudoInertia.FromMatrix(
            physical_perturbation(model.inertias[7].toPseudoInertia().toMatrix(), rng)).toDynamicParameters()
        theta_hat[70:] = a * rng.uniform(0.3, 3, n)
        gamma = np.concatenate([[2.0], rng.uniform(0.01, 1, n)])  # the body, then each armature entry
        ctrl = gtc.AdaptiveGTC(robot, K=100.0, Omega=20.0, H=10.0, law="natural", gamma=gamma, bodies=["lwr_link_7"],
                               armature=True, theta0=theta_hat)
        V_dot, rate, it = closed_loop(pair, ctrl, x, np.zeros(n))
        dP = pin.PseudoInertia.FromDynamicParameters(rate[60:70]).toMatrix()
        P, Ph = model.inertias[7].toPseudoInertia().toMatrix(), pin.PseudoInertia.FromDynamicParameters(theta_hat[60:70]).toMatrix()
        D_dot = gamma[0] * bregman_rate(P, Ph, dP)
        # the scalar divergence's derivative, written out: (1/a_hat - a/a_hat^2) d/dt a_hat
        D_dot += np.sum(gamma[1:] * (1 / theta_hat[70:] - a / theta_hat[70:] ** 2) * rate[70:])
        s, q_err = it["s"], it["q_err"]
        expected = -10.0 * s @ s - 100.0 * 20.0 * q_err @ q_err
        assert V_dot + D_dot == pytest.approx(expected, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("law", ["gradient", "natural"])
def test_one_step_follows_the_continuous_law(law, rng):
    # (theta(t + dt) - theta(t)) / dt -> d/dt theta as dt -> 0: the Euler step and the exponential map
    pair = build_pair("panda")
    n = 7
    x = random_case(pair, rng)
    gain = dict(Gamma=0.05) if law == "gradient" else dict(gamma=0.5)
    start = pair.robot.inertial_parameters(armature=True)
    for b in range(7):  # another physical estimate
        P = pin.PseudoInertia.FromDynamicParameters(start[10 * b:10 * b + 10]).toMatrix()
        start[10 * b:10 * b + 10] = pin.PseudoInertia.FromMatrix(physical_perturbation(P, rng, 0.2)).toDynamicParameters()
    errors, roundings = [], []
    for dt, sigma in ((1e-4, 0.3), (1e-6, 0.3), (1e-4, 0.0)):
        ctrl = gtc.AdaptiveGTC(pair.robot, K=50.0, Omega=20.0, H=10.0, law=law, dt=dt, sigma=sigma, **gain)
        ctrl.reset(start)
        before, rate = ctrl.parameters, ctrl.parameter_rate(**x)
        ctrl.torque(**x)
        assert np.linalg.norm(rate) > 1e-3
        rounding = 1e-14 * np.linalg.norm(before) / (dt * np.linalg.norm(rate))
        errors.append(rel((ctrl.parameters - before) / dt, rate) / max(1.0, 1 / np.linalg.norm(rate)))
        roundings.append(rounding)
        if law == "gradient" and sigma == 0.0:
            assert errors[-1] < rounding  # explicit Euler: exact
    # the exponential map, and the leak's exact flow, agree to first order: the error falls with dt
    assert errors[1] < max(errors[0] / 50, roundings[1]), errors


def test_leakage_and_dead_zone_rates():
    # sigma: -Gamma Y^T s - sigma (theta_hat - theta0); within the dead zone only the leakage
    pair = build_pair("ur5")
    rng = np.random.default_rng(3)
    x = random_case(pair, rng)
    theta0 = true_theta(pair)
    ctrl = gtc.AdaptiveGTC(pair.robot, K=50.0, Omega=20.0, H=10.0, Gamma=0.02, sigma=0.5)
    shifted = theta0 + rng.normal(0, 0.01, theta0.size) * (np.arange(theta0.size) < 60)
    ctrl.reset(shifted)
    q_err, qd_err = x["q"] - x["q_des"], x["qd"] - x["qd_des"]
    qd_ref, qdd_ref, s = x["qd_des"] - 20 * q_err, x["qdd_des"] - 20 * qd_err, qd_err + 20 * q_err
    Y = pin_regressor(pair, x["q"], x["qd"], qd_ref, qdd_ref)
    expected = -0.02 * Y.T @ s - 0.5 * (shifted[:60] - theta0[:60])
    assert rel(ctrl.parameter_rate(**x)[:60], expected) < 1e-10
    dz = gtc.AdaptiveGTC(pair.robot, K=50.0, Omega=20.0, H=10.0, Gamma=0.02, sigma=0.5, dead_zone=1.01 * np.linalg.norm(s))
    dz.reset(shifted)
    assert rel(dz.parameter_rate(**x)[:60], -0.5 * (shifted[:60] - theta0[:60])) < 1e-12
    dz2 = gtc.AdaptiveGTC(pair.robot, K=50.0, Omega=20.0, H=10.0, Gamma=0.02, sigma=0.5, dead_zone=0.99 * np.linalg.norm(s))
    dz2.reset(shifted)
    assert rel(dz2.parameter_rate(**x)[:60], expected) < 1e-10


def test_bounds_project_the_gradient_step():
    pair = build_pair("panda")
    x = random_case(pair, np.random.default_rng(4))
    theta0 = pair.robot.inertial_parameters()
    lo, hi = theta0[60:70] - 1e-6, theta0[60:70] + 1e-6
    ctrl = gtc.AdaptiveGTC(pair.robot, K=50.0, Omega=20.0, H=10.0, Gamma=100.0, bodies=["panda_link7"], lower=lo, upper=hi)
    rate = ctrl.parameter_rate(**x)[60:70]
    ctrl.torque(**x)
    step = ctrl.parameters[60:70]
    assert np.all((step >= lo) & (step <= hi))
    # the clipped entries sit on the bound the unclipped step crossed
    free = theta0[60:70] + 1e-3 * rate
    assert np.array_equal(step, np.clip(free, lo, hi))
    assert np.any(step != free)


def test_which_parameters_adapt():
    robot = gtc.Robot.lwr4plus()
    c = gtc.AdaptiveGTC(robot, K=1.0, Omega=1.0, H=1.0, Gamma=1.0, bodies=["lwr_link_7"], parameters=["mass", "first_moment"])
    assert c.adapted == [60, 61, 62, 63]
    c = gtc.AdaptiveGTC(robot, K=1.0, Omega=1.0, H=1.0, Gamma=1.0, bodies=[0], armature=True, friction=(0.5, 0.2))
    assert c.adapted == list(range(10)) + list(range(70, 91))
    assert len(c.parameters) == 91
    assert c.parameter_names[60] == "lwr_link_7.m" and c.parameter_names[70] == "armature[a1]"
    assert c.parameter_names[84] == "coulomb[a1]" and np.all(c.parameters[84:] == 0.2)
    # a link merged into a body names that body: the panda's hand is part of link 7's body
    p = gtc.AdaptiveGTC(gtc.Robot.example("panda"), K=1.0, Omega=1.0, H=1.0, Gamma=1.0, bodies=["panda_hand"])
    assert p.adapted == list(range(60, 70))


# physical consistency ----------------------------------------------------------


def test_natural_law_stays_in_the_cone_for_any_step(rng):
    # huge gains at random states: the exponential map never leaves the positive definite cone
    pair = build_pair("kinova")
    ctrl = gtc.AdaptiveGTC(pair.robot, K=50.0, Omega=20.0, H=10.0, law="natural", gamma=1e-3)
    grad = gtc.AdaptiveGTC(pair.robot, K=50.0, Omega=20.0, H=10.0, Gamma=1e3)
    worst_grad = np.inf
    for _ in range(200):
        x = random_case(pair, rng)
        ctrl.torque(**x)
        grad.torque(**x)
        assert np.all(adaptive.min_eigenvalues(ctrl.parameters[:60]) > 0)
        worst_grad = min(worst_grad, adaptive.min_eigenvalues(grad.parameters[:60]).min())
    assert worst_grad < 0  # the gradient law under the same forcing leaves it
    assert ctrl.frozen_steps < 200 * 6  # most steps were taken


def payload_run(law, gain, duration=1.5):
    """The LWR on Exp. 1's trajectory with a 2.5 kg unknown payload at the flange,
    link 7's estimate starting from a rough guess (the model's link 7 ten times
    heavier, 1.09 kg, same centre of mass and shape), measurement noise."""
    from gtc.paper.experiments import paper_setup

    setup = paper_setup(quick=True)
    robot = gtc.Robot.lwr4plus("cad", armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
    theta0 = robot.inertial_parameters()
    theta0[60:70] *= 10.0  # P scaled: still physical
    H = setup.H_tracking
    ctrl = gtc.AdaptiveGTC(robot, K=10 * H, Omega=30.0, H=H, law=law, bodies=["lwr_link_7"], theta0=theta0, **gain)
    plant = gtc.PlantSpec(payload=gtc.Payload(2.5, com=(0.0, 0.0, 0.06)), measurement=gtc.Measurement(q_noise_std=2e-4),
                          torque_limits=True)
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=setup.trajectory, duration=duration, plant=plant, seed=2)
    return gtc.simulate(sc, raise_on_failure=False), ctrl


def test_natural_law_estimates_stay_physical_where_the_gradient_laws_do_not():
    grad, _ = payload_run("gradient", dict(Gamma=2.0))
    nat, ctrl = payload_run("natural", dict(gamma=0.2))
    assert grad.success and nat.success
    for r in (grad, nat):
        assert r.pi_hat.shape == (r.t.size, 77)
    lmin_grad = adaptive.min_eigenvalues(grad.pi_hat[:, 60:70])[:, 0]
    lmin_nat = adaptive.min_eigenvalues(nat.pi_hat[:, 60:70])[:, 0]
    assert np.all(lmin_nat > 0)  # at every tick
    assert np.mean(lmin_grad <= 0) > 0.5  # the gradient law's link-7 estimate leaves the cone
    # both learn the payload: the link-7 mass estimate moves from 1.09 toward 0.109 + 2.5 kg
    assert nat.pi_hat[-1, 60] > 2.0 and grad.pi_hat[-1, 60] > 2.0
    assert ctrl.parameter_names[60] == "lwr_link_7.m"


# simulation ----------------------------------------------------------------------


def test_rollout_logs_the_estimate_and_is_repeatable(tmp_path):
    robot = gtc.Robot.lwr4plus("cad", armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
    H = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
    ctrl = gtc.AdaptiveSlotineLi(robot, Omega=30.0, H=H, Gamma=1e-2, bodies=["lwr_link_7"])
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold([0, 0.6, 0, -1.2, 0, 0.8, 0]), duration=0.3,
                      plant=gtc.PlantSpec(payload=gtc.Payload(1.0)))
    r1 = gtc.simulate(sc)
    r2 = gtc.simulate(sc)  # starts again from the initial estimate
    assert np.array_equal(r1.pi_hat, r2.pi_hat) and np.array_equal(r1.q, r2.q)
    assert np.array_equal(r1.pi_hat[0], ctrl.initial_parameters)
    assert r1.pi_hat[-1, 60] > r1.pi_hat[0, 60]  # the unmodelled load raises the mass estimate
    # row k is the estimate used at tick k: the last row is one step before the controller's state
    assert not np.array_equal(r1.pi_hat[-1], ctrl.parameters)
    assert np.all(np.isfinite(r1.s)) and np.all(np.isnan(r1.V))
    r1.save(tmp_path / "run")
    saved = np.load(tmp_path / "run" / "results.npz")
    assert np.array_equal(saved["pi_hat"], r1.pi_hat)
    header = (tmp_path / "run" / "results.csv").read_text().splitlines()[0].split(",")
    assert "pi_hat[lwr_link_7.m]" in header and "pi_hat[armature[a6]]" in header
    assert "pi_hat[lwr_link_7.m]" in r1.to_pandas().columns
    # the Python loop (MuJoCo plant's path) logs the same estimate for the same run
    from gtc.simulation.scenario import _plant_core, _python_rollout

    q_des, qd_des, qdd_des = (np.ascontiguousarray(a) for a in sc.trajectory.sample(r1.t))
    plant = _plant_core(sc, sc.plant.plant_robot(robot), q_des[0])
    plant.reset(q_des[0], qd_des[0])
    ctrl.reset()
    log = _python_rollout(sc, plant, None, q_des, qd_des, qdd_des, np.zeros_like(q_des))
    assert np.allclose(log["pi_hat"], r1.pi_hat, rtol=0, atol=1e-12)


def test_scenario_dt_must_match_the_controller():
    robot = gtc.Robot.lwr4plus()
    ctrl = gtc.AdaptiveGTC(robot, K=10.0, Omega=30.0, H=5.0, Gamma=1e-3, dt=2e-3)
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold(np.zeros(7)), duration=0.01)
    with pytest.raises(ValueError, match=r"controller.dt: expected the scenario's dt = 0.001 s"):
        gtc.simulate(sc)


# refusals ------------------------------------------------------------------------


def test_refusals_name_the_parameter():
    robot = gtc.Robot.lwr4plus()
    g = dict(K=10.0, Omega=30.0, H=5.0)
    with pytest.raises(ValueError, match=r"Gamma: expected a positive definite matrix, got the smallest eigenvalue -1"):
        gtc.AdaptiveGTC(robot, **g, Gamma=-1.0)
    G = np.eye(70)
    G[0, 1] = 0.5
    with pytest.raises(ValueError, match=r"Gamma: expected a symmetric matrix"):
        gtc.AdaptiveGTC(robot, **g, Gamma=G)
    with pytest.raises(ValueError, match=r"Gamma: expected a scalar, shape \(70,\) or \(70, 70\) \(p_a = 70 adapted parameters\), got \(3,\)"):
        gtc.AdaptiveGTC(robot, **g, Gamma=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"Gamma: expected shape \(10, 10\) \(one row per adapted parameter\), got \(70, 70\)"):
        gtc.AdaptiveGTC(robot, **g, Gamma=np.eye(70), bodies=["lwr_link_7"])
    with pytest.raises(ValueError, match=r"Gamma: required for the gradient law"):
        gtc.AdaptiveGTC(robot, **g)
    with pytest.raises(ValueError, match=r"gamma: the gradient law takes Gamma"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, gamma=1.0)
    with pytest.raises(ValueError, match=r"theta0: body 0 \('lwr_link_1'\) \(theta0\[0:10\]\) is not physically consistent: "
                                         r"its pseudo-inertia has the eigenvalue -0.0167"):
        gtc.AdaptiveGTC(robot, **g, law="natural", gamma=1.0)  # the identified set is not physical
    fixed = adaptive.nearest_physical(robot.inertial_parameters())
    with pytest.raises(ValueError, match=r"gamma\[1\]: expected a finite value > 0, got 0"):
        gtc.AdaptiveGTC(robot, **g, law="natural", gamma=[1.0, 0.0, 1, 1, 1, 1, 1], theta0=fixed)
    with pytest.raises(ValueError, match=r"gamma: expected a scalar or shape \(7,\) \(one per adapted body, then per adapted scalar column\), got \(2,\)"):
        gtc.AdaptiveGTC(robot, **g, law="natural", gamma=[1.0, 2.0], theta0=fixed)
    with pytest.raises(ValueError, match=r"theta0\[70\]: expected > 0 for the natural law"):
        gtc.AdaptiveGTC(robot, **g, law="natural", gamma=1.0, theta0=fixed, armature=True)  # zero armature
    with pytest.raises(ValueError, match=r"parameters: the natural law adapts whole bodies"):
        gtc.AdaptiveGTC(robot, **g, law="natural", gamma=1.0, theta0=fixed, parameters=["mass"])
    with pytest.raises(ValueError, match=r"bodies: no body named 'lwr_link_9'; expected one of 'lwr_link_1', "):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, bodies=["lwr_link_9"])
    with pytest.raises(ValueError, match=r"bodies: expected body indices in \[0, 7\), got 7"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, bodies=[7])
    with pytest.raises(ValueError, match=r"parameters: expected names among 'mass', 'first_moment', 'inertia', got 'com'"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, parameters=["com"])
    with pytest.raises(ValueError, match=r"theta0: expected shape \(70,\) \(the bodies\) or \(77,\) \(bodies, armature\), got \(5,\)"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, theta0=np.ones(5))
    with pytest.raises(ValueError, match=r"theta0\[3\]: expected a finite value, got nan"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, theta0=np.where(np.arange(70) == 3, np.nan, 1.0))
    with pytest.raises(ValueError, match=r"lower: bounds need a diagonal Gamma"):
        gtc.AdaptiveGTC(robot, **g, Gamma=G + G.T, lower=-10.0)
    with pytest.raises(ValueError, match=r"theta0\[0\]: expected inside the bounds \[0, 1\], got 4.19"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, lower=0.0, upper=1.0)
    with pytest.raises(ValueError, match=r"upper: expected a scalar or shape \(70,\) \(one per adapted parameter\), got \(3,\)"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, upper=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"lower: bounds are for the gradient law"):
        gtc.AdaptiveGTC(robot, **g, law="natural", gamma=1.0, theta0=fixed, lower=0.0)
    with pytest.raises(ValueError, match=r"H: expected a scalar, \(nv,\) or \(nv, nv\), got InertiaScaled"):
        gtc.AdaptiveGTC(robot, K=10.0, Omega=30.0, H=gtc.InertiaScaled(10.0), Gamma=1.0)
    with pytest.raises(ValueError, match=r"gamma = K / \(H Omega\)\[0\]: expected > -1"):
        gtc.AdaptiveGTC(robot, K=-150.0, Omega=30.0, H=5.0, Gamma=1.0)
    with pytest.raises(ValueError, match=r"law: expected one of 'gradient', 'natural', got 'newton'"):
        gtc.AdaptiveGTC(robot, **g, law="newton", Gamma=1.0)
    for name, kw in (("dt", dict(dt=0.0)), ("dead_zone", dict(dead_zone=-1.0)), ("sigma", dict(sigma=np.inf))):
        with pytest.raises(ValueError, match=rf"{name}: expected a finite value"):
            gtc.AdaptiveGTC(robot, **g, Gamma=1.0, **kw)
    with pytest.raises(ValueError, match=r"friction: expected a gtc.Friction or \(viscous, coulomb\), got 3"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1.0, friction=3)
    with pytest.raises(ValueError, match=r"K: Slotine-Li has K = 0"):
        gtc.AdaptiveSlotineLi(robot, Omega=30.0, H=5.0, K=1.0, Gamma=1.0)
    with pytest.raises(ValueError, match=r"robot: expected a gtc.Robot, got str"):
        gtc.AdaptiveGTC("lwr", **g, Gamma=1.0)
    ctrl = gtc.AdaptiveGTC(robot, **g, Gamma=1.0)
    z = np.zeros(7)
    with pytest.raises(ValueError, match=r"q_des: expected shape \(7,\), got \(6,\)"):
        ctrl.torque(z, z, np.zeros(6), z, z)
    with pytest.raises(ValueError, match=r"qd\[1\]: expected a finite value, got nan"):
        ctrl.parameter_rate(z, np.where(np.arange(7) == 1, np.nan, 0.0), z, z, z)
    with pytest.raises(ValueError, match=r"theta: expected shape \(77,\), got \(70,\)"):
        ctrl.reset(np.zeros(70))
    nat = gtc.AdaptiveGTC(robot, **g, law="natural", gamma=1.0, theta0=fixed)
    with pytest.raises(ValueError, match=r"theta: expected a positive definite pseudo-inertia for every body"):
        nat.reset(np.concatenate([robot.inertial_parameters(), np.zeros(7)]))
    with pytest.raises(ValueError, match=r"sigmaa: not an argument of AdaptiveGTC"):
        ctrl.replaced(sigmaa=1.0)


# scenario files and sweeps -----------------------------------------------------------

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def test_scenario_file_builds_the_adaptive_controller():
    from gtc.simulation.scenario_file import load_scenario

    sc = load_scenario(ROOT / "examples" / "lwr_payload_adaptive.toml", duration=0.3)
    ctrl = sc.controller
    assert isinstance(ctrl, gtc.AdaptiveGTC) and ctrl.law == "natural" and ctrl.adapted == list(range(60, 70))
    assert ctrl.dt == sc.dt and np.array_equal(ctrl.K, 10 * np.array([50, 50, 50, 20, 10, 5, 5.0]))
    # the start is the identified model's link 7 made physical: its mass and centre of mass kept
    theta = sc.robot.inertial_parameters()
    assert np.array_equal(ctrl.initial_parameters[60:64], theta[60:64])
    assert adaptive.min_eigenvalues(theta[60:70])[0] < 0 < adaptive.min_eigenvalues(ctrl.initial_parameters[60:70])[0]
    r = gtc.simulate(sc)
    assert r.pi_hat.shape == (300, 77) and r.pi_hat[-1, 60] > r.pi_hat[0, 60]


@pytest.mark.parametrize("edit, message", [
    (("law = \"natural\"", "law = \"newton\""), r"controller.law: expected one of 'gradient', 'natural', got 'newton'"),
    (("gamma = 0.5", "gamma = 0.5\nrate = 1.0"), r"controller.rate: unknown key in controller"),
    (("bodies = [\"lwr_link_7\"]", "bodies = [\"flange\"]"), r"bodies: no body named 'flange'"),
    (("bodies = [\"lwr_link_7\"]", "bodies = \"lwr_link_7\""), r"controller.bodies: expected a list of names"),
    (("nearest_physical = 1e-4\n", ""), r"theta0: body 6 \('lwr_link_7'\) \(theta0\[60:70\]\) is not physically consistent"),
])
def test_scenario_file_refusals_name_the_key(tmp_path, edit, message):
    from gtc.simulation.scenario_file import ScenarioFileError, load_scenario

    text = (ROOT / "examples" / "lwr_payload_adaptive.toml").read_text()
    assert edit[0] in text
    f = tmp_path / "s.toml"
    f.write_text(text.replace(edit[0], edit[1]))
    with pytest.raises(ScenarioFileError, match=message):
        load_scenario(f)


def test_sweep_scales_the_adaptation_rate(tmp_path):
    from gtc.analysis.sweep import load_sweep, run_sweep, scenario_for

    (tmp_path / "base.toml").write_text((ROOT / "examples" / "lwr_payload_adaptive.toml").read_text())
    f = tmp_path / "s.toml"
    f.write_text('base = "base.toml"\nduration = 0.3\n[grid]\nadaptation_scale = [0.5, 2.0]\nk = [0.0, 20.0]\n')
    spec = load_sweep(f)
    by_point = {(p["adaptation_scale"], p["k"]): scenario_for(spec, p).controller for p in spec.points}
    assert by_point[(2.0, 20.0)].gamma[0] == pytest.approx(0.5 / 2.0)
    assert np.array_equal(by_point[(0.5, 0.0)].K, np.zeros(7))
    assert np.array_equal(by_point[(0.5, 20.0)].K, 20.0 * np.array([50, 50, 50, 20, 10, 5, 5.0]))
    out = run_sweep(spec, tmp_path / "out", serial=True, progress=False)
    rows = sorted(out["rows"], key=lambda r: (r["adaptation_scale"], r["k"]))
    assert len(rows) == 4 and not any(r["error"] or r["diverged"] for r in rows)
    assert len({r["rms_q_err"] for r in rows}) == 4  # each point is its own run
    # a gradient base scales Gamma
    g = (tmp_path / "base.toml").read_text().replace('law = "natural"\ngamma = 0.5', 'law = "gradient"\nGamma = 0.5')
    (tmp_path / "base.toml").write_text(g)
    spec = load_sweep(f)
    assert 'Gamma = 0.5' in g and scenario_for(spec, spec.points[-1]).controller.Gamma[0, 0] == pytest.approx(0.5 * 2.0)
    # and a base that does not adapt refuses the key
    (tmp_path / "base.toml").write_text((ROOT / "examples" / "lwr_tracking.toml").read_text())
    with pytest.raises(ValueError, match="adaptation_scale needs an adaptive_gtc or adaptive_slotine_li base controller"):
        scenario_for(load_sweep(f), {"adaptation_scale": 2.0})


def test_adaptive_study_example_runs(tmp_path):
    # examples/adaptive_study.py --quick: adaptation removes most of the zero-stiffness sag, the
    # natural law's estimates stay physical where the gradient law's (from the same start) do not
    import json
    import runpy

    study = runpy.run_path(str(ROOT / "examples" / "adaptive_study.py"))
    assert study["main"](["--quick", "--json", str(tmp_path / "study.json")]) == 0
    data = json.loads((tmp_path / "study.json").read_text())
    sag = {r["controller"]: r for r in data["sag"]}
    base = sag.pop("GTC (no adaptation)")
    assert base["final_q_err"] > 0.1
    for name, r in sag.items():
        assert r["success"] and r["final_q_err"] < 0.2 * base["final_q_err"], name
        assert (r["nonphysical_ticks"] == 0) == ("natural" in name), name
    rows = data["payload"]["rows"]
    assert data["payload"]["true_mass"] == pytest.approx(2.5 + 0.109, abs=1e-3)
    for r in rows[1:]:
        assert r["mass_estimate"] > 0.5 and (r["nonphysical_ticks"] == 0) == ("natural" in r["controller"])


def test_a_diverged_estimate_is_an_error_not_a_zero_torque():
    # the gradient law with an absurd gain on a fast state: the estimate overflows
    robot = gtc.Robot.example("ur5")
    ctrl = gtc.AdaptiveGTC(robot, K=50.0, Omega=20.0, H=10.0, Gamma=1e308)
    x = dict(q=np.full(6, 0.3), qd=np.full(6, 3.0), q_des=np.zeros(6), qd_des=np.zeros(6), qdd_des=np.zeros(6))
    with pytest.raises(RuntimeError, match=r"torque: the adaptive estimate diverged: theta_hat\[\d+\] \(\w+\.\w+\) = (inf|-inf|nan)"):
        for _ in range(10):
            ctrl.torque(**x)
    bad = np.flatnonzero(~np.isfinite(ctrl.parameters))
    assert bad.size  # the message names the first parameter that is not finite
    with pytest.raises(RuntimeError, match=rf"parameter_rate: the adaptive estimate diverged: theta_hat\[{bad[0]}\] "
                                           rf"\({ctrl.parameter_names[bad[0]]}\)"):
        ctrl.parameter_rate(**x)
    ctrl.reset()
    assert np.all(np.isfinite(ctrl.torque(**x)))


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
def test_a_diverged_estimate_in_a_rollout_names_the_parameter_and_the_tick(engine):
    # the C++ rollout sees a non-finite estimate as a non-finite input of Y theta_hat; the
    # result says the estimate diverged, which parameter, at which tick (not "non-finite input");
    # the Python loop (MuJoCo plant) stops the run the same way instead of raising
    robot = gtc.Robot.lwr4plus("cad")
    ctrl = gtc.AdaptiveGTC(robot, K=50.0, Omega=20.0, H=10.0, Gamma=1e308)
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold(np.zeros(7)), q0=np.full(7, 0.3),
                      qd0=np.full(7, 3.0), duration=0.1, dt=1e-3, max_error=1e300, name="diverges",
                      plant=gtc.PlantSpec(engine=engine))
    r = gtc.simulate(sc, raise_on_failure=False, check_gains=False)
    assert not r.success and "non-finite input" not in r.message
    row = np.flatnonzero(~np.isfinite(r.pi_hat).all(axis=1))[0]  # the first logged tick with a non-finite estimate
    i = np.flatnonzero(~np.isfinite(r.pi_hat[row]))[0]
    assert f"controller error at t = {r.t[row]:.4f} s: the adaptive estimate diverged: pi_hat[{i}] " \
           f"({r.parameter_names[i]}) = " in r.message and f"at tick {row}" in r.message
    with pytest.raises(gtc.SimulationError, match=r"the adaptive estimate diverged"):
        gtc.simulate(sc, check_gains=False)


# issue 22: adaptation that silently does not adapt, or runs away ---------------------


def _toml(tmp_path, edits):
    """The payload example with (old, new) text edits, as a file."""
    text = (ROOT / "examples" / "lwr_payload_adaptive.toml").read_text()
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    f = tmp_path / "s.toml"
    f.write_text(text)
    return f


def test_bodies_empty_adapts_no_body_and_nothing_to_adapt_is_refused(tmp_path):
    from gtc.simulation.scenario_file import ScenarioFileError, load_scenario

    robot = gtc.Robot.lwr4plus()
    g = dict(K=10.0, Omega=30.0, H=5.0)
    fixed = adaptive.nearest_physical(robot.inertial_parameters())
    # nothing would adapt: refused naming bodies (not all bodies, and not Gamma)
    for law in (dict(Gamma=1e-3), dict(law="natural", gamma=1.0, theta0=fixed)):
        with pytest.raises(ValueError, match=r"^bodies: \[\] adapts no body parameter, and with armature=False and no "
                                             r"friction nothing would adapt"):
            gtc.AdaptiveGTC(robot, **g, bodies=[], **law)
    with pytest.raises(ValueError, match=r"^parameters: \[\] adapts no body parameter"):
        gtc.AdaptiveGTC(robot, **g, Gamma=1e-3, parameters=[])
    # no body, but the armature or the friction columns: exactly those adapt
    arm = gtc.AdaptiveGTC(robot, **g, Gamma=1e-3, bodies=[], armature=True)
    assert arm.adapted == list(range(70, 77)) and arm.Gamma.shape == (7, 7)
    fr = gtc.AdaptiveGTC(robot, **g, Gamma=1e-3, bodies=[], friction=(0.5, 0.2))
    assert fr.adapted == list(range(77, 91))
    # the core refuses an empty set too (it used to mean "every body")
    with pytest.raises(ValueError, match=r"adapted: empty, nothing would adapt"):
        gtc._core.AdaptiveController(robot._core, np.full(7, 10.0), np.full(7, 30.0), 0, np.full(7, 5.0), np.zeros((0, 0)),
                                     0, 1e-3, False, 0.01, [], np.zeros((0, 0)), np.zeros(0), np.zeros(0), np.zeros(0),
                                     0.0, 0.0, np.zeros(0), False)
    # and the same in a scenario file
    f = _toml(tmp_path, [('bodies = ["lwr_link_7"]\nnearest_physical = 1e-4\n', "bodies = []\n")])
    with pytest.raises(ScenarioFileError, match=r"bodies: \[\] adapts no body parameter"):
        load_scenario(f)


def test_bad_bodies_gamma_and_flags_name_the_parameter():
    robot = gtc.Robot.lwr4plus()
    g = dict(K=10.0, Omega=30.0, H=5.0)
    cases = [
        (dict(Gamma=1.0, bodies=1.5), r"^bodies: expected a list of link names or body indices, got 1.5"),
        (dict(Gamma=1.0, bodies=[0, 1.5]), r"^bodies\[1\]: expected one of link names or body indices, got 1.5"),
        (dict(Gamma=1.0, bodies=[True]), r"^bodies\[0\]: expected one of link names or body indices, got True"),
        (dict(Gamma=np.ones((2, 2, 2))), r"^Gamma: expected a scalar, shape \(70,\) or \(70, 70\) \(p_a = 70 adapted "
                                         r"parameters\), got 3 dimensions, shape \(2, 2, 2\)"),
        (dict(Gamma="fast"), r"^Gamma: expected a scalar, \(p_a,\) or \(p_a, p_a\) of numbers, got 'fast'"),
        (dict(law="natural", gamma="fast"), r"^gamma: expected a scalar or one gain per adapted block, got 'fast'"),
        (dict(Gamma=1.0, lower="x"), r"^lower: expected a scalar or \(70,\) numbers, got 'x'"),
        (dict(Gamma=1.0, dt="fast"), r"^dt: expected a real number, got 'fast'"),
        (dict(Gamma=1.0, sigma=None), r"^sigma: expected a real number, got None"),
        (dict(Gamma=1.0, armature="no"), r"^armature: expected True or False, got 'no'"),
        (dict(Gamma=1.0, theta0="x"), r"^theta0: expected \(70,\) or \(77,\) numbers, got 'x'"),
        (dict(Gamma=1.0, law=["gradient"]), r"^law: expected one of 'gradient', 'natural', got \['gradient'\]"),
        (dict(Gamma=1.0, parameters=3), r"^parameters: expected names among 'mass', 'first_moment', 'inertia', got 3"),
    ]
    for kw, message in cases:
        with pytest.raises(ValueError, match=message):
            gtc.AdaptiveGTC(robot, **g, **kw)


def _frozen_scenario(gamma, robot=None, duration=0.03):
    """The payload example's natural law on link 7 (a copy of the robot runs the Python loop)."""
    model = gtc.Robot.lwr4plus()
    start = adaptive.nearest_physical(model.inertial_parameters(), 1e-4, bodies=[6])
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    ctrl = gtc.AdaptiveGTC(model, K=10 * H, Omega=30.0, H=H, law="natural", gamma=gamma, bodies=["lwr_link_7"],
                           theta0=start)
    traj = gtc.SumOfCosines([0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0], [0.3 * np.ones(7)], [1.0], duration=1.0)
    arm = gtc.Robot.lwr4plus(armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])  # as the example's plant
    return gtc.Scenario(robot=robot or model, controller=ctrl, trajectory=traj, duration=duration,
                        plant=gtc.PlantSpec(robot=arm, payload=gtc.Payload(2.5)), name="frozen")


def test_frozen_natural_steps_reach_the_result_and_warn(tmp_path):
    from gtc.simulation.scenario import AdaptationWarning

    # a gain 1/gamma far too large for dt: the exponential map's steps all leave the cone
    for robot in (None, gtc.Robot.lwr4plus()):  # the C++ rollout and the Python loop
        sc = _frozen_scenario(1e-6, robot)
        with pytest.warns(AdaptationWarning, match=r"frozen: 29 of the natural law's 30 steps were not taken "
                                                   r"\(frozen_steps.*the law does not adapt.*raise gamma"):
            r = gtc.simulate(sc)
        # every step but the first (s = 0 at the start: a step of nothing, the estimate exactly kept)
        assert r.success and r.adaptation_steps == (30, 29)
        assert (r.metrics["adaptation_steps"], r.metrics["frozen_steps"], r.metrics["adapting"]) == (30, 29, False)
        assert np.array_equal(r.pi_hat[-1], r.pi_hat[0])
    # the result folder keeps the counts
    r.save(tmp_path / "run")
    back = gtc.Result.load(tmp_path / "run")
    assert back.adaptation_steps == (30, 29) and back.metrics["adapting"] is False
    # the case: the example with gamma = 1e-6 and its measurement noise; the first step (a small s)
    # jumps, every other step freezes: not adapting either
    from gtc.simulation.scenario_file import load_scenario

    sc = load_scenario(_toml(tmp_path, [("gamma = 0.5", "gamma = 1e-6")]), duration=0.1)
    with pytest.warns(AdaptationWarning, match=r"99 of the natural law's 100 steps were not taken.*does not adapt"):
        r = gtc.simulate(sc)
    assert r.success and r.metrics["frozen_steps"] == 99 and r.metrics["adapting"] is False
    # a sane gain: no frozen step, no warning, and the estimate moves
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", AdaptationWarning)
        ok = gtc.simulate(_frozen_scenario(0.5))
    assert ok.adaptation_steps == (30, 0) and ok.metrics["frozen_steps"] == 0 and ok.metrics["adapting"] is True
    # the controller's own counters: the steps tried and those not taken, back to 0 at reset
    ctrl = _frozen_scenario(1e-6).controller
    x = dict(q=np.full(7, 0.3), qd=np.full(7, 0.2), q_des=np.zeros(7), qd_des=np.zeros(7), qdd_des=np.zeros(7))
    for _ in range(5):
        ctrl.torque(**x)
    assert ctrl.adaptation_steps == 5 and ctrl.frozen_steps == 5
    ctrl.reset()
    assert ctrl.adaptation_steps == 0 and ctrl.frozen_steps == 0


@pytest.mark.parametrize("law", ["gradient", "natural"])
def test_the_leak_is_its_exact_flow_for_any_sigma_dt(law):
    # in the dead zone only the leak acts: theta_hat - theta0 shrinks by exp(-sigma dt) per step, also
    # for sigma dt = 5, where an explicit Euler step would multiply it by 1 - 5 = -4
    robot = gtc.Robot.lwr4plus("cad")
    theta0 = robot.inertial_parameters(armature=True)
    gain = dict(Gamma=0.05) if law == "gradient" else dict(law="natural", gamma=0.5)
    ctrl = gtc.AdaptiveGTC(robot, K=50.0, Omega=20.0, H=10.0, dt=1e-3, sigma=5000.0, dead_zone=1e3, **gain)
    shifted = theta0.copy()
    shifted[60:70] *= 1.5  # P scaled: still physical
    ctrl.reset(shifted)
    x = dict(q=np.full(7, 0.1), qd=np.full(7, 0.2), q_des=np.zeros(7), qd_des=np.zeros(7), qdd_des=np.zeros(7))
    for k in range(1, 4):
        ctrl.torque(**x)
        np.testing.assert_allclose(ctrl.parameters - theta0, np.exp(-5.0 * k) * (shifted - theta0), rtol=1e-12, atol=1e-15)
    # outside the dead zone, in a rollout: the estimate stays bounded (the Euler leak grew it by 4x per tick)
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    ctrl = gtc.AdaptiveGTC(robot, K=10 * H, Omega=30.0, H=H, sigma=5000.0, bodies=["lwr_link_7"], **gain)
    traj = gtc.SumOfCosines([0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0], [0.3 * np.ones(7)], [1.0], duration=1.0)
    arm = gtc.Robot.lwr4plus("cad", armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
    r = gtc.simulate(gtc.Scenario(robot=robot, controller=ctrl, trajectory=traj, duration=0.05,
                                  plant=gtc.PlantSpec(robot=arm, payload=gtc.Payload(2.5))))
    assert r.success and np.all(np.abs(r.pi_hat - theta0) <= 0.1 * np.abs(theta0).max())


def test_nearest_physical_floor_is_bounded_and_moves_only_the_adapted_bodies(tmp_path):
    from gtc.simulation.scenario_file import ScenarioFileError, load_scenario

    robot = gtc.Robot.lwr4plus()
    pi = robot.inertial_parameters()
    # a floor that would spread a body over kilometres is refused, with the reason
    with pytest.raises(ValueError, match=r"^min_eigenvalue: 1000000 kg m\^2 would spread body 0 \(m = 4.19\d* kg\) at least "
                                         r"sqrt\(min_eigenvalue / m\) = 488.2\d* m from its centre of mass along every "
                                         r"axis, more than max_radius = 1 m"):
        adaptive.nearest_physical(pi, 1e6)
    with pytest.raises(ValueError, match=r"^min_eigenvalue: 1000000 kg m\^2 would spread body 6 \(m = 0.65\d* kg\)"):
        adaptive.nearest_physical(pi, 1e6, bodies=[6])
    # bodies: only those are projected; the others keep their (identified) values
    one = adaptive.nearest_physical(pi, 1e-4, bodies=[6])
    assert np.array_equal(one[:60], pi[:60]) and not np.array_equal(one[60:], pi[60:])
    assert np.array_equal(one[60:70], adaptive.nearest_physical(pi, 1e-4)[60:70])
    # the scenario file's nearest_physical moves the adapted body only (the identified links 1-6 are not
    # physical either, and used to move with it)
    sc = load_scenario(_toml(tmp_path, []), duration=0.01)
    assert np.array_equal(sc.controller.initial_parameters[:60], pi[:60])
    assert np.array_equal(sc.controller.initial_parameters[60:70], one[60:70])
    with pytest.raises(ScenarioFileError, match=r"controller.nearest_physical: min_eigenvalue: 1000000 kg m\^2 would "
                                                r"spread body 6"):
        load_scenario(_toml(tmp_path, [("nearest_physical = 1e-4", "nearest_physical = 1e6")]))


def test_adaptive_controllers_and_their_scenarios_pickle_and_deep_copy():
    import copy
    import pickle

    import cloudpickle

    robot = gtc.Robot.lwr4plus("cad")
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    controllers = [
        gtc.AdaptiveGTC(robot, K=10 * H, Omega=30.0, H=H, Gamma=1e-2, bodies=["lwr_link_7"], lower=-10.0, upper=10.0,
                        armature=True, sigma=0.1),
        gtc.AdaptiveGTC(robot, K=10 * H, Omega=30.0, H=H, law="natural", gamma=0.5, friction=gtc.Friction(0.5, 0.2)),
        gtc.AdaptiveSlotineLi(robot, Omega=30.0, H=H, Gamma=1e-3, dead_zone=1e-3),
    ]
    rng = np.random.default_rng(5)
    x = dict(q=rng.uniform(-1, 1, 7), qd=rng.uniform(-1, 1, 7), q_des=np.zeros(7), qd_des=np.zeros(7), qdd_des=np.zeros(7))
    for ctrl in controllers:
        ctrl.torque(**x)  # an estimate that moved: it travels with the copy
        for c in (pickle.loads(pickle.dumps(ctrl)), copy.deepcopy(ctrl), cloudpickle.loads(cloudpickle.dumps(ctrl))):
            assert type(c) is type(ctrl) and c.law == ctrl.law and c.adapted == ctrl.adapted
            assert np.array_equal(c.parameters, ctrl.parameters)
            assert np.array_equal(c.initial_parameters, ctrl.initial_parameters)
            a, b = copy.deepcopy(ctrl), c
            for _ in range(3):
                np.testing.assert_array_equal(a.torque(**x), b.torque(**x))
    sc = gtc.Scenario(robot=robot, controller=controllers[0], trajectory=gtc.Hold([0, 0.6, 0, -1.2, 0, 0.8, 0]),
                      duration=0.05, plant=gtc.PlantSpec(robot=gtc.Robot.lwr4plus("cad", armature=0.05), payload=gtc.Payload(1.0)))
    ref = gtc.simulate(sc)
    for c in (pickle.loads(pickle.dumps(sc)), copy.deepcopy(sc)):
        assert c.controller.robot is c.robot  # the native rollout still applies
        r = gtc.simulate(c)
        assert np.array_equal(r.pi_hat, ref.pi_hat) and np.array_equal(r.q, ref.q)
