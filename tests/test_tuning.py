"""Tuning tools against hand-computed values, the paper's numbers, and
simulations on an ideal plant (the bounds must hold)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from conftest import build_pair

import gtc
from gtc import tuning

H3 = np.array([15, 15, 15, 6, 3, 1.5, 1.5])  # the paper's Exp. 3
ARMATURE = [0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005]


def test_paper_contact_stiffness_and_zero_stiffness_boundary():
    np.testing.assert_allclose(np.diag(tuning.contact_stiffness(100 * H3, H3, 30.0)), [1950, 1950, 1950, 780, 390, 195, 195])
    np.testing.assert_allclose(tuning.contact_stiffness(-30 * H3, H3, 30.0), np.zeros((7, 7)))
    full = np.diag(H3) + 0.5
    np.testing.assert_allclose(tuning.contact_stiffness(0.0, full, 30.0), full * 30.0)


def test_design_stiffness_inverts_and_checks():
    d = tuning.design_stiffness([1950, 1950, 1950, 780, 390, 195, 195], H3, 30.0)
    np.testing.assert_allclose(d.K, 100 * H3)
    assert d.certificate == "proposition_1"
    soft = tuning.design_stiffness(0.1 * 30 * H3, H3, 30.0)  # a tenth of Slotine-Li's stiffness
    np.testing.assert_allclose(soft.gamma, -0.9)
    assert soft.certificate == "gamma"
    assert tuning.design_stiffness(30 * H3, H3, 30.0).certificate == "sliding_variable"
    with pytest.raises(ValueError, match=r"K_eff\[4\]: expected > 0 \(the limit of eq. 26"):
        tuning.design_stiffness(np.where(np.arange(7) == 4, 0.0, 100.0), H3, 30.0)
    with pytest.raises(ValueError, match="needs a constant diagonal H"):
        tuning.design_stiffness(100.0, gtc.InertiaScaled(5.0), 5.0)


@pytest.mark.parametrize("arm", ["lwr4plus", "panda"])
def test_effective_gains_reproduce_the_law_in_pd_plus_form(arm):
    """tau_GTC = M qdd_des + C qd_des + g + P q_err + D qd_err (Table 1), with M, C, g from pin."""
    pair = build_pair(arm)
    robot, model = pair.robot, pair.model
    data = model.createData()
    rng = np.random.default_rng(5)
    n = robot.nv
    for H in (rng.uniform(1, 30, n), gtc.InertiaScaled(7.0)):
        Omega, K = rng.uniform(5, 40, n), rng.uniform(10, 900, n)
        ctrl = gtc.GTC(robot, K=K, Omega=Omega, H=H)
        for _ in range(5):
            q, qd = robot.random_configuration(rng), rng.uniform(-1, 1, n)
            q_des, qd_des, qdd_des = q + rng.uniform(-0.1, 0.1, n), rng.uniform(-1, 1, n), rng.uniform(-2, 2, n)
            pq = pair.pin_q(q)
            M = pin.crba(model, data, pq)
            M = np.triu(M) + np.triu(M, 1).T
            plus = M @ qdd_des + pin.computeCoriolisMatrix(model, data, pq, qd) @ qd_des + pin.computeGeneralizedGravity(model, data, pq)
            eff = tuning.effective_gains(robot, ctrl, q, qd)
            expected = plus + eff.P @ (q - q_des) + eff.D @ (qd - qd_des)
            np.testing.assert_allclose(ctrl.torque(q, qd, q_des, qd_des, qdd_des), expected, rtol=1e-9, atol=1e-9)
    pd = tuning.effective_gains(robot, gtc.PDPlus(robot, K=100.0, D=5.0), np.zeros(n), np.zeros(n))
    assert pd.law == "pd_plus"
    np.testing.assert_allclose(pd.P, -100 * np.eye(n))


def _vdot_at_rest(pair, ctrl, q_des, q_err):
    """dV_GTC/dt of (15) on the ideal closed loop at q = q_des + q_err with s = 0 (so
    qd = -Omega q_err), from pin's M, C, g and the plant's equation of motion (1)."""
    model, data = pair.model, pair.model.createData()
    n = q_err.size
    q, qd = q_des + q_err, -ctrl.Omega * q_err
    pq = pair.pin_q(q)
    M = pin.crba(model, data, pq)
    M = np.triu(M) + np.triu(M, 1).T
    C = pin.computeCoriolisMatrix(model, data, pq, qd)
    g = pin.computeGeneralizedGravity(model, data, pq)
    tau = ctrl.torque(q, qd, q_des, np.zeros(n), np.zeros(n))
    qdd = np.linalg.solve(M, tau - C @ qd - g)
    s, s_dot = qd + ctrl.Omega * q_err, qdd + ctrl.Omega * qd
    return s @ M @ s_dot + 0.5 * s @ (C + C.T) @ s + q_err @ (ctrl.K * qd)


def test_shift_stiffness_keeps_gamma_and_the_rate():
    """Sec. 3.2: keeping Gamma = K Omega keeps the q_err part of V_dot (16), and with it
    the bound (19); checked on the closed loop itself (pin's dynamics), not the formula."""
    pair = build_pair("lwr4plus")
    robot = pair.robot
    K2 = tuning.shift_stiffness(100 * H3, 30.0, 60.0)
    a_ctrl = gtc.GTC(robot, K=100 * H3, Omega=30.0, H=H3)
    b_ctrl = gtc.GTC(robot, K=K2, Omega=60.0, H=H3)
    rng = np.random.default_rng(3)
    q_des = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0])
    for _ in range(5):
        q_err = rng.uniform(-0.05, 0.05, 7)
        # with s = 0, (16) leaves -q_err^T K Omega q_err: the same for both gain sets
        a, b = _vdot_at_rest(pair, a_ctrl, q_des, q_err), _vdot_at_rest(pair, b_ctrl, q_des, q_err)
        assert a == pytest.approx(b, rel=1e-9) and a < 0
    # and an unshifted K (Gamma not kept) changes it: the check can fail
    c_ctrl = gtc.GTC(robot, K=100 * H3, Omega=60.0, H=H3)
    assert _vdot_at_rest(pair, c_ctrl, q_des, q_err) != pytest.approx(a, rel=1e-3)
    a_rate = tuning.convergence_rate(robot, 100 * H3, 30.0, H3, samples=20)
    b_rate = tuning.convergence_rate(robot, K2, 60.0, H3, samples=20)
    assert a_rate.rate_s == pytest.approx(b_rate.rate_s)  # the s part (H, M) does not move


def ideal_run(robot, ctrl, q0, duration, dt, tau_ext=None, disturbances=()):
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold(np.zeros(robot.nv) + np.array([0, 0.6, 0, -1.2, 0, 0.8, 0])),
                      duration=duration, dt=dt, q0=q0, disturbances=disturbances)
    return gtc.simulate(sc)


def test_convergence_bound_holds_in_simulation_and_is_the_papers():
    """The certified rate c of (17)-(21) holds along a simulated run (V <= V0 e^{-c t}),
    and is not vacuous: it equals (17)-(21) evaluated with pin's own M(q) at the
    sampled extremes to within the sampling's reach, and no sampled state of the
    closed loop decays slower than c."""
    pair = build_pair("lwr4plus")
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    H = np.array([20, 20, 20, 8, 4, 2, 2.0])
    K, Omega = 50 * H, 10.0
    cert = tuning.convergence_rate(robot, K, Omega, H, samples=100)
    assert cert.rate > 0 and "sampling" in cert.method
    q_hold = np.array([0, 0.6, 0, -1.2, 0, 0.8, 0])
    res = ideal_run(robot, gtc.GTC(robot, K=K, Omega=Omega, H=H), q_hold + 0.05, 3.0, 2e-4)
    bound = res.V[0] * np.exp(-cert.rate * res.t)
    assert np.all(res.V <= bound * (1 + 1e-6) + 1e-15)
    assert res.V[-1] < 0.5 * res.V[0]
    # the paper's formula with pin's eigenvalues of M (armature added) over random configurations:
    # their sup is at most the true sup, so this c_pin is at least the true rate
    rng = np.random.default_rng(11)
    data = pair.model.createData()

    def M_pin(q):
        M = pin.crba(pair.model, data, pair.pin_q(q))
        return np.triu(M) + np.triu(M, 1).T + np.diag(ARMATURE)

    lam = np.array([np.linalg.eigvalsh(M_pin(robot.random_configuration(rng)))[[0, -1]] for _ in range(400)])
    c_pin = min(2 * H.min() / lam[:, 1].max(), 2 * (K * Omega).min() / K.max())
    assert 0.9 * c_pin <= cert.rate <= c_pin * (1 + 1e-9)
    # no random state of the closed loop decays slower than c: -V_dot / V >= c
    ctrl = gtc.GTC(robot, K=K, Omega=Omega, H=H)
    for _ in range(20):
        q = robot.random_configuration(rng)
        qd = rng.uniform(-1, 1, 7)
        q_err = rng.uniform(-0.1, 0.1, 7)
        M = M_pin(q)
        pq = pair.pin_q(q)
        C = pin.computeCoriolisMatrix(pair.model, data, pq, qd)
        g = pin.computeGeneralizedGravity(pair.model, data, pq)
        q_des, qd_des = q - q_err, qd - rng.uniform(-0.2, 0.2, 7)
        tau = ctrl.torque(q, qd, q_des, qd_des, np.zeros(7))
        qdd = np.linalg.solve(M, tau - C @ qd - g)
        s = (qd - qd_des) + Omega * q_err
        s_dot = qdd + Omega * (qd - qd_des)
        V = 0.5 * s @ M @ s + 0.5 * q_err @ (K * q_err)
        V_dot = s @ M @ s_dot + 0.5 * s @ (C + C.T) @ s + q_err @ (K * (qd - qd_des))
        assert -V_dot / V >= cert.rate * (1 - 1e-9)


def test_inertia_scaled_decay_is_exp_minus_2_alpha():
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    g = tuning.inertia_scaled(4.0)
    assert g.decay_rate == 8.0
    q_hold = np.array([0, 0.6, 0, -1.2, 0, 0.8, 0])
    # K small against the wrist inertia, so the zero-order hold does not bend the decay
    res = ideal_run(robot, gtc.GTC(robot, K=20 * np.array(ARMATURE), Omega=g.Omega, H=g.H), q_hold + 0.05, 1.0, 1e-4)
    np.testing.assert_allclose(res.V / res.V[0], np.exp(-8.0 * res.t), rtol=2e-3)


def test_static_deflection_matches_a_held_pose_under_constant_torque():
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    K = 100 * H3
    tau = np.array([5.0, -10.0, 3.0, 4.0, 1.0, 0.5, -0.3])
    predicted = tuning.static_deflection(K, H3, 30.0, tau)
    dist = [gtc.Step(j, tau[j]) for j in range(7)]
    res = ideal_run(robot, gtc.GTC(robot, K=K, Omega=30.0, H=H3), None, 3.0, 1e-3, disturbances=dist)
    np.testing.assert_allclose(res.q_err[-1], predicted, rtol=1e-6, atol=1e-9)
    # for H = alpha M, the stiffness is alpha^2 M(q) + K at the pose (Remark 3)
    q_hold = res.q_des[-1]
    K2 = 400 * np.array(ARMATURE)
    stiff = tuning.inertia_stiffness(robot, 5.0, K2, q_hold)
    small = [gtc.Step(j, 0.02 * tau[j]) for j in range(7)]
    res2 = ideal_run(robot, gtc.GTC(robot, K=K2, Omega=5.0, H=gtc.InertiaScaled(5.0)), None, 8.0, 1e-3, disturbances=small)
    np.testing.assert_allclose(res2.q_err[-1], np.linalg.solve(stiff, 0.02 * tau), rtol=1e-2, atol=1e-6)


def test_sampled_data_margin_warns_about_the_bare_lwr_wrist():
    with pytest.warns(UserWarning, match=r"sampled-data limit: on joint a6"):
        m = tuning.sampled_data_margin(gtc.Robot.lwr4plus(), H3, 30.0, 1e-3, K=100 * H3, samples=20)
    assert m.ratio[6] > 2 and m.radius[6] > 1 and not m.stable
    m = tuning.sampled_data_margin(gtc.Robot.lwr4plus(armature=ARMATURE), H3, 30.0, 1e-3, K=100 * H3, samples=20)
    assert m.stable and np.all(m.ratio < 1.5)


def test_sampled_data_radius_predicts_the_simulated_divergence():
    """The check against the simulator: a joint loop it calls unstable diverges, one it calls stable does not."""
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    for scale, expect_stable in ((1.0, True), (4.0, False)):
        check = tuning.sampled_data_margin(robot, scale * H, 30.0, 1e-3, K=10 * scale * H, samples=50, warn=False)
        assert check.stable == expect_stable
        ctrl = gtc.GTC(robot, K=10 * scale * H, Omega=30.0, H=scale * H)
        sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold(np.array([0, 0.6, 0, -1.2, 0, 0.8, 0])),
                          duration=1.0, q0=np.array([0, 0.6, 0, -1.2, 0, 0.8, 0]) + 0.01)
        assert gtc.simulate(sc, raise_on_failure=False).success == expect_stable


def test_sampled_data_check_with_a_measurement_delay_predicts_the_simulation():
    """The paper's Exp. 1 gains are stable at 1 kHz on the armature model, but one tick
    of measurement delay pushes the wrist past its limit: the check and the simulator agree."""
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    q_hold = np.array([0, 0.6, 0, -1.2, 0, 0.8, 0])
    for delay, expect_stable in ((0, True), (1, False)):
        check = tuning.sampled_data_margin(robot, H, 30.0, 1e-3, K=10 * H, delay_ticks=delay, samples=50, warn=False)
        assert (check.radius.max() < 1) == expect_stable
        sc = gtc.Scenario(robot=robot, controller=gtc.GTC(robot, K=10 * H, Omega=30.0, H=H), trajectory=gtc.Hold(q_hold),
                          duration=2.0, q0=q_hold + 0.01, plant=gtc.PlantSpec(measurement=gtc.Measurement(delay_ticks=delay)))
        res = gtc.simulate(sc, raise_on_failure=False)
        grew = not res.success or np.abs(res.q_err[-200:]).max() > np.abs(res.q_err[0]).max()
        assert grew != expect_stable


def test_convergence_rate_refusals():
    robot = gtc.Robot.lwr4plus()
    with pytest.raises(ValueError, match=r"K\[0\]: expected > 0: the rate of \(17\)-\(21\) needs"):
        tuning.convergence_rate(robot, 0.0, 30.0, H3)


def test_gtc_gains_command_for_the_exp3_gains():
    res = subprocess.run([sys.executable, "-m", "gtc", "gains", "--robot", "lwr4plus", "--K", "100H", "--Omega", "30",
                          "--H", "15,15,15,6,3,1.5,1.5", "--json"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    info = json.loads(res.stdout)
    np.testing.assert_allclose(np.diag(info["K_eff"]), [1950, 1950, 1950, 780, 390, 195, 195])
    assert info["certificate"] == "proposition_1" and info["convergence"]["rate"] > 0
    zero = subprocess.run([sys.executable, "-m", "gtc", "gains", "--K=-30H", "--Omega", "30", "--H", "15,15,15,6,3,1.5,1.5"],
                          capture_output=True, text=True)
    assert zero.returncode == 2
    assert "gamma = K / (H Omega)[0]: expected > -1" in zero.stderr
    text = subprocess.run([sys.executable, "-m", "gtc", "gains", "--K=-27H", "--Omega", "30", "--H", "15,15,15,6,3,1.5,1.5"],
                          capture_output=True, text=True).stdout
    assert "certificate: gamma" in text and "WARNING: on joint a6" in text
    # K_eff = (1 - 0.9) H Omega = 3 H
    assert "   45.0" in text and "    4.5" in text


def _lifted_zoh_radius(m, kp, kd, dt, delay):
    """The zero-order-hold loop with `delay` ticks as its lifted state (x, v) now and the
    last `delay` samples: the 2 (delay + 1) matrix the check used to diagonalize."""
    Phi = np.array([[1.0, dt], [0.0, 1.0]])
    Gam = np.array([dt * dt / 2, dt]) / m
    N = 2 * (delay + 1)
    A = np.zeros((N, N))
    A[0:2, 0:2] = Phi
    A[0:2, N - 2:N] -= np.outer(Gam, [kp, kd])
    for i in range(delay):
        A[2 * (i + 1):2 * (i + 2), 2 * i:2 * (i + 1)] = np.eye(2)
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def test_zoh_radius_is_the_lifted_loops_on_small_delays():
    """The companion polynomial of size delay + 2 has the lifted loop's nonzero eigenvalues:
    the same radius, stable and unstable gains, delays 0 to 6."""
    rng = np.random.default_rng(3)
    for delay in range(7):
        m = 10 ** rng.uniform(-2, 1, 30)
        kp, kd = 10 ** rng.uniform(0, 4, 30), 10 ** rng.uniform(-1, 2.5, 30)
        lifted = np.array([_lifted_zoh_radius(*x, 1e-3, delay) for x in zip(m, kp, kd)])
        np.testing.assert_allclose(tuning._zoh_radii(m, kp, kd, 1e-3, delay), lifted, rtol=1e-10)
        assert np.any(lifted < 1) and np.any(lifted > 1)
    # and the check as a whole, per joint, against the lifted loop on the sampled configurations
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    check = tuning.sampled_data_margin(robot, H, 30.0, 1e-3, K=10 * H, delay_ticks=2, samples=4, seed=5, warn=False)
    rng = np.random.default_rng(5)
    worst = np.zeros(7)
    for _ in range(4):
        m = np.diag(robot.mass_matrix(rng.uniform(robot.position_lower, robot.position_upper)))
        worst = np.maximum(worst, [_lifted_zoh_radius(m[j], 10 * H[j] + 30 * H[j], H[j] + 30 * m[j], 1e-3, 2) for j in range(7)])
    np.testing.assert_allclose(check.radius, worst, rtol=1e-10)


def test_sampled_data_work_is_estimated_and_refused_up_front():
    """The check's work grows with delay_ticks (and samples): above
    SAMPLED_DATA_WORK_LIMIT it is refused before any of it, with the number it needs
    and the largest delay that can be checked (1e6 ticks used to ask numpy for 29 TiB)."""
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    for delay in (10**6, 3000):  # (on the lifted state, 10**6 fails at once: 29 TiB)
        with pytest.raises(ValueError, match=rf"^delay_ticks: .* with {delay} ticks of delay needs about \S+ operations, "
                                             r"above the limit of 3e\+09 .*: at most 57 ticks can be checked here$"):
            tuning.sampled_data_margin(robot, H, 30.0, 1e-3, K=10 * H, delay_ticks=delay, warn=False)
    # the largest delay it names is checked
    assert tuning.sampled_data_margin(robot, H, 30.0, 1e-3, K=10 * H, delay_ticks=57, samples=3, warn=False).radius.size == 7
    with pytest.raises(ValueError, match=r"^samples: .* needs about \S+ operations, above the limit .*: use fewer samples$"):
        tuning.sampled_data_margin(robot, H, 30.0, 1e-3, K=10 * H, samples=10**9, warn=False)
    # on the elastic plant: the lifted map of size 8 + 2 delay per configuration and joint
    with pytest.raises(ValueError, match=r"^delay_ticks: the sampled-data check of the elastic plant \(51 configurations of 7 "
                                         r"joints, 3 torque-loop steps per period\) with 300 ticks .*: at most \d+ ticks"):
        tuning.sampled_data_margin(gtc.Robot.lwr4plus(), H, 30.0, 1e-3, K=10 * H, delay_ticks=300, plant="elastic",
                                   elastic=gtc.ElasticJoints.lwr4plus(), warn=False)


def test_sampled_data_margin_needs_a_configuration_and_a_cutoff():
    """samples=0 checked nothing and called every loop stable (radius 0); an elastic
    velocity_cutoff of 0, below 0 or NaN was analysed or ended in numpy's LinAlgError."""
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    with pytest.raises(ValueError, match=r"^samples: expected a whole number >= 1, got 0$"):
        tuning.sampled_data_margin(robot, H3, 30.0, 1e-3, K=10 * H3, samples=0, warn=False)
    with pytest.raises(ValueError, match=r"^seed: expected a whole number >= 0, got 'a'$"):
        tuning.sampled_data_margin(robot, H3, 30.0, 1e-3, K=10 * H3, samples=1, seed="a", warn=False)
    for cutoff in (0.0, -5.0, math.nan):
        with pytest.raises(ValueError, match=rf"^velocity_cutoff: expected a finite value > 0 \[Hz\], got {cutoff}$"):
            tuning.sampled_data_margin(gtc.Robot.lwr4plus(), H3, 30.0, 1e-3, K=10 * H3, plant="elastic", samples=1,
                                       elastic=gtc.ElasticJoints.lwr4plus(), velocity="filtered_difference",
                                       velocity_cutoff=cutoff, warn=False)
