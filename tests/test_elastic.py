"""The elastic-joint plant (gtc::ElasticPlant) against things it is not:
Pinocchio's energy, closed-form linear responses, the rigid plant in the stiff
limit, and the simulator against the sampled-data analysis."""

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gtc
from gtc import _core
from gtc.analysis import sweep as sweep_mod
from gtc.analysis import tuning
from gtc.models import lwr4plus_elastic
from gtc.simulation.scenario import SampledDataWarning, _elastic_core
from gtc.simulation.scenario_file import ScenarioFileError, load_scenario

ROOT = Path(__file__).resolve().parents[1]

# one link about the vertical axis (no gravity torque): inertia about the axis
# izz + m (cx^2 + cy^2) = 0.02 + 2 * 0.1^2 = 0.04 kg m^2; `izz` replaces 0.02 (ixx = iyy = izz: the
# rotational inertia stays physical, and only izz acts about the vertical axis)
ONE_LINK = """<?xml version="1.0"?>
<robot name="one_link">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="{cx} 0 0.05"/><mass value="2.0"/>
    <inertia ixx="{izz}" iyy="{izz}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
</robot>"""


def one_link(izz=0.02, cx=0.1):
    return gtc.Robot.from_urdf(ONE_LINK.format(izz=izz, cx=cx))


def elastic_plant(robot, joints, *, dt=1e-3, measurement=gtc.Measurement(), friction=None, seed=0):
    """The core plant a scenario with these joints would run."""
    spec = gtc.PlantSpec(robot=robot, model="elastic", elastic=joints, measurement=measurement, friction=friction)
    sc = gtc.Scenario(robot=robot, controller=gtc.PDGravity(robot, K=1.0, D=1.0), trajectory=gtc.Hold(np.zeros(robot.nv)),
                      duration=dt, plant=spec, dt=dt, seed=seed)
    return _elastic_core(sc, robot, np.zeros(robot.nv))


def energy(model, data, q, qd, theta, theta_d, K, B):
    """Link kinetic + rotor kinetic + spring + gravity energy, with Pinocchio [J]."""
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    return (0.5 * qd @ M @ qd + 0.5 * np.sum(B * theta_d**2) + 0.5 * np.sum(K * (theta - q) ** 2)
            + pin.computePotentialEnergy(model, data, q))


# --- the plant -------------------------------------------------------------------


def _energy_drift(integrator, max_step_omega, seconds=0.3):
    robot = gtc.Robot.lwr4plus("cad")
    n = robot.nv
    table = gtc.ElasticJoints.lwr4plus()
    # no damping, no friction, no torque loop (B_theta = B, D = 0: tau_m = u = 0)
    joints = gtc.ElasticJoints(stiffness=table.stiffness, motor_inertia=table.motor_inertia, integrator=integrator,
                               max_step_omega=max_step_omega)
    plant = elastic_plant(robot, joints)
    model = pin.buildModelFromXML(robot.urdf)
    data = model.createData()
    rng = np.random.default_rng(3)
    q = np.array([0.3, 0.8, -0.4, -1.2, 0.5, 0.9, 0.2])
    qd = rng.uniform(-1, 1, n)
    theta = q + 2e-3 * rng.uniform(-1, 1, n)
    theta_d = qd + 0.2 * rng.uniform(-1, 1, n)
    plant.reset_elastic(q, qd, theta, theta_d)
    K, B = np.asarray(table.stiffness), np.asarray(table.motor_inertia)
    E0 = energy(model, data, q, qd, theta, theta_d, K, B)
    drift = []
    zero = np.zeros(n)
    for _ in range(int(round(seconds / 1e-3))):
        assert plant.step(zero, zero)
        drift.append(energy(model, data, plant.q, plant.qd, plant.theta, plant.theta_d, K, B) - E0)
    return np.array(drift) / abs(E0), plant.substeps


def test_energy_is_conserved_to_second_order_by_the_trapezoidal_rule():
    coarse, s1 = _energy_drift("trapezoidal", 1.0)
    fine, s2 = _energy_drift("trapezoidal", 0.5)
    assert s2 >= 2 * s1 - 1  # the step really halved (up to the rounding of the count)
    e1, e2 = np.abs(coarse).max(), np.abs(fine).max()
    assert e1 < 1e-6  # measured 1.8e-7 of the total over 0.3 s
    assert 2.5 < e1 / e2 < 6.0  # second order: about 4x per halved step (measured 3.3)


def test_rk4_damps_the_stiff_mode_where_the_trapezoidal_rule_does_not():
    # the header's claim: at the same automatic step RK4 loses the spring mode's energy
    rk4, _ = _energy_drift("rk4", 1.0)
    trap, _ = _energy_drift("trapezoidal", 1.0)
    assert rk4[-1] < 0 and abs(rk4[-1]) > 5 * abs(trap[-1])


def _two_mass(t, u, d0, I, B, K, D):
    """q(t), theta(t) of two inertias on a spring-damper from rest with theta - q = d0,
    a constant torque u on the motor: the centre (I q + B theta) / (I + B) accelerates
    at u / (I + B), the relative angle d obeys d'' + s D d' + s K d = u / B, s = 1/I + 1/B."""
    s = 1 / I + 1 / B
    w2, zw = s * K, 0.5 * s * D
    wd = math.sqrt(w2 - zw * zw)
    d_ss = u / (B * w2)
    x0 = d0 - d_ss
    d = d_ss + x0 * np.exp(-zw * t) * (np.cos(wd * t) + zw / wd * np.sin(wd * t))
    c = B * d0 / (I + B) + 0.5 * u / (I + B) * t**2
    return c - B / (I + B) * d, c + I / (I + B) * d


@pytest.mark.parametrize("D_J", [0.0, 3.0])
@pytest.mark.parametrize("integrator", ["trapezoidal", "rk4"])
def test_single_joint_matches_two_mass_spring(D_J, integrator):
    robot = one_link()
    I, B, K = 0.04, 0.5, 1e4
    # no torque loop: tau_m = u
    joints = gtc.ElasticJoints(stiffness=K, motor_inertia=B, damping=D_J, integrator=integrator, max_step_omega=0.02)
    plant = elastic_plant(robot, joints)
    d0, u = 5e-3, 2.0
    z = np.zeros(1)
    plant.reset_elastic(z, z, np.array([d0]), z)
    t = np.arange(1, 201) * 1e-3
    q, theta = [], []
    for _ in t:
        assert plant.step(np.array([u]), z)
        q.append(plant.q[0])
        theta.append(plant.theta[0])
    q_ref, theta_ref = _two_mass(t, u, d0, I, B, K, D_J)
    scale = np.abs(q_ref).max()
    assert np.abs(np.array(q) - q_ref).max() < 1e-3 * scale
    assert np.abs(np.array(theta) - theta_ref).max() < 1e-3 * scale


def _locked_link_step(rate, derivative, cutoff=500.0, D=10.0):
    """tau_J(t) of a 5 Nm torque step on a link of 1e7 kg m^2 (locked)."""
    robot = one_link(izz=1e7, cx=0.0)
    joints = gtc.ElasticJoints(stiffness=1e4, motor_inertia=0.5, shaped_inertia=0.1, torque_damping=D, torque_rate=rate,
                               torque_derivative=derivative, torque_derivative_cutoff=cutoff)
    plant = elastic_plant(robot, joints)
    z = np.zeros(1)
    plant.reset(z, z)
    tau_J = []
    for _ in range(300):
        assert plant.step(np.array([5.0]), z)
        tau_J.append(plant.tau_J[0])
    return np.arange(1, 301) * 1e-3, np.array(tau_J)


def _design_step(t, u=5.0, Bt=0.1, K=1e4, D=10.0):
    """The linear design B_theta theta'' + tau_J + D K^-1 tau_J' = u with tau_J = K theta
    (q locked, D_J = 0), from rest: tau_J = u (1 - e^{-z w t} (cos w_d t + z w / w_d sin w_d t))."""
    w = math.sqrt(K / Bt)
    zw = 0.5 * D / Bt
    wd = math.sqrt(w * w - zw * zw)
    return u * (1 - np.exp(-zw * t) * (np.cos(wd * t) + zw / wd * np.sin(wd * t)))


def test_torque_loop_on_a_locked_link_matches_its_linear_design():
    # a fast inner loop with the true derivative: the design itself
    t, tau_J = _locked_link_step(30000.0, "true")
    ref = _design_step(t)
    assert np.abs(tau_J - ref).max() < 0.01 * 5.0
    # it really is the design: a different damping gain is far off
    assert np.abs(tau_J - _design_step(t, D=20.0)).max() > 0.1 * 5.0
    # the default loop (3 kHz, zero-order hold, filtered difference at 500 Hz): near it,
    # less damped (the filter's lag); its own linear model is checked in test_sampled_data_*
    t, tau_J = _locked_link_step(3000.0, "filtered_difference")
    assert np.abs(tau_J - ref).max() < 0.12 * 5.0
    assert abs(tau_J[-1] - 5.0) < 1e-3  # and it settles on the command


def test_elastic_loop_converges_to_the_rigid_one_as_the_joints_stiffen():
    # as K_J grows (with the torque loop's rate and damping following, its design
    # kept) the link side becomes rigid with the shaped motor inertia as armature
    robot = gtc.Robot.lwr4plus("identified")
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    ctrl = gtc.GTC(robot, K=10 * H, Omega=30.0, H=H)
    traj = gtc.SumOfCosines([0.0, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0], [[0.3] * 7], [1.0], 1.0)
    base = gtc.ElasticJoints.lwr4plus(motor_friction=None, torque_derivative="true", position_sensor="link")
    a = base.arrays(7)
    Bt = a["shaped_inertia"]
    rigid = gtc.simulate(gtc.Scenario(robot=robot, controller=ctrl, trajectory=traj, duration=0.5,
                                      plant=gtc.PlantSpec(robot=gtc.Robot.lwr4plus("identified", armature=Bt), substeps=8)))
    errors = []
    for i, s in enumerate([1, 4, 16, 64]):
        K = a["stiffness"] * s
        joints = dataclasses.replace(base, stiffness=K, torque_damping=2 * 0.7 * np.sqrt(K * Bt) - a["damping"],
                                     torque_rate=3000.0 * 2**i)
        r = gtc.simulate(gtc.Scenario(robot=robot, controller=ctrl, trajectory=traj, duration=0.5,
                                      plant=gtc.PlantSpec(robot=robot, model="elastic", elastic=joints)))
        errors.append(np.sqrt(np.mean(np.sum((r.q - rigid.q) ** 2, axis=1))))
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0), errors
    # first order in the singular-perturbation parameter, the torque loop's time
    # constant sqrt(B_theta / K_J): a factor 2 per fourfold stiffness (measured 2.0-2.1)
    assert np.all((errors[:-1] / errors[1:] > 1.7) & (errors[:-1] / errors[1:] < 2.6)), errors


def test_what_the_controller_measures():
    robot = gtc.Robot.lwr4plus("cad")
    n = robot.nv
    rng = np.random.default_rng(7)
    q = rng.uniform(-1, 1, n)
    qd = rng.uniform(-1, 1, n)
    theta = q + 1e-3 * rng.uniform(-1, 1, n)
    theta_d = qd + rng.uniform(-1, 1, n)
    table = gtc.ElasticJoints.lwr4plus()
    K, D = np.asarray(table.stiffness), np.asarray(table.damping)
    # motor side (the LWR): theta - tau_J / K_J = q - D_J / K_J (theta_d - qd)
    plant = elastic_plant(robot, table)
    plant.reset_elastic(q, qd, theta, theta_d)
    np.testing.assert_allclose(plant.measured_q, q - D / K * (theta_d - qd), rtol=0, atol=1e-12)
    np.testing.assert_allclose(plant.measured_torque, K * (theta - q) + D * (theta_d - qd), rtol=1e-12)
    # a link encoder: q itself; with 2^12 counts per turn: on the lattice, within half a count
    plant = elastic_plant(robot, dataclasses.replace(table, position_sensor="link"))
    plant.reset_elastic(q, qd, theta, theta_d)
    np.testing.assert_allclose(plant.measured_q, q, rtol=0, atol=1e-15)
    quantum = 2 * np.pi / 4096
    plant = elastic_plant(robot, dataclasses.replace(table, position_sensor="link", encoder_counts=4096))
    plant.reset_elastic(q, qd, theta, theta_d)
    counts = plant.measured_q / quantum
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.all(np.abs(plant.measured_q - q) <= quantum / 2 + 1e-15)
    # a motor encoder behind the gear: the motor angle on the finer lattice 2 pi / (counts N)
    plant = elastic_plant(robot, dataclasses.replace(table, encoder_counts=4096))
    plant.reset_elastic(q, qd, theta, theta_d)
    N = np.asarray(table.gear_ratio)
    theta_meas = plant.measured_q + plant.measured_torque / K
    counts = theta_meas / (quantum / N)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.all(np.abs(theta_meas - theta) <= quantum / N / 2 + 1e-12)
    # torque-sensor noise: a seeded draw of the given spread
    noisy = elastic_plant(robot, dataclasses.replace(table, torque_noise_std=0.1), seed=5)
    draws = []
    for k in range(400):
        noisy.reset_elastic(q, qd, theta, theta_d) if k == 0 else noisy.step(np.zeros(n), np.zeros(n))
        draws.append(noisy.measured_torque - noisy.tau_J)
    assert 0.09 < np.std(draws) < 0.11


def test_the_torque_rate_must_divide_the_control_period():
    robot = one_link()
    ok = elastic_plant(robot, gtc.ElasticJoints(stiffness=1e4, motor_inertia=0.5, torque_rate=4000.0))
    assert ok.inner_steps == 4
    with pytest.raises(ValueError, match=r"torque_rate: expected a rate whose period divides the control period dt = 0.001 s"):
        elastic_plant(robot, gtc.ElasticJoints(stiffness=1e4, motor_inertia=0.5, torque_rate=2500.0))
    with pytest.raises(ValueError, match=r"torque_rate"):
        elastic_plant(robot, gtc.ElasticJoints(stiffness=1e4, motor_inertia=0.5, torque_rate=3000.0), dt=1.5e-3)


def test_automatic_substeps_follow_the_stiffest_mode():
    robot = gtc.Robot.lwr4plus("cad")
    table = gtc.ElasticJoints.lwr4plus()
    plant = elastic_plant(robot, table)
    # omega^2 = lambda_max(K^1/2 (M^-1 + B^-1) K^1/2) at q = 0, computed here with Pinocchio
    model = pin.buildModelFromXML(robot.urdf)
    data = model.createData()
    M = pin.crba(model, data, np.zeros(7))
    M = np.triu(M) + np.triu(M, 1).T
    k = np.sqrt(table.stiffness)
    w0 = math.sqrt(np.linalg.eigvalsh(k[:, None] * (np.linalg.inv(M) + np.diag(1 / table.motor_inertia)) * k[None, :])[-1])
    assert _core.spring_mode_frequency(robot._core, np.zeros(7), table.stiffness, table.motor_inertia) == pytest.approx(w0, rel=1e-9)
    assert plant.omega_max >= 1.1 * w0 * (1 - 1e-12)
    assert plant.omega_max < 1.5 * w0  # the workspace changes it little: link 7 dominates
    h = 1e-3 / plant.inner_steps / plant.substeps
    assert h * plant.omega_max <= 1.0 < 1e-3 / plant.inner_steps / (plant.substeps - 1) * plant.omega_max
    fixed = elastic_plant(robot, dataclasses.replace(table, substeps=2))
    assert fixed.substeps == 2


# --- the Python API, results, files ---------------------------------------------------


def _exp1_scenario(duration=0.3, k=10.0, **plant_kw):
    robot = gtc.Robot.lwr4plus()
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    traj = gtc.SumOfCosines([0.0, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0],
                            [[0.5, 0.4, 0.5, 0.4, 0.6, 0.5, 0.8], [0.1, -0.1, 0.1, -0.1, 0.1, -0.1, 0.1]], [5.0, 2.5], 10.0)
    plant = gtc.PlantSpec(robot=gtc.Robot.lwr4plus("cad"), model="elastic", **plant_kw)
    return gtc.Scenario(robot=robot, controller=gtc.GTC(robot, K=k * H, Omega=30.0, H=H), trajectory=traj,
                        duration=duration, plant=plant, seed=1)


def test_result_holds_the_motor_side_and_saves_it(tmp_path):
    joints = gtc.ElasticJoints.lwr4plus(torque_noise_std=0.05)
    r = gtc.simulate(_exp1_scenario(elastic=joints, measurement=gtc.Measurement(q_noise_std=2e-5, delay_ticks=1)))
    T = r.t.size
    for name in ("theta", "theta_d", "tau_J", "tau_m"):
        assert getattr(r, name).shape == (T, 7)
    K, D = np.asarray(joints.stiffness), np.asarray(joints.damping)
    np.testing.assert_allclose(r.tau_J, K * (r.theta - r.q) + D * (r.theta_d - r.qd), rtol=1e-9, atol=1e-9)
    out = r.save(tmp_path / "run")
    npz = np.load(out / "results.npz")
    np.testing.assert_array_equal(npz["theta"], r.theta)
    assert "tau_m[a6]" in r.to_pandas().columns
    assert "tau_J[a1]" in (out / "results.csv").read_text().splitlines()[0]
    rigid = gtc.simulate(dataclasses.replace(_exp1_scenario(), plant=gtc.PlantSpec(robot=gtc.Robot.lwr4plus("cad"))),
                         raise_on_failure=False)
    assert rigid.theta is None and "theta" not in rigid.arrays()


def test_python_loop_and_cpp_loop_agree_on_the_elastic_plant():
    sc = _exp1_scenario(duration=0.2, elastic=gtc.ElasticJoints.lwr4plus(torque_noise_std=0.05),
                        measurement=gtc.Measurement(q_noise_std=2e-5, velocity="filtered_difference"))
    native = gtc.simulate(sc)
    ctrl = sc.controller
    as_callable = dataclasses.replace(sc, controller=lambda t, q, qd, qr, qdr, qddr: ctrl.torque(q, qd, qr, qdr, qddr))
    python = gtc.simulate(as_callable)
    for name in ("q", "qd", "theta", "theta_d", "tau_J", "tau_m", "tau_cmd"):
        np.testing.assert_allclose(getattr(python, name), getattr(native, name), rtol=1e-12, atol=1e-12)


def test_elastic_options_are_checked_with_their_names():
    lwr = gtc.Robot.lwr4plus()
    with pytest.raises(ValueError, match=r"model: expected one of 'rigid', 'elastic', got 'flexible'"):
        gtc.PlantSpec(model="flexible")
    with pytest.raises(ValueError, match=r"elastic: given, but model is 'rigid'"):
        gtc.PlantSpec(elastic=gtc.ElasticJoints.lwr4plus())
    with pytest.raises(ValueError, match=r"integrator, substeps: apply to the rigid plant"):
        gtc.PlantSpec(model="elastic", substeps=4)
    with pytest.raises(ValueError, match=r"engine: the elastic plant runs on 'pinocchio' only"):
        gtc.PlantSpec(model="elastic", engine="mujoco")
    with pytest.raises(ValueError, match=r"elastic.position_sensor: expected one of 'motor', 'link', got 'joint'"):
        gtc.ElasticJoints.lwr4plus(position_sensor="joint")
    with pytest.raises(ValueError, match=r"elastic.torque_rate: expected a finite value > 0, got -3.0"):
        gtc.ElasticJoints.lwr4plus(torque_rate=-3.0)
    with pytest.raises(ValueError, match=r"elastic.encoder_counts: expected a whole number >= 0, got 2.5"):
        gtc.ElasticJoints.lwr4plus(encoder_counts=2.5)
    bad = gtc.ElasticJoints.lwr4plus(stiffness=[1e4, 1e4, -1.0, 1e4, 1e4, 1e4, 1e4])
    with pytest.raises(ValueError, match=r"elastic.stiffness\[2\]: expected a finite value > 0, got -1.0"):
        gtc.simulate(_exp1_scenario(elastic=bad))
    with pytest.raises(ValueError, match=r"elastic.motor_inertia: expected a scalar or shape \(7,\), got \(3,\)"):
        gtc.simulate(_exp1_scenario(elastic=gtc.ElasticJoints.lwr4plus(motor_inertia=[1.0, 1.0, 1.0])))
    with pytest.raises(ValueError, match=r"torque_rate: expected a rate whose period divides"):
        gtc.simulate(_exp1_scenario(elastic=gtc.ElasticJoints.lwr4plus(torque_rate=2500.0)))
    # no built-in joints for another arm
    panda = gtc.Robot.example("panda")
    sc = gtc.Scenario(robot=panda, controller=gtc.PDGravity(panda, K=100.0, D=10.0), trajectory=gtc.Hold(np.zeros(panda.nv)),
                      duration=0.01, plant=gtc.PlantSpec(model="elastic"))
    with pytest.raises(ValueError, match=r"elastic: required for model='elastic' on 'panda'"):
        gtc.simulate(sc)
    # the default for the LWR is the table
    default = gtc.PlantSpec(model="elastic").elastic_joints(lwr).arrays(7)
    for name, value in default.items():
        np.testing.assert_array_equal(value, lwr4plus_elastic.value(name))


def test_parameter_table_says_where_each_value_comes_from():
    rows = lwr4plus_elastic.table()
    status = {r["name"]: r["status"] for r in rows}
    assert status["stiffness"] == "paper" and status["torque_rate"] == "paper"
    assert status["motor_inertia"] == "estimate (iiwa)" and status["gear_ratio"] == "estimate (iiwa)"
    assert status["damping"] == "assumption" and status["shaped_inertia"] == "assumption"
    for r in rows:
        assert r["status"] in lwr4plus_elastic.STATUSES and r["source"]
        assert np.all(np.array(r["low"]) <= np.array(r["value"])) and np.all(np.array(r["value"]) <= np.array(r["high"]))
    # B = N^2 J_m from the iiwa estimates; K_J within the paper's 1e4..2e4
    np.testing.assert_allclose(lwr4plus_elastic.value("motor_inertia"),
                               [3.38176, 3.38176, 3.38176, 3.38176, 1.321, 1.162240, 1.162240], rtol=1e-6)
    assert np.all((lwr4plus_elastic.value("stiffness") >= 1e4) & (lwr4plus_elastic.value("stiffness") <= 2e4))
    # the designed torque loop: damping ratio 0.7 on the locked link
    K, Bt = lwr4plus_elastic.value("stiffness"), lwr4plus_elastic.value("shaped_inertia")
    D, DJ = lwr4plus_elastic.value("torque_damping"), lwr4plus_elastic.value("damping")
    np.testing.assert_allclose((D + DJ) / (2 * np.sqrt(K * Bt)), 0.7)


def test_example_scenario_file_runs():
    sc = load_scenario(ROOT / "examples" / "lwr_elastic.toml", duration=0.2)
    assert sc.plant.model == "elastic"
    assert sc.plant.elastic.torque_noise_std == 0.05 and sc.plant.elastic.position_sensor == "motor"
    np.testing.assert_allclose(sc.plant.elastic.motor_inertia, lwr4plus_elastic.value("motor_inertia"))
    r = gtc.simulate(sc)
    assert r.success and r.theta.shape == (200, 7)


def _scenario_text(plant_extra):
    base = (ROOT / "examples" / "lwr_elastic.toml").read_text()
    head = base[: base.index("[plant]")]
    return head + plant_extra


@pytest.mark.parametrize("plant_text, message", [
    ('[plant]\nmodel = "elastic"\n[plant.elastic]\nstiffnes = 1e4\n', r"plant.elastic.stiffnes: unknown key"),
    ('[plant]\n[plant.elastic]\ntorque_rate = 3000.0\n', r"plant.elastic: needs model = \"elastic\""),
    ('[plant]\nmodel = "elastic"\n[plant.elastic]\nbase = "none"\nmotor_inertia = 1.0\n',
     r"plant.elastic.stiffness: required key is missing"),
    ('[plant]\nmodel = "elastic"\n[plant.elastic]\nposition_sensor = "joint"\n',
     r"plant.elastic.position_sensor: expected one of 'motor', 'link', got 'joint'"),
    ('[plant]\nmodel = "elastic"\n[plant.elastic]\nencoder_counts = -1\n', r"plant.elastic.encoder_counts: expected a whole number >= 0"),
    ('[plant]\nmodel = "elastic"\n[plant.elastic]\nstiffness = [1e4, 1e4]\n', r"plant.elastic.stiffness: expected a list of 7 numbers"),
    ('[plant]\nmodel = "elastic"\n[plant.elastic]\ntorque_noise_std = -0.1\n', r"plant.elastic.torque_noise_std: expected a number >= 0"),
    ('[plant]\nmodel = "plastic"\n', r"plant.model: expected one of 'rigid', 'elastic', got 'plastic'"),
    ('[plant]\nmodel = "elastic"\nsubsteps = 4\n', r"integrator, substeps: apply to the rigid plant"),
])
def test_scenario_file_elastic_keys_are_checked(tmp_path, plant_text, message):
    f = tmp_path / "s.toml"
    f.write_text(_scenario_text(plant_text))
    with pytest.raises(ScenarioFileError, match=message):
        load_scenario(f)


def test_scenario_file_elastic_values_and_stiffness_scale(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(_scenario_text('[plant]\nmodel = "elastic"\n[plant.elastic]\nstiffness_scale = 2.0\n'
                                'motor_friction = { viscous = 0.3 }\ntorque_rate = 6000.0\nintegrator = "rk4"\n'
                                'position_sensor = "link"\nencoder_counts = 8192\n'))
    ej = load_scenario(f).plant.elastic
    np.testing.assert_allclose(ej.stiffness, 2 * lwr4plus_elastic.value("stiffness"))
    np.testing.assert_allclose(ej.motor_friction.viscous, 0.3)
    assert (ej.torque_rate, ej.integrator, ej.position_sensor, ej.encoder_counts) == (6000.0, "rk4", "link", 8192)


def test_sweep_parameters_reach_the_elastic_plant(tmp_path):
    (tmp_path / "base.toml").write_text((ROOT / "examples" / "lwr_elastic.toml").read_text())
    (tmp_path / "sw.toml").write_text(
        'base = "base.toml"\nduration = 0.05\n[grid]\nstiffness_scale = [0.5]\nshaped_inertia_scale = [2.0]\n'
        'torque_damping_scale = [0.5]\ntorque_rate = [6000.0]\nencoder_counts = [4096]\nlink_sensor = [1]\n'
        'torque_noise_std = [0.2]\ndelay_ticks = [2]\nvelocity_cutoff = [50.0]\n')
    spec = sweep_mod.load_sweep(tmp_path / "sw.toml")
    sc = sweep_mod.scenario_for(spec, spec.points[0])
    ej, table = sc.plant.elastic, gtc.ElasticJoints.lwr4plus()
    np.testing.assert_allclose(ej.stiffness, 0.5 * np.asarray(table.stiffness))
    np.testing.assert_allclose(ej.shaped_inertia, 2.0 * np.asarray(table.shaped_inertia))
    np.testing.assert_allclose(ej.torque_damping, 0.5 * np.asarray(table.torque_damping))
    assert (ej.torque_rate, ej.encoder_counts, ej.position_sensor, ej.torque_noise_std) == (6000.0, 4096, "link", 0.2)
    assert (sc.plant.measurement.delay_ticks, sc.plant.measurement.velocity_cutoff) == (2, 50.0)
    row = sweep_mod.run_point(spec, spec.points[0])
    assert row["error"] == "" and row["stiffness_scale"] == 0.5
    # on a rigid base the elastic parameters are refused, and a bad value is named
    (tmp_path / "rigid.toml").write_text((ROOT / "examples" / "lwr_tracking.toml").read_text())
    # (every point is checked when the sweep file is loaded)
    (tmp_path / "sw2.toml").write_text('base = "rigid.toml"\nduration = 0.05\n[grid]\nstiffness_scale = [2.0]\n')
    with pytest.raises(ValueError, match=r"stiffness_scale: needs an elastic base plant"):
        sweep_mod.load_sweep(tmp_path / "sw2.toml")
    (tmp_path / "sw3.toml").write_text('base = "base.toml"\n[grid]\nlink_sensor = [0.5]\n')
    with pytest.raises(ValueError, match=r"link_sensor: expected 0 \(motor-side position\) or 1 \(link encoder\), got 0.5"):
        sweep_mod.load_sweep(tmp_path / "sw3.toml")


# --- the sampled-data analysis against the simulator ------------------------------------

Q_HOLD = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0])
H_EXP1 = np.array([50, 50, 50, 20, 10, 5, 5.0])
H_EXP3 = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
DELAYED = gtc.Measurement(velocity="filtered_difference", velocity_cutoff=200.0, delay_ticks=1)


def _hold_run(joints, H, k, offset, duration):
    """The GTC holding Q_HOLD from Q_HOLD + offset on the elastic plant (the controller's own link
    model: what the per-joint analysis linearizes), one tick of delay, filtered-difference velocity."""
    robot = gtc.Robot.lwr4plus("identified")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # K = -H Omega is run on purpose
        ctrl = gtc.GTC(robot, K=k * H, Omega=30.0, H=H, allow_uncertified=k <= -30.0)
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold(Q_HOLD), duration=duration, q0=Q_HOLD + offset,
                      plant=gtc.PlantSpec(robot=robot, model="elastic", elastic=joints, measurement=DELAYED))
    return gtc.simulate(sc, raise_on_failure=False)


def _envelope_rate(t, e, t0, t1, window):  # noqa: D401
    """Slope of log max|e| over windows [1/s]."""
    starts = np.arange(t0, t1 - window / 2, window)
    peaks = [np.abs(e[(t >= a) & (t < a + window)]).max() for a in starts]
    return np.polyfit(starts + window / 2, np.log(peaks), 1)[0]


def _check(joints, H, k):
    """The analysis at Q_HOLD (the certificate warning of K = -H Omega silenced)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tuning.sampled_data_margin(gtc.Robot.lwr4plus("identified"), H, 30.0, 1e-3, K=k * H, plant="elastic",
                                          elastic=joints, delay_ticks=1, velocity="filtered_difference",
                                          velocity_cutoff=200.0, q=Q_HOLD, warn=False)


@pytest.mark.parametrize("k", [-25.0, 0.0, 10.0, 100.0])
def test_sampled_data_analysis_predicts_the_response_on_the_elastic_plant(k):
    # the paper's Exp. 1 gains, one tick of delay, the parameter table's joints (linear: no Coulomb
    # friction): the lifted per-joint loop started where the plant starts gives the simulated error
    robot = gtc.Robot.lwr4plus("identified")
    joints = gtc.ElasticJoints.lwr4plus(motor_friction=None)
    a = joints.arrays(7)
    M = np.diag(robot.mass_matrix(Q_HOLD))
    assert _check(joints, H_EXP1, k).stable
    d = 1e-2
    # the wrist (joints 6, 7: little coupling) closely; the arm within its coupling through M
    for j, tol in ((5, 0.01), (6, 0.01), (0, 0.06 if k <= 10 else 0.35), (3, 0.06 if k <= 10 else 0.35)):
        loop = tuning.elastic_joint_loop(
            M[j], M[j], (k + 30.0) * H_EXP1[j], H_EXP1[j], 30.0, 1e-3, K_J=a["stiffness"][j], B=a["motor_inertia"][j],
            D_J=a["damping"][j], B_theta=a["shaped_inertia"][j], D=a["torque_damping"][j], inner_steps=3,
            velocity="filtered_difference", velocity_cutoff=200.0, delay_ticks=1)
        # the plant's reset: q = theta = offset at rest, the last measurement and the delayed one = offset
        z = np.zeros(loop.A.shape[0])
        z[[0, 2, 6, 8]] = d
        linear = []
        for _ in range(1500):
            linear.append(z[0])
            z = loop.A @ z
        offset = np.zeros(7)
        offset[j] = d
        r = _hold_run(joints, H_EXP1, k, offset, 1.5)
        assert r.success
        assert np.abs(r.q[:, j] - Q_HOLD[j] - np.array(linear)).max() < tol * d, j


def test_sampled_data_analysis_predicts_the_growth_of_an_unstable_elastic_loop():
    # a torque loop that shapes the motor inertia down to B / 100: the paper's wrist gains at
    # 1 kHz with one tick of delay now see an effective inertia too small for them
    B = gtc.ElasticJoints.lwr4plus().arrays(7)["motor_inertia"]
    joints = gtc.ElasticJoints.lwr4plus(motor_friction=None, shaped_inertia=0.01 * B)
    check = _check(joints, H_EXP1, 10.0)
    assert not check.stable
    j = int(np.argmax(check.radius))
    assert check.rate[j] > 100.0
    r = _hold_run(joints, H_EXP1, 10.0, np.full(7, 1e-6), 0.3)
    assert not r.success and "runaway" in r.message  # it diverges as predicted
    e = r.q[:, j] - Q_HOLD[j]
    rate = _envelope_rate(r.t, e, 0.03, r.t[-1] - 0.01, 0.01)
    assert rate == pytest.approx(check.rate[j], rel=0.1)
    half = e[len(e) // 2:]
    spectrum = np.abs(np.fft.rfft(half * np.hanning(half.size)))
    f = np.fft.rfftfreq(half.size, 1e-3)[np.argmax(spectrum)]
    assert f == pytest.approx(check.frequency[j], rel=0.15)
    # the rigid-plant check with the same delay knows nothing of this
    rigid = tuning.sampled_data_margin(gtc.Robot.lwr4plus("identified", armature=0.01 * B), H_EXP1, 30.0, 1e-3, K=10 * H_EXP1,
                                       delay_ticks=1, samples=5, warn=False)
    assert rigid.radius[j] < check.radius[j]


def test_zero_stiffness_is_marginal_on_the_elastic_plant():
    # K = -H Omega: no position feedback, a pole at 1; the simulation keeps a deviation
    joints = gtc.ElasticJoints.lwr4plus(motor_friction=None)
    check = _check(joints, H_EXP3, -30.0)
    assert np.all(np.abs(check.radius - 1.0) < 1e-9)
    offset = np.zeros(7)
    offset[6] = 1e-2
    r = _hold_run(joints, H_EXP3, -30.0, offset, 1.0)
    assert r.success and abs(r.q[-1, 6] - Q_HOLD[6]) > 0.5e-2


def test_elastic_loop_analysis_has_the_rigid_limit():
    # K_J -> inf with a fast, well-damped torque loop: the joint is rigid with armature B_theta,
    # and the lifted loop's radius is the rigid zero-order-hold radius (tuning._zoh_radius)
    m, Bt, H, Om, dt = 1e-3, 0.05, 5.0, 30.0, 1e-3
    for delay in (0, 1):
        for kp in (0.1 * H * Om, H * Om, 10 * H * Om):
            K = 1e8
            loop = tuning.elastic_joint_loop(m, m + Bt, kp, H, Om, dt, K_J=K, B=4 * Bt, B_theta=Bt,
                                             D=2 * 0.7 * math.sqrt(K * Bt), inner_steps=200, position_sensor="link",
                                             torque_derivative="true", delay_ticks=delay)
            rigid = tuning._zoh_radius(m + Bt, kp, H + (m + Bt) * Om, dt, delay)
            assert loop.radius == pytest.approx(rigid, abs=2e-3), (delay, kp)


def test_paper_gains_on_the_elastic_lwr_with_one_tick_of_delay():
    # the question of issue 13, item 5: the paper's exact gains at 1 kHz, one tick of delay,
    # over the workspace (the analysis) and on the realistic plant (CAD links, friction, noise)
    ctrl = gtc.Robot.lwr4plus("identified")
    joints = gtc.ElasticJoints.lwr4plus()
    for H, ks in ((H_EXP1, (-25.0, 0.0, 10.0, 100.0)), (H_EXP3, (0.0, 100.0))):
        for k in ks:
            check = tuning.sampled_data_margin(ctrl, H, 30.0, 1e-3, K=k * H, plant="elastic", elastic=joints,
                                               plant_robot=gtc.Robot.lwr4plus("cad"), delay_ticks=1,
                                               velocity="filtered_difference", velocity_cutoff=200.0, samples=5, warn=False)
            assert check.stable, (k, check.radius)
    r = gtc.simulate(_exp1_scenario(duration=2.0, k=10.0, elastic=gtc.ElasticJoints.lwr4plus(torque_noise_std=0.05),
                                    friction=gtc.Friction(0.1, 0.1), torque_limits=True,
                                    measurement=gtc.Measurement(q_noise_std=2e-5, velocity="filtered_difference",
                                                                velocity_cutoff=200.0, delay_ticks=1)))
    assert r.success and r.metrics["max_q_err"] < 0.05


# --- commands -------------------------------------------------------------------------------


def test_gtc_gains_on_the_elastic_plant(capsys):
    import json

    import gtc.cli

    args = ["gains", "--K", "10H", "--Omega", "30", "--H", "50,50,50,20,10,5,5", "--delay-ticks", "1"]
    assert gtc.cli.main(args + ["--plant", "elastic", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    direct = tuning.sampled_data_margin(gtc.Robot.lwr4plus(), H_EXP1, 30.0, 1e-3, K=10 * H_EXP1, plant="elastic",
                                        elastic=gtc.ElasticJoints.lwr4plus(), delay_ticks=1, warn=False)
    np.testing.assert_allclose(info["sampled_data_radius"], direct.radius)
    assert info["plant"] == "elastic" and max(info["sampled_data_radius"]) < 1
    # the rigid plant with the same delay: the wrist past its limit
    assert gtc.cli.main(args + ["--json"]) == 0
    assert max(json.loads(capsys.readouterr().out)["sampled_data_radius"]) > 1
    assert gtc.cli.main(args + ["--plant", "elastic", "--robot", "panda"]) == 2
    assert "--plant elastic: the built-in elastic joints are the LWR IV+'s" in capsys.readouterr().err


def test_example_paper_gains_script_runs_and_agrees():
    import subprocess
    import sys

    res = subprocess.run([sys.executable, str(ROOT / "examples" / "elastic_paper_gains.py"), "--quick"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "analysis and simulation agree on every case" in res.stdout
    assert "diverged" not in res.stdout
    assert res.stdout.count(" stable ") + res.stdout.count(" marginal ") == 10


def test_elastic_benchmark_smoke_run():
    """benchmarks/elastic.py keeps working (no timing asserted)."""
    import subprocess
    import sys

    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "elastic.py"), "--quick"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "| elastic lwr4plus (cad) | trapezoidal |" in res.stdout and "ratio to floor" in res.stdout


def test_the_pre_run_warning_uses_the_elastic_loop_on_the_elastic_plant():
    """simulate()'s sampled-data warning: the paper's gains with one tick of delay are predicted
    unstable on the rigid plant without rotor inertia, but not on the elastic plant (its lifted
    loop decays, tuning.elastic_sampled_data_margin); a wrist gain far past it warns there too."""
    import warnings

    robot = gtc.Robot.lwr4plus("identified")
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    meas = gtc.Measurement(q_noise_std=0.0, velocity="filtered_difference", velocity_cutoff=200.0, delay_ticks=1)

    def scenario(H, model):
        plant = (gtc.PlantSpec(model="elastic", elastic=gtc.ElasticJoints.lwr4plus(), measurement=meas) if model == "elastic"
                 else gtc.PlantSpec(measurement=meas))
        return gtc.Scenario(robot=robot, controller=gtc.GTC(robot, K=0 * H, Omega=30.0, H=H), trajectory=gtc.Hold(np.zeros(7)),
                            duration=0.01, plant=plant, name=model)

    with pytest.warns(SampledDataWarning, match="zero-order-hold radius"):
        gtc.simulate(scenario(H, "rigid"), raise_on_failure=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SampledDataWarning)
        gtc.simulate(scenario(H, "elastic"))
    stiff_wrist = H.copy()
    stiff_wrist[6] = 3000.0  # the last joint (A6): the lifted loop's radius about 2 (1 diverges)
    with pytest.warns(SampledDataWarning, match="elastic plant .* on joint a6 the lifted loop's spectral radius is [1-9]"):
        gtc.simulate(scenario(stiff_wrist, "elastic"), raise_on_failure=False)


# issue 22: finer asked, coarsest given; no bound on work --------------------------------


def test_the_work_per_tick_is_estimated_and_bounded_before_the_run():
    from gtc.simulation.plant import MAX_STEPS_PER_TICK

    assert MAX_STEPS_PER_TICK == _core.MAX_STEPS_PER_TICK == 100000  # documented in elastic_plant.hpp and plant.py
    robot = gtc.Robot.lwr4plus("cad")
    table = gtc.ElasticJoints.lwr4plus()
    assert elastic_plant(robot, table).inner_steps * elastic_plant(robot, table).substeps == 18  # the default's work
    # a step bound far finer than the spring mode: the substep count (a double) used to overflow the int
    # (undefined behaviour: one substep, the coarsest); now the count it needs and the bound
    for omega, count in ((1e-12, r"5\d{12}"), (1e-6, r"5\d{6}")):
        with pytest.raises(ValueError, match=rf"^max_step_omega: {omega:g} \(h rho <= {omega:g} with omega_max = "
                                             rf"[\d.]+ rad/s, the stiffest spring mode of stiffness, motor_inertia and "
                                             rf"the link\) needs {count} substeps per torque-loop period, times 3 "
                                             rf"torque-loop periods \(torque_rate 3000 Hz, dt = 0.001 s\), is \d+ "
                                             rf"integrator steps per control period, more than the bound of 100000"):
            elastic_plant(robot, dataclasses.replace(table, max_step_omega=omega))
    with pytest.raises(ValueError, match=r"^torque_rate: 1000000000 Hz is 1000000 torque-loop periods per control period dt = "
                                         r"0.001 s, each at least one integrator step \(a forward dynamics\): more than "
                                         r"the bound of 100000 steps per control period"):
        elastic_plant(robot, dataclasses.replace(table, torque_rate=1e9))
    with pytest.raises(ValueError, match=r"^substeps: 40000 substeps per torque-loop period, times 3 torque-loop periods"):
        elastic_plant(robot, dataclasses.replace(table, substeps=40000))
    # simulate refuses before its sampled-data check or the run spend any time
    with pytest.raises(ValueError, match=r"^max_step_omega: 1e-12 "):
        gtc.simulate(_exp1_scenario(duration=0.002, elastic=dataclasses.replace(table, max_step_omega=1e-12)))
    with pytest.raises(ValueError, match=r"^torque_rate: 1000000000 Hz is 1000000 torque-loop periods"):
        gtc.simulate(_exp1_scenario(duration=0.002, elastic=dataclasses.replace(table, torque_rate=1e9)))


def test_counts_beyond_the_core_are_one_clear_error():
    # substeps = 2**40 used to reach nanobind as a C int (a signature dump)
    with pytest.raises(ValueError, match=r"^elastic.substeps: expected a whole number <= 100000 \(the work bound"):
        gtc.ElasticJoints.lwr4plus(substeps=2**40)
    with pytest.raises(ValueError, match=r"^elastic.encoder_counts: expected a whole number <= 9223372036854775807"):
        gtc.ElasticJoints.lwr4plus(encoder_counts=2**70)
    with pytest.raises(ValueError, match=r"^substeps: expected a whole number <= 100000 \(the work bound"):
        gtc.PlantSpec(substeps=2**40)
    with pytest.raises(ValueError, match=r"^elastic.substeps: expected a whole number >= 0, got 2.5"):
        gtc.ElasticJoints.lwr4plus(substeps=2.5)


def test_a_refused_torque_rate_is_shown_as_given():
    robot = gtc.Robot.lwr4plus("cad")
    # six digits made 999.9999 Hz read "1000 Hz (torque_rate * dt = 1)"
    with pytest.raises(ValueError, match=r"got 999\.9999 Hz \(torque_rate \* dt = 0\.9999999\d*\)"):
        elastic_plant(robot, gtc.ElasticJoints.lwr4plus(torque_rate=999.9999))
    with pytest.raises(ValueError, match=r"^torque_rate: .*got 999\.9999 Hz"):
        gtc.simulate(_exp1_scenario(duration=0.002, elastic=gtc.ElasticJoints.lwr4plus(torque_rate=999.9999)))


def test_stiffness_above_its_bound_is_refused_by_name(tmp_path):
    from gtc.simulation.plant import MAX_DAMPING, MAX_INERTIA, MAX_STIFFNESS

    assert MAX_STIFFNESS == MAX_DAMPING == 1e12 and MAX_INERTIA == 1e6
    # used to end in numpy's "Array must not contain infs or NaNs" in the sampled-data check
    with pytest.raises(ValueError, match=r"^elastic.stiffness: expected at most 1e\+12 Nm/rad .*got 1e\+30"):
        gtc.ElasticJoints.lwr4plus(stiffness=1e30)
    with pytest.raises(ValueError, match=r"^elastic.stiffness\[3\]: expected at most 1e\+12 Nm/rad .*got 1e\+30"):
        gtc.ElasticJoints.lwr4plus(stiffness=[1e4, 1e4, 1e4, 1e30, 1e4, 1e4, 1e4])
    # the same for the dampers and the inertias (numpy's errors in the analysis, an overflow of B / B_theta)
    for name, bound in (("damping", r"1e\+12 Nms/rad"), ("torque_damping", r"1e\+12 Nms/rad"),
                        ("motor_inertia", r"1e\+06 kg m\^2"), ("shaped_inertia", r"1e\+06 kg m\^2")):
        with pytest.raises(ValueError, match=rf"^elastic.{name}: expected at most {bound} .*got 1e\+300"):
            gtc.ElasticJoints.lwr4plus(**{name: 1e300})
    f = tmp_path / "s.toml"
    f.write_text(_scenario_text('[plant]\nmodel = "elastic"\n[plant.elastic]\nstiffness_scale = 1e20\n'))
    with pytest.raises(ScenarioFileError, match=r"plant.elastic.stiffness_scale: elastic.stiffness\[0\]: expected at most 1e\+12"):
        load_scenario(f)
    # the bounds themselves are accepted, checked (the sampled-data analysis stays finite) and run
    # (substeps fixed: the automatic count would exceed the work bound)
    for joints, tracks in ((gtc.ElasticJoints.lwr4plus(stiffness=MAX_STIFFNESS, substeps=1), True),
                           (gtc.ElasticJoints.lwr4plus(damping=MAX_DAMPING, torque_damping=MAX_DAMPING, substeps=1), False)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SampledDataWarning)
            r = gtc.simulate(_exp1_scenario(duration=0.003, elastic=joints), raise_on_failure=False)
        # a run, not numpy's "infs or NaNs": the stiff spring tracks, the dampers may destabilize the torque loop
        if tracks:
            assert r.success and np.all(np.isfinite(r.q))
        else:
            assert r.success or r.message.startswith(("runaway error", "non-finite state")), r.message


def test_scenario_file_lwr_joint_values_only_on_the_lwr(tmp_path):
    # [plant.elastic] with the default base on a 7-joint arm that is not the LWR took the LWR's values
    text = _scenario_text('[plant]\nmodel = "elastic"\nrobot = { model = "panda" }\n[plant.elastic]\ntorque_noise_std = 0.05\n')
    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(ScenarioFileError, match=r"plant.elastic.base: 'lwr4plus' \(the default\) holds the LWR IV\+'s joint "
                                                r"values, the plant's arm is 'panda' \(7 joints\): use base = \"none\""):
        load_scenario(f)
    f.write_text(text.replace("[plant.elastic]\n", '[plant.elastic]\nbase = "lwr4plus"\n'))
    with pytest.raises(ScenarioFileError, match=r"plant.elastic.base: 'lwr4plus' \(given\) holds"):
        load_scenario(f)
    # base = "none" with the values: accepted, as in the Python API
    f.write_text(text.replace("[plant.elastic]\n", '[plant.elastic]\nbase = "none"\nstiffness = 1e4\nmotor_inertia = 1.0\n'))
    sc = load_scenario(f)
    assert np.all(np.asarray(sc.plant.elastic.stiffness) == 1e4) and sc.plant.robot.name == "panda"
