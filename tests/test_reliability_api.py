"""Issue 12, the API's share: out= buffers, impossible models, threads, pickling,
non-finite results and messages that name the user's argument.

Each test here fails on the code before the fix (see the report of branch r2-api)."""

from __future__ import annotations

import copy
import json
import pickle
import re
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gtc
from gtc import tuning
from gtc.models import lwr4plus

from conftest import build_pair

# the identified LWR says once that six of its links are not physical: expected here
pytestmark = pytest.mark.filterwarnings("ignore:.*not physically consistent")

ROOT = Path(__file__).resolve().parents[1]
H7 = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
ARMATURE = [0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005]


@pytest.fixture(scope="module")
def lwr():
    return build_pair("lwr4plus")


def _state(rng, n):
    q = rng.uniform(-1, 1, n)
    return q, rng.uniform(-1, 1, n), q + rng.uniform(-0.05, 0.05, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)


def _pin_terms(model, q, qd):
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    C = pin.computeCoriolisMatrix(model, data, q, qd)
    g = pin.computeGeneralizedGravity(model, data, q)
    return M, C, g


# item 2: out= is filled, or refused naming out ---------------------------------

def _out_calls(pair):
    """Every out= of the API as (name, call(out), independent reference value)."""
    robot, model = pair.robot, pair.model
    n = robot.nv
    rng = np.random.default_rng(7)
    q, qd, q_des, qd_des, qdd_des = _state(rng, n)
    qdd = rng.uniform(-1, 1, n)
    data = model.createData()
    M, C, g = _pin_terms(model, q, qd)
    K, Omega = 100 * H7, 30.0
    ctrl = gtc.GTC(robot, K=K, Omega=Omega, H=H7)
    e, ed = q - q_des, qd - qd_des
    qd_ref, qdd_ref = qd_des - Omega * e, qdd_des - Omega * ed
    gtc_ref = M @ qdd_ref + C @ qd_ref + g - K * e - H7 * (qd - qd_ref)
    Kp, Kd = np.full(n, 400.0), np.full(n, 40.0)
    ct = gtc.ComputedTorque(robot, Kp=Kp, Kd=Kd)
    pdg = gtc.PDGravity(robot, K=K, D=H7)
    pdp = gtc.PDPlus(robot, K=K, D=H7)
    task = gtc.TaskGTC(robot, frame="lwr_link_7", orientation=True, joints=["e1"], K=np.full(7, 100.0),
                       Omega=np.full(7, 10.0), H=np.full(7, 5.0))
    x, xd = task.task_state(q, qd)
    return [
        ("Robot.gravity", lambda out: robot.gravity(q, out=out), pin.computeGeneralizedGravity(model, data, q)),
        ("Robot.inverse_dynamics", lambda out: robot.inverse_dynamics(q, qd, qdd, out=out), pin.rnea(model, data, q, qd, qdd)),
        ("Robot.forward_dynamics", lambda out: robot.forward_dynamics(q, qd, g, out=out), pin.aba(model, data, q, qd, g)),
        ("Robot.passivity_torque", lambda out: robot.passivity_torque(q, qd, qd_des, qdd, out=out), M @ qdd + C @ qd_des + g),
        ("GTC.torque", lambda out: ctrl.torque(q, qd, q_des, qd_des, qdd_des, out=out), gtc_ref),
        ("PDPlus.torque", lambda out: pdp.torque(q, qd, q_des, qd_des, qdd_des, out=out),
         M @ qdd_des + C @ qd_des + g - K * e - H7 * ed),
        ("ComputedTorque.torque", lambda out: ct.torque(q, qd, q_des, qd_des, qdd_des, out=out),
         pin.rnea(model, data, q, qd, qdd_des - Kd * ed - Kp * e)),
        ("PDGravity.torque", lambda out: pdg.torque(q, qd, q_des, qd_des, qdd_des, out=out), g - K * e - H7 * ed),
        ("TaskGTC.torque", lambda out: task.torque(q, qd, x + 0.01, xd, np.zeros(7), out=out), None),
    ]


def _read_only(n):
    a = np.zeros(n)
    a.setflags(write=False)
    return a


BAD_OUTS = [
    ("float32", lambda n: np.zeros(n, np.float32), "a float32 array of shape (7,)"),
    ("int64", lambda n: np.zeros(n, np.int64), "an int64 array of shape (7,)"),
    ("strided", lambda n: np.zeros(2 * n)[::2], "a non-contiguous float64 array of shape (7,)"),
    ("read-only", _read_only, "a read-only float64 array of shape (7,)"),
    ("2-D", lambda n: np.zeros((n, 1)), "a float64 array of shape (7, 1)"),
    ("list", lambda n: [0.0] * n, "an object of type list"),
]


def test_out_is_filled_in_place_with_the_right_values(lwr):
    for name, call, reference in _out_calls(lwr):
        out = np.full(7, np.nan)
        res = call(out)
        assert res is out, name
        assert np.all(np.isfinite(out)), name
        if reference is not None:
            np.testing.assert_allclose(out, reference, rtol=1e-10, atol=1e-9, err_msg=name)
        else:
            np.testing.assert_array_equal(out, call(None), err_msg=name)


@pytest.mark.parametrize("kind, make, described", BAD_OUTS, ids=[b[0] for b in BAD_OUTS])
def test_an_out_that_cannot_be_filled_is_refused_naming_out(lwr, kind, make, described):
    for name, call, _ in _out_calls(lwr):
        out = make(7)
        before = np.array(out, dtype=float, copy=True)
        expected = "out: expected a writable C-contiguous float64 array of shape (7,), got " + described
        with pytest.raises(TypeError, match=re.escape(expected)):
            call(out)
        np.testing.assert_array_equal(np.asarray(out, dtype=float), before, err_msg=name)


def test_an_out_of_the_wrong_length_is_a_value_error(lwr):
    for name, call, _ in _out_calls(lwr):
        with pytest.raises(ValueError, match=r"out: expected shape \(7,\), got \(6,\)"):
            call(np.zeros(6))


def test_refused_arguments_are_released(lwr):
    # a buffer the binding kept by mistake would hold a reference to the array
    robot = lwr.robot
    out, q, good = np.zeros(6), np.zeros(7), np.zeros(7)
    q[2] = np.inf
    refs = [sys.getrefcount(a) for a in (out, q, good)]
    with pytest.raises(ValueError, match="out: expected shape"):
        robot.inverse_dynamics(good, good, good, out=out)
    with pytest.raises(ValueError, match=r"q\[2\]: expected a finite value"):
        robot.gravity(q, out=good)
    with pytest.raises(TypeError, match="out: expected"):
        robot.gravity(good, out=q[::2])
    robot.gravity(good, out=good)
    assert [sys.getrefcount(a) for a in (out, q, good)] == refs


def test_state_arguments_are_converted_or_refused_by_name(lwr):
    robot, model = lwr.robot, lwr.model
    ctrl = gtc.GTC(robot, K=100 * H7, Omega=30.0, H=H7)
    q = np.linspace(-0.5, 0.5, 7)
    z = np.zeros(7)
    # lists, float32, strided: converted, same values as float64
    strided = np.zeros(14)
    strided[::2] = q
    for qq in (q.tolist(), q.astype(np.float32).astype(np.float64), strided[::2]):
        np.testing.assert_allclose(robot.gravity(qq), pin.computeGeneralizedGravity(model, model.createData(), q), atol=1e-12)
    with pytest.raises(ValueError, match=r"q_des: expected an array of 7 numbers, got 'abc'"):
        ctrl.torque(z, z, "abc", z, z)
    with pytest.raises(ValueError, match=r"qd: expected shape \(7,\), got \(2, 7\)"):
        ctrl.torque(z, np.zeros((2, 7)), z, z, z)
    with pytest.raises(ValueError, match=r"qdd_des\[3\]: expected a finite value, got nan"):
        ctrl.torque(z, z, z, z, np.where(np.arange(7) == 3, np.nan, 0.0))


# item 7: non-finite results, messages naming the user's argument -----------------

def test_a_finite_input_with_a_non_finite_torque_raises(lwr):
    robot = lwr.robot
    z = np.zeros(7)
    huge = np.full(7, 1e308)
    ctrl = gtc.GTC(robot, K=100 * H7, Omega=30.0, H=H7)
    assert issubclass(gtc.NonFiniteResultError, ValueError)
    message = r"torque: the result is not finite although every input is; the largest input is q\[0\] = 1e\+308"
    with pytest.raises(gtc.NonFiniteResultError, match=message):
        ctrl.torque(huge, z, z, z, z)
    with pytest.raises(gtc.NonFiniteResultError, match=message):
        ctrl.torque_and_internals(huge, z, z, z, z)
    with pytest.raises(gtc.NonFiniteResultError, match=message):
        gtc.PDPlus(robot, K=100 * H7, D=H7).torque(huge, z, z, z, z)
    with pytest.raises(gtc.NonFiniteResultError, match=message):
        gtc.ComputedTorque(robot, Kp=100.0, Kd=20.0).torque(huge, z, z, z, z)
    with pytest.raises(gtc.NonFiniteResultError, match=message):
        gtc.PDGravity(robot, K=100.0, D=20.0).torque(huge, z, z, z, z)
    task = gtc.TaskGTC(robot, frame="lwr_link_7", orientation=True, joints=["e1"], K=100.0, Omega=10.0, H=5.0)
    with pytest.raises(gtc.NonFiniteResultError, match=r"the largest input is x_des\[0\] = 1e\+308"):
        task.torque(z + 0.3, z, huge, z, z)
    # the dynamics calls name their output entry
    fast = np.full(7, 1e200)
    with pytest.raises(gtc.NonFiniteResultError, match=r"inverse_dynamics: the result is not finite although every input is \(tau\[\d\] = -?(inf|nan)\)"):
        robot.inverse_dynamics(z + 0.3, fast, z)
    with pytest.raises(gtc.NonFiniteResultError, match=r"passivity_torque: .*the largest input is q[d_ref]*\[\d\] = 1e\+200"):
        robot.passivity_torque(z + 0.3, fast, fast, z)
    with pytest.raises(gtc.NonFiniteResultError, match=r"forward_dynamics: the result is not finite"):
        robot.forward_dynamics(z + 0.3, fast, z)
    with pytest.raises(gtc.NonFiniteResultError, match=r"coriolis_matrix: the result is not finite .*\(C\[\d, \d\] = -?(inf|nan)\)"):
        robot.coriolis_matrix(z + 0.3, huge)


def test_the_observer_keeps_its_state_on_a_non_finite_result(lwr):
    robot = lwr.robot
    obs = gtc.MomentumObserver(robot, gain=25.0, dt=1e-3)
    q, qd = np.full(7, 0.3), np.full(7, 0.1)
    obs.reset(q, qd)
    first = obs.update(q, qd, np.ones(7))
    with pytest.raises(gtc.NonFiniteResultError, match=r"update: the result is not finite .*the largest input is qd\[0\] = 1e\+200"):
        obs.update(q, np.full(7, 1e200), np.ones(7))
    np.testing.assert_array_equal(obs.estimate, first)
    # the next tick continues from the kept state: the same as an observer that never saw the bad call
    twin = gtc.MomentumObserver(robot, gain=25.0, dt=1e-3)
    twin.reset(q, qd)
    twin.update(q, qd, np.ones(7))
    np.testing.assert_array_equal(obs.update(q, qd, np.ones(7)), twin.update(q, qd, np.ones(7)))


def test_gain_messages_name_the_users_argument(lwr):
    robot = lwr.robot
    with pytest.raises(ValueError, match=r"^K: expected a scalar or shape \(7,\) of numbers \(the diagonal\), got 'abc'$"):
        gtc.GTC(robot, K="abc", Omega=30.0, H=H7)
    with pytest.raises(ValueError, match=r"^Omega: expected .* got \[1, 'x'\]$"):
        gtc.GTC(robot, K=1.0, Omega=[1, "x"], H=H7)
    with pytest.raises(ValueError, match=r"^Omega\[0\]: expected > 0 for Slotine-Li \(K = 0: Omega positive definite, eq. 6\), got 0$"):
        gtc.SlotineLi(robot, Omega=0, H=H7)
    with pytest.raises(ValueError, match=r"^Omega\[2\]: expected > 0 for Slotine-Li"):
        gtc.SlotineLi(robot, Omega=[30, 30, -1, 30, 30, 30, 30], H=H7)
    slc = gtc.SlotineLi(robot, Omega=30.0, H=H7)
    with pytest.raises(ValueError, match=r"^Omega\[0\]: expected > 0 for Slotine-Li"):
        slc.set_gains(Omega=0.0)
    assert np.all(slc.Omega == 30.0)
    with pytest.raises(ValueError, match=r"^Kp: expected .* got 'fast'$"):
        gtc.ComputedTorque(robot, Kp="fast", Kd=1.0)
    # a beta function that returns NaN is refused, not taken for "beta unchanged"
    odd = gtc.GTC(robot, K=10.0, Omega=10.0, H=gtc.InertiaScaled(10.0, lambda t: np.nan if t > 0.5 else 1.0))
    z = np.zeros(7)
    odd.torque(z, z, z, z, z, t=0.1)
    with pytest.raises(ValueError, match=r"beta: expected a finite value >= 0 .*got nan at t = 0.7"):
        odd.torque(z, z, z, z, z, t=0.7)


# item 3: impossible models are refused, and never certified --------------------

def _chain(bad: dict) -> str:
    """A 3-joint serial arm; `bad` replaces link l2's mass and inertia tensor."""
    links = {
        "l1": (2.0, (0.02, 0.03, 0.025, 0.001, 0.002, -0.001)),
        "l2": (1.5, (0.01, 0.02, 0.02, 0.0, 0.001, 0.0)),
        "l3": (0.8, (0.004, 0.005, 0.003, 0.0, 0.0, 0.0005)),
    }
    links["l2"] = (bad.get("mass", links["l2"][0]), bad.get("inertia", links["l2"][1]))
    xml = ['<robot name="chain"><link name="base"/>']
    for name, (m, (ixx, iyy, izz, ixy, ixz, iyz)) in links.items():
        xml.append(f'<link name="{name}"><inertial><origin xyz="0.1 0.02 0.1"/><mass value="{m!r}"/>'
                   f'<inertia ixx="{ixx!r}" iyy="{iyy!r}" izz="{izz!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyz="{iyz!r}"/></inertial></link>')
    for k, (parent, child) in enumerate((("base", "l1"), ("l1", "l2"), ("l2", "l3"))):
        axis = "0 0 1" if k == 0 else "0 1 0"
        xml.append(f'<joint name="j{k + 1}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                   f'<origin xyz="0 0 0.3"/><axis xyz="{axis}"/><limit lower="-2" upper="2" effort="50" velocity="2"/></joint>')
    return "".join(xml) + "</robot>"


def _rotated(principal, angle=0.4):
    """A tensor with the given principal moments, not aligned with the axes."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    I = R @ np.diag(principal) @ R.T
    return tuple(float(x) for x in (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))


PLANTED = [
    ("negative mass", {"mass": -1.0}, "mass > 0", r"mass = -1 kg"),
    ("negative definite tensor", {"inertia": (-0.1, -0.2, -0.3, 0.0, 0.0, 0.0)}, "rotational inertia positive definite",
     r"principal moments of inertia about the CoM \(-0\.3, -0\.2, -0\.1\) kg m\^2"),
    ("triangle inequality", {"inertia": _rotated([0.01, 0.02, 0.05])}, "triangle inequality I1 + I2 > I3",
     r"principal moments of inertia about the CoM \(0\.01, 0\.02, 0\.05\) kg m\^2"),
]


@pytest.mark.parametrize("label, bad, condition, values", PLANTED, ids=[p[0] for p in PLANTED])
def test_a_physically_inconsistent_link_is_refused_naming_link_values_and_condition(label, bad, condition, values):
    xml = _chain(bad)
    with pytest.raises(gtc.ModelError, match=rf"not physically consistent: link 'l2' violates {re.escape(condition)}: .*{values}"):
        gtc.Robot.from_urdf(xml)
    robot = gtc.Robot.from_urdf(xml, physical="ignore")
    assert [(v.link, v.condition) for v in robot.physical_violations] == [("l2", condition)]
    # the reported moments are the tensor's eigenvalues (numpy, independently)
    ixx, iyy, izz, ixy, ixz, iyz = bad.get("inertia", (0.01, 0.02, 0.02, 0.0, 0.001, 0.0))
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    np.testing.assert_allclose(robot.physical_violations[0].principal_moments, np.linalg.eigvalsh(I), atol=1e-12)
    with pytest.warns(gtc.PhysicalConsistencyWarning, match=rf"chain-{re.escape(label)}: 1 link\(s\) not physically consistent: l2 \({re.escape(condition)}\)"):
        gtc.Robot.from_urdf(xml.replace('name="chain"', f'name="chain-{label}"'), physical="warn")
    assert gtc.Robot.from_urdf(_chain({})).physical_violations == ()


@pytest.mark.parametrize("bad", [{"mass": -1.0}, {"inertia": (-0.1, -0.2, -0.3, 0.0, 0.0, 0.0)}], ids=["mass -1", "negative definite"])
def test_no_certificate_for_a_model_whose_mass_matrix_is_not_positive_definite(bad):
    robot = gtc.Robot.from_urdf(_chain(bad), physical="ignore")
    H = np.full(3, 5.0)
    # the model really is impossible: M(q) has a negative eigenvalue (numpy)
    lam = min(np.linalg.eigvalsh(robot.mass_matrix(q))[0] for q in np.random.default_rng(3).uniform(-2, 2, (20, 3)))
    assert lam < 0
    with pytest.raises(ValueError, match=r"robot: M\(q\) is not positive definite \(smallest eigenvalue -.* kg m\^2 at q = "):
        gtc.GTC(robot, K=100 * H, Omega=30.0, H=H)
    with pytest.raises(ValueError, match=r"robot: M\(q\) is not positive definite"):
        gtc.SlotineLi(robot, Omega=30.0, H=H)
    with pytest.raises(ValueError, match=r"robot: M\(q\) is not positive definite"):
        gtc.GTC(robot, K=10.0, Omega=10.0, H=gtc.InertiaScaled(10.0))
    with pytest.warns(UserWarning, match=r"no stability certificate .*M\(q\) is not positive definite"):
        ctrl = gtc.GTC(robot, K=100 * H, Omega=30.0, H=H, allow_uncertified=True)
    assert ctrl.certificate == "none" and "M(q) is not positive definite" in ctrl.certificate_reason
    ctrl.set_gains(K=200 * H)
    assert ctrl.certificate == "none"
    with pytest.raises(ValueError, match=r"robot: inf lambda_min\(M\(q\)\) = -.* <= 0 .*M\(q\) is not positive definite"):
        tuning.convergence_rate(robot, 100 * H, 30.0, H, samples=50)


def test_gtc_gains_refuses_an_impossible_model_and_never_prints_a_double_sign(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text(_chain({"inertia": (-0.1, -0.2, -0.3, 0.0, 0.0, 0.0)}))
    run = lambda *a: subprocess.run([sys.executable, "-m", "gtc", "gains", *a], capture_output=True, text=True, cwd=tmp_path)
    res = run("--robot", str(bad), "--K", "100", "--Omega", "30", "--H", "5")
    assert res.returncode == 2
    assert "not physically consistent: link 'l2' violates rotational inertia positive definite" in res.stderr
    ok = run("--K", "100H", "--Omega", "30", "--H", "15,15,15,6,3,1.5,1.5")
    assert ok.returncode == 0, ok.stderr
    assert re.search(r"V_GTC\(t\) <= V\(0\) exp\(-\d", ok.stdout) and "--" not in ok.stdout.split("convergence")[1].split("\n")[0]
    from gtc.cli import _decay_text

    with pytest.raises(ValueError, match=r"rate: expected a decay rate > 0 \[1/s\], got -6.828"):
        _decay_text(-6.828)


def _expected_lwr_violations():
    """The identified set's links checked from lwr4plus's own tables with numpy."""
    out = []
    for k, (m, _, I) in enumerate(lwr4plus._links("identified")):
        lam = np.linalg.eigvalsh(I)
        if not m > 0:
            out.append((f"lwr_link_{k}", "mass > 0"))
        elif not lam[0] > 0:
            out.append((f"lwr_link_{k}", "rotational inertia positive definite"))
        elif not lam[0] + lam[1] > lam[2]:
            out.append((f"lwr_link_{k}", "triangle inequality I1 + I2 > I3"))
    return out


def test_the_identified_lwr_loads_and_names_its_inconsistent_links(lwr):
    robot = gtc.Robot.lwr4plus(physical="ignore")
    expected = _expected_lwr_violations()
    assert len(expected) == 6
    assert [(v.link, v.condition) for v in robot.physical_violations] == expected
    assert robot.physical == "ignore"
    assert gtc.Robot.lwr4plus("cad").physical_violations == ()
    with pytest.raises(gtc.ModelError, match=r"link 'lwr_link_1' violates rotational inertia positive definite"):
        gtc.Robot.lwr4plus(physical="check")
    # its M(q) is positive definite (numpy on pin's CRBA), so its certificates stand
    data = lwr.model.createData()
    for q in np.random.default_rng(4).uniform(-2, 2, (20, 7)):
        assert np.linalg.eigvalsh(pin.crba(lwr.model, data, q))[0] > 0
    assert gtc.GTC(robot, K=100 * H7, Omega=30.0, H=H7).certificate == "proposition_1"
    with pytest.raises(ValueError, match=r"physical: expected one of 'check', 'warn', 'ignore', got 'maybe'"):
        gtc.Robot.lwr4plus(physical="maybe")


def test_the_identified_lwr_lists_its_links_and_warns_once_per_process_when_asked():
    robot = gtc.Robot.lwr4plus()  # the built-in set loads silently, its violations listed
    assert robot.physical == "ignore"
    assert [v.link for v in robot.physical_violations] == ["lwr_link_1", "lwr_link_2", "lwr_link_3", "lwr_link_5",
                                                           "lwr_link_6", "lwr_link_7"]
    assert gtc.Robot.lwr4plus("cad").physical_violations == ()
    code = (
        "import warnings\nwarnings.simplefilter('always')\nimport gtc\n"
        "for _ in range(3): gtc.Robot.lwr4plus(physical='warn')\n"
        "gtc.Robot.lwr4plus()\n"
        "gtc.Scenario(robot=gtc.Robot.lwr4plus(physical='warn'), controller=None, trajectory=gtc.Hold([0.0] * 7), duration=0.01)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stderr.count("PhysicalConsistencyWarning") == 1
    assert "kuka_lwr4plus: 6 link(s) not physically consistent: lwr_link_1 (rotational inertia positive definite)" in res.stderr


# item 4: one controller, two threads, the serial answer ---------------------------

def _scenario(duration=4.0, **kw):
    robot = gtc.Robot.lwr4plus()
    arm = gtc.Robot.lwr4plus("cad", armature=ARMATURE)
    traj = gtc.SumOfCosines(np.full(7, 0.3), 0.2 * np.ones((1, 7)), [1.0], duration)
    args = dict(robot=robot, controller=gtc.GTC(robot, K=10 * H7, Omega=30.0, H=H7), trajectory=traj, duration=duration,
                plant=gtc.PlantSpec(robot=arm, friction=gtc.Friction(viscous=0.5)), observer_gain=25.0)
    args.update(kw)
    return gtc.Scenario(**args)


def _same(a: gtc.Result, b: gtc.Result) -> bool:
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a.arrays().values(), b.arrays().values()))


def test_two_threads_simulating_one_scenario_get_the_serial_result_bit_for_bit():
    sc = _scenario()
    task_robot = sc.robot
    task = gtc.TaskGTC(task_robot, frame="lwr_link_7", orientation=True, joints=["e1"], K=np.full(7, 200.0),
                       Omega=np.full(7, 10.0), H=np.full(7, 5.0))
    q0 = np.array([0.2, 0.6, 0.1, -1.2, 0.1, 0.7, 0.1])
    x0, _ = task.task_state(q0, np.zeros(7))
    sc_task = gtc.Scenario(robot=task_robot, controller=task, trajectory=gtc.CartesianLine(x0[:3], x0[:3] + [0.05, 0, 0], 3.0,
                           euler_start=x0[3:6], euler_end=x0[3:6], joints=[x0[6]]), duration=3.0, q0=q0,
                           plant=gtc.PlantSpec(robot=gtc.Robot.lwr4plus("cad", armature=ARMATURE)))
    for scenario in (sc, sc_task):
        serial = gtc.simulate(scenario)
        for _ in range(3):
            results = [None, None]

            def run(i):
                results[i] = gtc.simulate(scenario)

            threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            assert all(r.success for r in results)
            assert all(_same(r, serial) for r in results)


def test_a_shared_controller_called_from_threads_answers_as_when_alone():
    robot = gtc.Robot.lwr4plus()
    ctrl = gtc.GTC(robot, K=10 * H7, Omega=10.0, H=gtc.InertiaScaled(10.0, ([0.0, 1.0], [0.0, 50.0])))
    rng = np.random.default_rng(5)
    states = [_state(rng, 7) for _ in range(2)]
    times = [0.2, 0.9]
    serial = [ctrl.torque_and_internals(*states[i], t=times[i]) for i in range(2)]
    bad = []
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        def run(i):
            for _ in range(3000):
                tau, it = ctrl.torque_and_internals(*states[i], t=times[i])
                tau2 = ctrl.torque(*states[i], t=times[i])
                if not (np.array_equal(tau, serial[i][0]) and it.V == serial[i][1].V and np.array_equal(tau2, tau)):
                    bad.append(i)

        threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old)
    assert not bad


# item 5: everything pickles; a round trip computes bit for bit the same ------------

def _roundtrips(obj):
    import cloudpickle

    return [pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj), cloudpickle.loads(cloudpickle.dumps(obj))]


def test_robots_pickle_by_their_urdf_and_build_arguments():
    rng = np.random.default_rng(6)
    panda = gtc.Robot.example("panda", armature=0.1)
    bad = gtc.Robot.from_urdf(_chain({"mass": -1.0}), physical="ignore")
    for robot in (gtc.Robot.lwr4plus(), gtc.Robot.lwr4plus("cad", armature=ARMATURE), panda, bad):
        for copy_ in _roundtrips(robot):
            assert copy_ is not robot
            for attr in ("name", "nv", "joint_names", "ee_frame", "frame_names", "source", "physical", "physical_violations"):
                assert getattr(copy_, attr) == getattr(robot, attr), attr
            np.testing.assert_array_equal(copy_.armature, robot.armature)
            q, qd = rng.uniform(-1, 1, robot.nv), rng.uniform(-1, 1, robot.nv)
            np.testing.assert_array_equal(copy_.mass_matrix(q), robot.mass_matrix(q))
            np.testing.assert_array_equal(copy_.inverse_dynamics(q, qd, qd), robot.inverse_dynamics(q, qd, qd))
    assert panda.nv == 7 and pickle.loads(pickle.dumps(panda)).ee_frame == "panda_hand_tcp"


def test_controllers_and_observers_pickle_with_their_gains():
    robot = gtc.Robot.lwr4plus()
    rng = np.random.default_rng(8)
    Hfull = np.diag(H7) + 0.1
    task_args = dict(frame="lwr_link_7", orientation=True, joints=["e1"], K=np.full(7, 100.0), Omega=np.full(7, 10.0),
                     H=np.full(7, 5.0), on_singular="safe")
    gtc_changed = gtc.GTC(robot, K=10 * H7, Omega=30.0, H=H7)
    gtc_changed.set_gains(K=20 * H7)
    controllers = [
        gtc_changed,
        gtc.GTC(robot, K=-0.5 * 30 * H7, Omega=30.0, H=H7),
        gtc.GTC(robot, K=10.0, Omega=30.0, H=Hfull),
        gtc.GTC(robot, K=10.0, Omega=10.0, H=gtc.InertiaScaled(10.0, ([0.0, 1.0], [0.0, 5.0]))),
        gtc.PDPlus(robot, K=100 * H7, D=H7),
        gtc.SlotineLi(robot, Omega=30.0, H=H7),
        gtc.ComputedTorque(robot, Kp=400.0, Kd=40.0),
        gtc.PDGravity(robot, K=100.0, D=10.0),
        gtc.TaskGTC(robot, **task_args),
    ]
    for ctrl in controllers:
        for c in _roundtrips(ctrl):
            assert type(c) is type(ctrl)
            assert c.robot is not robot and c.robot.name == robot.name
            for _ in range(3):
                q, qd, q_des, qd_des, qdd_des = _state(rng, 7)
                kw = {"t": 0.4} if isinstance(ctrl, gtc.GTC) else {}
                np.testing.assert_array_equal(c.torque(q, qd, q_des, qd_des, qdd_des, **kw),
                                              ctrl.torque(q, qd, q_des, qd_des, qdd_des, **kw))
            if isinstance(ctrl, gtc.GTC):
                assert c.certificate == ctrl.certificate
                np.testing.assert_array_equal(c.K, ctrl.K)
    obs = gtc.MomentumObserver(robot, gain=25.0, dt=1e-3)
    for o in _roundtrips(obs):
        np.testing.assert_array_equal(o.gain, obs.gain)
        assert o.dt == obs.dt
        with pytest.raises(RuntimeError, match="call reset"):
            o.update(np.zeros(7), np.zeros(7), np.zeros(7))


def test_trajectories_plants_and_disturbances_pickle():
    t = np.linspace(0, 1.2, 13)
    q0 = np.full(7, 0.2)
    samples = gtc.SumOfCosines(q0, 0.1 * np.ones((2, 7)), [0.6, 1.2], 1.2).sample(t)
    objects = [
        gtc.CosineBlend(q0, q0 + 0.3, 1.0), gtc.Quintic(q0, q0 - 0.2, 1.0), gtc.Hold(q0),
        gtc.SumOfCosines(q0, 0.1 * np.ones((2, 7)), [0.6, 1.2], 1.2), gtc.Sampled(t, samples[0]),
        gtc.CartesianLine([0.4, 0, 0.6], [0.5, 0, 0.6], 1.0), gtc.CartesianCircle([0.4, 0, 0.6], 0.05, [0, 0, 1], 1.0),
    ]
    for traj in objects:
        for c in _roundtrips(traj):
            for a, b in zip(c.sample(t), traj.sample(t)):
                np.testing.assert_array_equal(a, b)
    spec = gtc.PlantSpec(robot=gtc.Robot.lwr4plus("cad"), friction=gtc.Friction(viscous=0.5), payload=gtc.Payload(1.0),
                         measurement=gtc.Measurement(delay_ticks=2))
    for c in _roundtrips(spec):
        assert c.friction == spec.friction and c.payload == spec.payload and c.measurement == spec.measurement
        np.testing.assert_array_equal(c.plant_robot(spec.robot).mass_matrix(q0), spec.plant_robot(spec.robot).mass_matrix(q0))
    for d in (gtc.Step("a2", 5.0, 0.1), gtc.Ramp(1, 2.0, 0.1, 0.2), gtc.Pulse("a1", 3.0, 0.1, 0.2), gtc.FramePush("lwr_link_7", force=(1, 0, 0))):
        assert all(c == d for c in _roundtrips(d))
    # a perturbed identified plant keeps the robot's physical option through rebuilt()
    assert gtc.PlantSpec(mass_scale=1.1).plant_robot(gtc.Robot.lwr4plus(physical="warn")).physical == "warn"


def _rich_scenario():
    sc = _scenario(duration=1.0)
    return gtc.Scenario(
        robot=sc.robot, controller=sc.controller, trajectory=sc.trajectory, duration=1.0,
        plant=gtc.PlantSpec(robot=gtc.Robot.lwr4plus("cad", armature=ARMATURE), friction=gtc.Friction(viscous=0.5, coulomb=0.2),
                            mass_scale=1.05, payload=gtc.Payload(0.5),
                            measurement=gtc.Measurement(q_noise_std=1e-4, velocity="filtered_difference", delay_ticks=1)),
        disturbances=[gtc.Step("a2", 5.0, 0.2, 0.6), gtc.FramePush("lwr_link_7", force=(0, 0, 10.0), t_start=0.3, t_end=0.5)],
        observer_gain=25.0, seed=3, name="rich",
    )


def test_a_scenario_round_trip_gives_a_bit_identical_rollout():
    robot = gtc.Robot.lwr4plus()
    scheduled = gtc.GTC(robot, K=10.0, Omega=10.0, H=gtc.InertiaScaled(10.0, ([0.0, 0.5], [0.0, 5.0])))
    base = _rich_scenario()
    scenarios = [base, gtc.Scenario(robot=robot, controller=scheduled, trajectory=base.trajectory, duration=0.3)]
    for sc in scenarios:
        ref = gtc.simulate(sc)
        for copy_ in _roundtrips(sc):
            assert copy_.controller.robot is copy_.robot  # the native rollout still applies
            res = gtc.simulate(copy_)
            assert _same(res, ref)
            for r in _roundtrips(res):
                assert _same(r, ref) and r.metrics == ref.metrics
    # a beta function (a lambda) travels with cloudpickle
    import cloudpickle

    fn = gtc.GTC(robot, K=10.0, Omega=10.0, H=gtc.InertiaScaled(10.0, lambda t: 2.0 * t))
    sc = gtc.Scenario(robot=robot, controller=fn, trajectory=base.trajectory, duration=0.2)
    assert _same(gtc.simulate(cloudpickle.loads(cloudpickle.dumps(sc))), gtc.simulate(sc))


def test_a_python_scenario_maps_over_a_two_worker_local_cluster():
    from dask.distributed import Client, LocalCluster

    base = _rich_scenario()
    scenarios = [gtc.Scenario(**{**base.__dict__, "controller": gtc.GTC(base.robot, K=k * H7, Omega=30.0, H=H7), "name": f"k{k}"})
                 for k in (0.0, 10.0, 50.0, 100.0)]
    serial = [gtc.simulate(sc) for sc in scenarios]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster) as client:
        futures = client.map(gtc.simulate, scenarios, pure=False)
        results = client.gather(futures)
        workers = set(client.run(lambda: 1))
    assert len(workers) == 2
    for res, ref in zip(results, serial):
        assert res.name == ref.name and _same(res, ref)


# issue 16 item 4: the paired measurement runs (its numbers are never asserted) ----

def test_python_overhead_benchmark_prints_its_paired_ratio():
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "python_overhead.py"), "--rounds", "4", "--calls", "20",
                          "--robot", "lwr4plus", "--summary"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["rounds"] == 4 and set(out["ratio"]) == {"median", "p25", "p75"}
    assert out["ratio"]["p25"] <= out["ratio"]["median"] <= out["ratio"]["p75"]


@pytest.fixture(scope="module")
def bench_run():
    """benchmarks/run.py, the driver of make bench, as a module."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import run
    finally:
        sys.path.pop(0)
    return run


def test_make_bench_reads_the_python_overhead_program(bench_run):
    """The real program through run.py's reader (a pretty-printed object once broke make bench)."""
    rows, note = bench_run.foreign_rows("benchmarks/python_overhead.py", "Python overhead", quick=True)
    assert note == "" and len(rows) == 2
    assert {r["pair"]["a"] for r in rows} == {"GTC.torque (Python, every check, out=)"}
    assert all(r["rounds"] == 40 and r["ratio"]["median"] > 0 for r in rows)


def test_make_bench_reads_the_elastic_program(bench_run):
    """benchmarks/elastic.py (bench_elastic's rollout against its floor) through run.py's reader."""
    rows, note = bench_run.foreign_rows("benchmarks/elastic.py", "Elastic plant", quick=True)
    assert note == "" and len(rows) == 2  # trapezoidal and RK4
    assert all(r["pair"]["contains"] and r["rounds"] == 3 and r["ratio"]["median"] > 0 for r in rows)



def test_simulate_skips_a_sampled_data_check_too_long_to_make_and_says_so():
    """simulate's pre-run check at delay_ticks = 300 took over 60 s for a 10 ms run: its
    work is estimated first and, above tuning.SAMPLED_DATA_WORK_LIMIT, the check is
    skipped with a SampledDataWarning that says so (the run itself goes ahead)."""
    from gtc.simulation.scenario import SampledDataWarning

    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    q = np.array([0, 0.6, 0, -1.2, 0, 0.8, 0])
    for model in ("rigid", "elastic"):
        robot = gtc.Robot.lwr4plus()
        sc = gtc.Scenario(robot, gtc.GTC(robot, K=10 * H, Omega=30.0, H=H), gtc.Hold(q), 0.01,
                          plant=gtc.PlantSpec(model=model, measurement=gtc.Measurement(delay_ticks=300)))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = gtc.simulate(sc, raise_on_failure=False)
        said = [str(w.message) for w in caught if issubclass(w.category, SampledDataWarning)]
        assert len(said) == 1 and re.match(r"scenario: the gains are not checked before the run .* with 300 ticks of delay"
                                           r"( and 3 torque-loop steps per period)? the check needs about \S+ operations, above tuning.SAMPLED_DATA_WORK_LIMIT", said[0]), said
        assert res.t.size == 10
