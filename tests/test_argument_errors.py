"""Bad arguments get one clear error naming the argument (issue 12 item 11).

Deterministic regressions for what tests/test_fuzz.py found, one block per root
cause in the shared validation mechanism:

- the binding's state arguments (VectorArg): None and non-real values reach the
  check that names the argument, instead of nanobind's signature dump or numpy
  silently dropping an imaginary part;
- URDF inertial values M(q) cannot hold (1e300) are refused at load, naming the link;
- gains, scalars and vectors of the Python layer go through gtc._checks, which
  names the argument for strings, None, bools and complex values;
- Scenario, Friction, Measurement, Step check their fields when built;
- gtc.tuning checks finiteness, sizes and overflow, naming the arguments involved.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import gtc
from conftest import two_link_urdf
from gtc import tuning

LWR = gtc.Robot.lwr4plus()
N = LWR.nv
Q = np.array([0.1, 0.6, -0.2, -1.2, 0.3, 0.8, 0.1])


def names(message: str, name: str) -> bool:
    """`name` appears in the message as a word of its own (K[0], 'K', K: ...)."""
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", message) is not None


def refused(call, name: str, error=(ValueError, TypeError)) -> str:
    """call() raises `error` with a message naming `name` and not nanobind's dump."""
    with pytest.raises(error) as info:
        call()
    msg = str(info.value)
    assert "incompatible function arguments" not in msg, msg
    assert names(msg, name), f"the error does not name {name!r}: {msg}"
    return msg


def task_gtc(**gains):
    g = dict(K=500.0, Omega=10.0, H=5.0)
    g.update(gains)
    return gtc.TaskGTC(LWR, frame="lwr_link_7", orientation=True, joints=["e1"], **g)


# the binding's state arguments ---------------------------------------------------------

GTC = gtc.GTC(LWR, K=100.0, Omega=10.0, H=5.0)
STATE = dict(q=Q, qd=np.zeros(N), q_des=Q + 0.01, qd_des=np.zeros(N), qdd_des=np.zeros(N))


@pytest.mark.parametrize("name", sorted(STATE))
def test_none_state_argument_names_it(name):
    msg = refused(lambda: GTC.torque(**dict(STATE, **{name: None})), name)
    assert f"shape ({N},)" in msg and "None" in msg


def test_none_state_argument_of_every_binding():
    ct = gtc.ComputedTorque(LWR, Kp=100.0, Kd=20.0)
    obs = gtc.MomentumObserver(LWR, gain=25.0, dt=1e-3)
    obs.reset(Q, np.zeros(N))
    task = task_gtc()
    x, xd = task.task_state(Q, np.zeros(N))
    refused(lambda: LWR.mass_matrix(None), "q")
    refused(lambda: LWR.inverse_dynamics(Q, np.zeros(N), None), "qdd")
    refused(lambda: LWR.forward_dynamics(Q, None, np.zeros(N)), "qd")
    refused(lambda: LWR.passivity_torque(Q, Q, None, Q), "qd_ref")
    refused(lambda: GTC.torque_and_internals(**dict(STATE, qd_des=None)), "qd_des")
    refused(lambda: ct.torque(**dict(STATE, q_des=None)), "q_des")
    refused(lambda: obs.update(Q, np.zeros(N), None), "tau")
    refused(lambda: task.torque(Q, np.zeros(N), x, None, np.zeros(N)), "xd_des")
    refused(lambda: task.task_state(None, np.zeros(N)), "q")


def test_complex_or_text_state_argument_is_refused_not_truncated():
    # numpy's float conversion would drop the imaginary part (a warning only)
    refused(lambda: GTC.torque(**dict(STATE, q=Q.astype(complex) + 1j)), "q")
    refused(lambda: LWR.gravity(np.array(["0.1"] * N)), "q")


# URDF inertial values -------------------------------------------------------------------


@pytest.mark.parametrize("c, m", [("1e300", "2.0"), ("1e200", "2.0"), ("0.15", "1e300")])
def test_urdf_inertial_values_beyond_what_M_holds_are_refused(c, m):
    # such a model loaded, and M(q) came out NaN
    for physical in ("check", "ignore"):  # not a physical-consistency question: no opt-out
        msg = refused(lambda: gtc.Robot.from_urdf(two_link_urdf(c1=c, m1=m), physical=physical), "l1", gtc.ModelError)
        assert "mass" in msg and "origin" in msg


def test_urdf_zero_joint_axis_is_refused():
    # it loaded, with a singular M(q)
    xml = two_link_urdf().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>')
    msg = refused(lambda: gtc.Robot.from_urdf(xml), "j1", gtc.ModelError)
    assert "axis" in msg


def test_urdf_negative_effort_is_refused_naming_the_joint():
    # Pinocchio's own error named no joint
    xml = two_link_urdf().replace('effort="100"', 'effort="-1"')
    msg = refused(lambda: gtc.Robot.from_urdf(xml), "j1", gtc.ModelError)
    assert "effort" in msg


def test_urdf_inertial_values_of_an_arm_load():
    # the check leaves ordinary values alone: M(q) as Pinocchio's own crba gives it
    import pinocchio as pin

    xml = two_link_urdf()
    q = np.array([0.3, -0.4])
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    M_pin = pin.crba(model, data, q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    assert np.allclose(gtc.Robot.from_urdf(xml).mass_matrix(q), M_pin, rtol=1e-12, atol=1e-14)


# gains and scalars of the Python layer --------------------------------------------------


def test_string_gains_name_their_argument():
    refused(lambda: gtc.GTC(LWR, K=10.0, Omega=10.0, H=gtc.InertiaScaled("abc")), "alpha")
    refused(lambda: gtc.GTC(LWR, K=10.0, Omega=10.0, H=gtc.InertiaScaled(2.0, "abc")), "beta")
    refused(lambda: gtc.MomentumObserver(LWR, gain="abc", dt=1e-3), "gain")
    refused(lambda: gtc.MomentumObserver(LWR, gain=25.0, dt="abc"), "dt")
    refused(lambda: tuning.design_stiffness(3000.0, "abc", 30.0), "H")
    for which in ("K", "Omega", "H"):
        refused(lambda: task_gtc(**{which: "abc"}), which)
        refused(lambda: task_gtc(**{which: None}), which)


@pytest.mark.parametrize("which, core_name", [("K", "K_x"), ("Omega", "Omega_x"), ("H", "H_x")])
def test_task_gain_errors_name_the_argument_and_the_paper_symbol(which, core_name):
    msg = refused(lambda: task_gtc(**{which: -1.0}), which)
    assert names(msg, core_name), msg


def test_complex_or_bool_gain_is_refused_not_truncated():
    refused(lambda: gtc.GTC(LWR, K=np.full(N, 10.0 + 1j), Omega=10.0, H=5.0), "K")
    refused(lambda: gtc.PDGravity(LWR, K=100.0, D=True), "D")


# scenario fields ------------------------------------------------------------------------


def scenario(**changes):
    H = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
    kw = dict(robot=LWR, controller=gtc.GTC(LWR, K=10 * H, Omega=30.0, H=H), trajectory=gtc.Hold(Q), duration=0.01)
    kw.update(changes)
    return gtc.Scenario(**kw)


@pytest.mark.parametrize("field, value", [("dt", "abc"), ("dt", True), ("duration", None), ("qd0", ""),
                                          ("q0", np.zeros(N + 1)), ("observer_gain", -1.0),
                                          ("observer_gain", "abc"), ("observer_gain", 1e300), ("max_error", "abc")])
def test_scenario_fields_are_named(field, value):
    # a run of several periods, so that dt = True (1 s) is not caught by duration < dt
    refused(lambda: scenario(**{"duration": 5.0, field: value}), field)


def test_plant_parts_check_their_fields():
    refused(lambda: gtc.Friction(velocity_scale=-1.0), "velocity_scale")
    refused(lambda: gtc.Friction(velocity_scale="abc"), "velocity_scale")
    refused(lambda: gtc.Friction(viscous="abc"), "viscous")
    refused(lambda: gtc.Friction(coulomb=math.nan), "coulomb")
    refused(lambda: gtc.Measurement(delay_ticks="abc"), "delay_ticks")
    refused(lambda: gtc.Measurement(q_noise_std=None), "q_noise_std")
    refused(lambda: gtc.PlantSpec(mass_scale="abc"), "mass_scale")
    refused(lambda: gtc.PlantSpec(torque_limits="abc"), "torque_limits")
    refused(lambda: gtc.PlantSpec(torque_limits=0.0), "torque_limits")  # the core said torque_limit[0]


def test_step_checks_its_fields():
    refused(lambda: gtc.Step(joint=np.zeros(N), value=5.0), "joint")
    refused(lambda: gtc.Step(joint="a2", value="abc"), "value")
    refused(lambda: gtc.Step(joint="a2", value=math.inf), "value")
    # and a valid one gives its profile: value [Nm] on its joint for t_start <= t < t_end
    from gtc.simulation.disturbances import joint_torque_table

    t = np.arange(10) * 1e-3
    table = joint_torque_table(LWR, [gtc.Step(joint="a2", value=5.0, t_start=0.002, t_end=0.006)], t)
    expected = np.zeros((10, N))
    expected[2:6, 1] = 5.0
    assert np.array_equal(table, expected)


# tuning ---------------------------------------------------------------------------------


def test_contact_stiffness_refuses_nan_and_overflow():
    refused(lambda: tuning.contact_stiffness(np.full(N, math.nan), 15.0, 30.0), "K")
    refused(lambda: tuning.contact_stiffness(100.0, np.full(N, 1e308), 30.0), "H")


def test_static_deflection_blames_the_argument_of_the_wrong_size():
    msg = refused(lambda: tuning.static_deflection(np.ones(N + 1), 15.0, 30.0, np.ones(N)), "K")
    assert names(msg, "tau_ext")  # the sizes that disagree, both named
    refused(lambda: tuning.static_deflection(100.0, 15.0, 30.0, "abc"), "tau_ext")
    # no static equilibrium without K_eff > 0 (gamma > -1)
    refused(lambda: tuning.static_deflection(-450.0, 15.0, 30.0, np.ones(N)), "K")


def test_static_deflection_of_scalar_gains_is_per_joint():
    # scalars broadcast to the size of tau_ext: q = tau_ext / (K + H Omega) joint by joint
    tau = np.linspace(-5.0, 5.0, N)
    assert np.allclose(tuning.static_deflection(100.0, 15.0, 30.0, tau), tau / (100.0 + 15.0 * 30.0), rtol=1e-14)


def test_sampled_data_margin_checks_dt_K_and_delay():
    H = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
    call = lambda **kw: tuning.sampled_data_margin(LWR, H, 30.0, kw.pop("dt", 1e-3), samples=3, warn=False, **kw)
    refused(lambda: call(dt=1e-3 + 1j), "dt")
    refused(lambda: call(K=math.inf), "K")
    refused(lambda: call(delay_ticks=-1), "delay_ticks")


def test_convergence_rate_with_infinite_K_names_K():
    refused(lambda: tuning.convergence_rate(LWR, np.full(N, math.inf), 30.0, 15.0, samples=3), "K")
    # a huge but finite K gives the rate of (19) without overflow: 2 min(K Omega) / max(K)
    c = tuning.convergence_rate(LWR, np.full(N, 1e308), 30.0, 15.0, samples=3)
    assert c.rate_q == pytest.approx(2 * 30.0)


def test_sampled_data_margin_overflow_names_dt():
    # dt = 1e300 s overflowed dt^2 inside the radius: numpy's LinAlgError named nothing
    refused(lambda: tuning.sampled_data_margin(LWR, 15.0, 30.0, 1e300, samples=3, warn=False), "dt")


# internals and trajectories -------------------------------------------------------------


def test_internals_overflow_is_an_error_naming_the_input():
    # Slotine-Li at q[6] = 1e154: tau and V finite, V* = V + q_err^T H Omega q_err overflowed to inf silently
    ctrl = gtc.SlotineLi(LWR, Omega=10.0, H=5.0)
    q = Q.copy()
    q[6] = 1e154
    msg = refused(lambda: ctrl.torque_and_internals(q, np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N)), "q",
                  gtc.NonFiniteResultError)
    assert "not finite" in msg


def test_hold_and_delay_name_their_fields():
    refused(lambda: gtc.Hold("abc"), "q")
    refused(lambda: gtc.Hold(np.array([object()] * N)), "q")
    # a Hold of the wrong size: the scenario names the trajectory and its q
    msg = refused(lambda: scenario(trajectory=gtc.Hold(np.zeros(N + 1))), "trajectory")
    assert names(msg, "q"), msg
    # beyond the core's int (it ended in numpy's "Maximum allowed dimension exceeded")
    refused(lambda: gtc.Measurement(delay_ticks=1e300), "delay_ticks")


def test_perturbed_plant_model_names_the_perturbation():
    # mass_scale = 1e300 gave links the URDF check refuses: the error named a link only
    sc = scenario(plant=gtc.PlantSpec(mass_scale=1e300))
    msg = refused(lambda: gtc.simulate(sc, raise_on_failure=False), "mass_scale")
    assert "lwr_link" in msg  # and the link the check refused


def test_static_deflection_of_huge_gains_solves_or_names_them():
    # K = 1e308 made eigvalsh fail to converge (LinAlgError, nothing named): the deflection
    # is K_eff^-1 tau_ext, about tau_ext / K here
    tau = np.ones(N)
    q = tuning.static_deflection(np.full(N, 1e308), 15.0, 30.0, tau)
    assert np.allclose(q * 1e308, tau, rtol=1e-12)


def test_regressor_flags_take_only_a_bool():
    """passivity_regressor(..., armature="no") added the armature columns (a truthy string)."""
    r = gtc.Robot.lwr4plus()
    z = np.zeros(7)
    for name in ("armature", "friction"):
        for bad in ("no", 1, None, np.array([True])):
            with pytest.raises(ValueError, match=rf"^{name}: expected True or False, got "):
                r.passivity_regressor(z, z, z, z, **{name: bad})
            with pytest.raises(ValueError, match=rf"^{name}: expected True or False, got "):
                r.inertial_parameters(**{name: bad})
    assert r.passivity_regressor(z, z, z, z, armature=np.True_).shape == (7, 77)
    refused(lambda: r.passivity_regressor(z, z, z, z, friction=True, coulomb_velocity="x"), "coulomb_velocity")


def test_elastic_sampled_data_check_names_dt_and_its_gains():
    """dt="fast" ended in numpy's isfinite TypeError, a NaN K or Omega in LinAlgError."""
    r = gtc.Robot.lwr4plus()
    call = lambda **kw: tuning.elastic_sampled_data_margin(r, kw.pop("H", 5.0), kw.pop("Omega", 30.0), kw.pop("dt", 1e-3),
                                                           gtc.ElasticJoints.lwr4plus(), samples=0, warn=False, **kw)
    assert call().radius.size == 7
    assert refused(lambda: call(dt="fast"), "dt") == "dt: expected a real number, got 'fast'"
    refused(lambda: call(K=math.nan), "K")
    refused(lambda: call(Omega=math.nan), "Omega")
    refused(lambda: call(q=[0.0] * 6), "q")
    refused(lambda: call(delay_ticks="1"), "delay_ticks")
    refused(lambda: call(velocity=3), "velocity")


def test_whole_numbers_mention_the_cores_int_only_for_its_bound():
    from gtc import _checks

    assert "32-bit" in refused(lambda: _checks.whole("x", 2**40), "x")
    # convergence_rate's sampling is bounded (0 samples crashed, 10**9 ran for hours)
    for samples in (0, 10**9):
        assert refused(lambda: tuning.convergence_rate(gtc.Robot.lwr4plus(), 100.0, 30.0, 10.0, samples=samples), "samples") == \
            f"samples: expected a whole number >= 1 and <= 100000, got {samples}"
