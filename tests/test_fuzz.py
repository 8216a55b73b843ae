"""A property-based fuzz test of the public API (Hypothesis).

Each example starts from valid arguments and spoils at most one of them: a wrong
shape, a wrong dtype, a string, None, a NaN or an infinity, an extreme magnitude,
a negative or zero gain. Every call must then either

  - return finite numbers (an accepted input: a list, an int array, a float32
    array, a value that is merely large; a given `out` holds the result), or
  - raise ValueError, TypeError or a gtc exception whose message names the
    spoilt argument (and is not nanobind's raw signature dump);

never crash, hang, or return NaN or inf silently. The valid case must succeed.

    GTC_FUZZ_EXAMPLES=N   examples per test (default 25: a fast suite)
    GTC_FUZZ_RANDOM=1     a fresh random seed (default: derandomized, the same
                          examples on every run, as in CI)
    GTC_FUZZ_SHRINK=1     shrink a failing example to a minimal one (slower)
"""

from __future__ import annotations

import functools
import math
import os
import re
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import gtc
import gtc.cli
from conftest import TWO_LINK_VALID, two_link_urdf
from gtc import tuning

EXAMPLES = int(os.environ.get("GTC_FUZZ_EXAMPLES", "25"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,  # no timing claims in tests
    derandomize=os.environ.get("GTC_FUZZ_RANDOM") != "1",
    database=None,  # nothing written into the working tree
    suppress_health_check=list(HealthCheck),
    print_blob=True,
    phases=[Phase.explicit, Phase.reuse, Phase.generate] + ([Phase.shrink] if os.environ.get("GTC_FUZZ_SHRINK") == "1" else []),
    report_multiple_bugs=False,
)

ALLOWED = (ValueError, TypeError, gtc.ModelError, gtc.SimulationError, gtc.SingularTaskError)
ARMATURE = [0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005]


@functools.lru_cache(maxsize=None)
def robot(name: str) -> gtc.Robot:
    if name == "lwr4plus":
        return gtc.Robot.lwr4plus()
    if name == "lwr4plus-armature":
        return gtc.Robot.lwr4plus("cad", armature=ARMATURE)
    return gtc.Robot.example(name)


ROBOTS = st.sampled_from(["lwr4plus", "ur5"])


# what a spoilt argument may be -------------------------------------------------------

SPOILS = ("shape", "nan", "inf", "huge", "string", "none", "complex", "object", "float32", "int", "list", "strided")


def spoil(draw, kind: str, valid: np.ndarray):
    """`valid` (a float64 array) made bad in the way `kind` says."""
    a = np.array(valid, dtype=np.float64)
    i = draw(st.integers(0, max(a.size - 1, 0)))
    if kind == "shape":
        return draw(st.sampled_from([np.zeros(a.size + 1), np.zeros((a.size, 1)) if a.ndim == 1 else np.zeros(a.shape[0]),
                                     np.zeros(0), np.zeros((2, 2, 2))]))
    if kind in ("nan", "inf", "huge"):
        if a.size == 0:
            return a
        a.flat[i] = {"nan": math.nan, "inf": draw(st.sampled_from([math.inf, -math.inf])),
                     "huge": draw(st.sampled_from([1e300, -1e300, 1e308, 1e154]))}[kind]
        return a
    if kind == "string":
        return draw(st.sampled_from(["abc", "1,2", ""]))
    if kind == "none":
        return None
    if kind == "complex":
        return a.astype(complex) + 1j
    if kind == "object":
        return np.array([object()] * max(a.size, 1), dtype=object)
    if kind == "float32":
        return a.astype(np.float32)
    if kind == "int":
        return np.round(a).astype(np.int64)
    if kind == "list":
        return a.tolist()
    if kind == "strided":
        big = np.zeros(2 * a.size)
        big[::2] = a.ravel()
        return big[::2] if a.ndim == 1 else a
    raise AssertionError(kind)


def vectors(n: int, lo: float = -2.0, hi: float = 2.0):
    return st.lists(st.floats(lo, hi), min_size=n, max_size=n).map(np.array)


def names(message: str, name: str) -> bool:
    """The message names `name` as a word (K[0], 'K', K: ...), not as part of another name."""
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", message) is not None


def finite(x) -> bool:
    if isinstance(x, (int, float, np.floating, np.integer)):
        return bool(np.isfinite(x))
    if isinstance(x, np.ndarray):
        return x.dtype.kind not in "fc" or bool(np.all(np.isfinite(x)))
    if isinstance(x, (tuple, list)):
        return all(finite(v) for v in x)
    if hasattr(x, "__dataclass_fields__"):
        return all(finite(getattr(x, f)) for f in x.__dataclass_fields__ if not isinstance(getattr(x, f), (str, bool)))
    return True


def outcome(call, spoilt, where: str):
    """The property: call() returns finite numbers, or raises an allowed error naming `spoilt`."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = call()
    except ALLOWED as e:
        msg = str(e)
        if isinstance(e, gtc.SingularTaskError):
            return None  # a property of the state (documented), not of an argument
        assert spoilt is not None, f"{where}: valid arguments refused: {type(e).__name__}: {msg}"
        assert "incompatible function arguments" not in msg, f"{where}: raw nanobind signature for {spoilt}: {msg[:300]}"
        assert names(msg, spoilt), f"{where}: the error does not name {spoilt!r}: {type(e).__name__}: {msg[:300]}"
        return None
    assert finite(out), f"{where}: non-finite result without an error (spoilt: {spoilt}): {out!r}"[:600]
    return out


# models: Robot dynamics ---------------------------------------------------------------

DYNAMICS = {
    "mass_matrix": ("q",),
    "coriolis_matrix": ("q", "qd"),
    "gravity": ("q",),
    "inverse_dynamics": ("q", "qd", "qdd"),
    "forward_dynamics": ("q", "qd", "tau"),
    "passivity_torque": ("q", "qd", "qd_ref", "qdd_ref"),
    "frame_position": ("q",),
    "frame_jacobian": ("q",),
    "frame_jdot_qd": ("q", "qd"),
}


@FUZZ
@given(data=st.data(), name=ROBOTS, method=st.sampled_from(sorted(DYNAMICS)), kind=st.sampled_from((None,) + SPOILS))
def test_robot_dynamics(data, name, method, kind):
    r = robot(name)
    args = {a: data.draw(vectors(r.nv, -50, 50) if a == "tau" else vectors(r.nv, -3, 3)) for a in DYNAMICS[method]}
    spoilt = None
    if kind is not None:
        spoilt = data.draw(st.sampled_from(DYNAMICS[method]))
        args[spoilt] = spoil(data.draw, kind, args[spoilt])
    out = outcome(lambda: getattr(r, method)(*args.values()), spoilt, f"Robot.{method}")
    if out is not None and method == "mass_matrix":  # a physical invariant: M(q) symmetric positive definite
        assert np.allclose(out, out.T) and np.linalg.eigvalsh(out).min() > 0


@FUZZ
@given(data=st.data(), method=st.sampled_from(["inverse_dynamics", "forward_dynamics", "passivity_torque"]),
       kind=st.sampled_from(["float32", "int", "strided", "shape", "readonly", None]))
def test_robot_dynamics_out_buffers(data, method, kind):
    """`out` is filled with the result, or refused with a TypeError naming `out`."""
    r = robot("lwr4plus")
    args = [data.draw(vectors(r.nv)) for _ in DYNAMICS[method]]
    if kind is None:
        out = np.zeros(r.nv)
    elif kind == "readonly":
        out = np.zeros(r.nv)
        out.flags.writeable = False
    else:
        out = spoil(data.draw, kind, np.zeros(r.nv))
    got = outcome(lambda: getattr(r, method)(*args, out=out), None if kind is None else "out", f"Robot.{method}(out=)")
    if got is not None:
        assert np.array_equal(np.asarray(out, dtype=float), np.asarray(got, dtype=np.asarray(out).dtype).astype(float)) or \
            np.allclose(np.asarray(out, dtype=float), got, rtol=1e-6, atol=1e-6), \
            f"Robot.{method}: out ({kind}) not filled: {out!r} vs returned {got!r}"


URDF_VALID = TWO_LINK_VALID
# which name an error about each field must carry: the link or joint it belongs to, or the attribute
URDF_OWNER = dict(c1=("l1", "origin"), m1=("l1", "mass"), i1=("l1", "inertia", "ixx"), i1z=("l1", "inertia", "izz"),
                  m2=("l2", "mass"), i2=("l2", "inertia", "ixx"), i2xy=("l2", "inertia", "ixy"), axis=("j1", "axis"),
                  effort=("j1", "effort", "limit"))


@FUZZ
@given(data=st.data(), field=st.sampled_from(sorted(URDF_VALID)),
       bad=st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e300", "abc", "", "-0.5"]))
def test_urdf_models(data, field, bad):
    """A URDF with one spoilt number: refused naming its link, joint or attribute, or a
    model whose M(q) is symmetric positive definite and finite at random q."""
    values = dict(URDF_VALID, **{field: bad if field != "axis" else {"-1": "0 0 -1", "0": "0 0 0"}.get(bad, f"0 0 {bad}")})
    xml = two_link_urdf(**values)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = gtc.Robot.from_urdf(xml)
    except ALLOWED as e:
        assert "incompatible function arguments" not in str(e)
        assert any(names(str(e), w) for w in URDF_OWNER[field]), f"URDF {field} = {bad!r}: {type(e).__name__}: {e}"
        return
    for q in (np.zeros(2), data.draw(vectors(2))):
        M = r.mass_matrix(q)
        assert np.all(np.isfinite(M)) and np.all(np.isfinite(r.gravity(q))), f"URDF {field} = {bad!r}: non-finite dynamics"
        assert np.linalg.eigvalsh((M + M.T) / 2).min() > 0, f"URDF {field} = {bad!r}: accepted, but M(q) is not positive definite: {M}"


# controllers ---------------------------------------------------------------------------


def gain(draw, n: int, lo=0.5, hi=50.0):
    return draw(st.one_of(st.floats(lo, hi), vectors(n, lo, hi)))


CONTROLLERS = {
    "GTC": (("K", "Omega", "H"), lambda r, g: gtc.GTC(r, **g)),
    "PDPlus": (("K", "D"), lambda r, g: gtc.PDPlus(r, **g)),
    "SlotineLi": (("Omega", "H"), lambda r, g: gtc.SlotineLi(r, **g)),
    "ComputedTorque": (("Kp", "Kd"), lambda r, g: gtc.ComputedTorque(r, **g)),
    "PDGravity": (("K", "D"), lambda r, g: gtc.PDGravity(r, **g)),
}
GAIN_SPOILS = ("negative", "zero", "nan", "inf", "huge", "shape", "string", "none", "complex", "list", "int")


def spoil_gain(draw, kind, valid, n):
    if kind == "negative":
        return -np.abs(np.asarray(valid, dtype=float)) - 1.0
    if kind == "zero":
        return 0.0
    return spoil(draw, kind, np.broadcast_to(np.asarray(valid, dtype=float), (n,)).copy())


@FUZZ
@given(data=st.data(), name=ROBOTS, law=st.sampled_from(sorted(CONTROLLERS)), kind=st.sampled_from((None,) + GAIN_SPOILS))
def test_controller_gains(data, name, law, kind):
    r = robot(name)
    keys, build = CONTROLLERS[law]
    g = {k: gain(data.draw, r.nv) for k in keys}
    spoilt = None
    if kind is not None:
        spoilt = data.draw(st.sampled_from(keys))
        g[spoilt] = spoil_gain(data.draw, kind, g[spoilt], r.nv)
    ctrl = outcome(lambda: build(r, g), spoilt, f"{law}({spoilt} {kind})")
    if ctrl is not None:
        q = data.draw(vectors(r.nv))
        outcome(lambda: ctrl.torque(q, np.zeros(r.nv), q + 0.01, np.zeros(r.nv), np.zeros(r.nv)), None, f"{law}.torque")


TORQUE_ARGS = ("q", "qd", "q_des", "qd_des", "qdd_des")


@FUZZ
@given(data=st.data(), name=ROBOTS, law=st.sampled_from(sorted(CONTROLLERS)), kind=st.sampled_from((None,) + SPOILS))
def test_controller_torque(data, name, law, kind):
    r = robot(name)
    keys, build = CONTROLLERS[law]
    ctrl = build(r, {k: gain(data.draw, r.nv) for k in keys})
    args = {a: data.draw(vectors(r.nv)) for a in TORQUE_ARGS}
    spoilt = None
    if kind is not None:
        spoilt = data.draw(st.sampled_from(TORQUE_ARGS))
        args[spoilt] = spoil(data.draw, kind, args[spoilt])
    outcome(lambda: ctrl.torque(**args), spoilt, f"{law}.torque({spoilt} {kind})")
    if isinstance(ctrl, gtc.GTC):
        outcome(lambda: ctrl.torque_and_internals(**args), spoilt, f"{law}.torque_and_internals({spoilt} {kind})")


@FUZZ
@given(data=st.data(), kind=st.sampled_from(["float32", "int", "strided", "shape", "readonly", None]))
def test_controller_out_buffer(data, kind):
    r = robot("lwr4plus")
    ctrl = gtc.GTC(r, K=100.0, Omega=10.0, H=5.0)
    args = [data.draw(vectors(r.nv)) for _ in TORQUE_ARGS]
    out = np.zeros(r.nv)
    if kind == "readonly":
        out.flags.writeable = False
    elif kind is not None:
        out = spoil(data.draw, kind, out)
    got = outcome(lambda: ctrl.torque(*args, out=out), None if kind is None else "out", f"GTC.torque(out {kind})")
    if got is not None:
        assert np.allclose(np.asarray(out, dtype=float), got, rtol=1e-6, atol=1e-6), f"GTC.torque: out ({kind}) not filled"


@FUZZ
@given(data=st.data(), kind=st.sampled_from((None, "negative", "zero", "nan", "inf", "huge", "string", "none")),
       which=st.sampled_from(["alpha", "beta"]))
def test_inertia_scaled_gains(data, kind, which):
    r = robot("lwr4plus")
    p = {"alpha": data.draw(st.floats(0.5, 20.0)), "beta": data.draw(st.floats(0.0, 5.0))}
    spoilt = None
    if kind is not None:
        spoilt = which
        p[which] = {"negative": -1.0, "zero": 0.0 if which == "alpha" else -0.0, "nan": math.nan, "inf": math.inf,
                    "huge": 1e300, "string": "abc", "none": None}[kind]
        if which == "beta" and kind == "zero":
            spoilt = None  # beta = 0 is valid
    ctrl = outcome(lambda: gtc.GTC(r, K=10.0, Omega=10.0, H=gtc.InertiaScaled(p["alpha"], p["beta"])), spoilt,
                   f"InertiaScaled({which} {kind})")
    if ctrl is not None:
        q = data.draw(vectors(r.nv))
        outcome(lambda: ctrl.torque(q, q, q, q, q), None, "GTC(InertiaScaled).torque")


@FUZZ
@given(data=st.data(), kind=st.sampled_from((None,) + SPOILS), orientation=st.booleans())
def test_task_controller(data, kind, orientation):
    r = robot("lwr4plus")
    joints = ["e1"] if orientation else ["e1", "a4", "a5", "a6"]
    m = 3 + 3 * orientation + len(joints)
    task = gtc.TaskGTC(r, frame="lwr_link_7", orientation=orientation, joints=joints, K=500.0, Omega=10.0, H=5.0,
                       damped_fallback=data.draw(st.booleans()))
    q = data.draw(vectors(r.nv, -1.0, 1.0))
    x, xd = task.task_state(q, np.zeros(r.nv))
    args = {"q": q, "qd": data.draw(vectors(r.nv)), "x_des": x + 0.01, "xd_des": np.zeros(m), "xdd_des": np.zeros(m)}
    spoilt = None
    if kind is not None:
        spoilt = data.draw(st.sampled_from(sorted(args)))
        args[spoilt] = spoil(data.draw, kind, args[spoilt])
    outcome(lambda: task.torque(**args), spoilt, f"TaskGTC.torque({spoilt} {kind})")


@FUZZ
@given(data=st.data(), kind=st.sampled_from((None,) + GAIN_SPOILS), which=st.sampled_from(["K", "Omega", "H"]))
def test_task_controller_gains(data, kind, which):
    r = robot("lwr4plus")
    g = {"K": gain(data.draw, 7, 10.0, 1000.0), "Omega": gain(data.draw, 7), "H": gain(data.draw, 7)}
    spoilt = None
    if kind is not None:
        spoilt = which
        g[which] = spoil_gain(data.draw, kind, g[which], 7)
    outcome(lambda: gtc.TaskGTC(r, frame="lwr_link_7", orientation=True, joints=["e1"], **g), spoilt, f"TaskGTC({which} {kind})")


@FUZZ
@given(data=st.data(), kind=st.sampled_from((None,) + SPOILS), which=st.sampled_from(["gain", "dt", "q", "qd", "tau"]))
def test_momentum_observer(data, kind, which):
    r = robot("lwr4plus")
    p = {"gain": data.draw(st.floats(1.0, 50.0)), "dt": 1e-3, "q": data.draw(vectors(7)), "qd": data.draw(vectors(7)),
         "tau": data.draw(vectors(7, -50, 50))}
    spoilt = None
    if kind is not None:
        spoilt = which
        p[which] = spoil(data.draw, kind, np.full(7, p[which]) if which == "gain" else np.array([p[which]]) if which == "dt" else p[which])
        if which == "dt" and isinstance(p[which], np.ndarray) and p[which].shape == (1,):
            v = p[which][0]  # dt is a scalar: spoil its value (an object stays an object)
            p[which] = v if p[which].dtype == object else float(v)

    def run():
        obs = gtc.MomentumObserver(r, gain=p["gain"], dt=p["dt"])
        obs.reset(p["q"], p["qd"])
        return [obs.update(p["q"], p["qd"], p["tau"]) for _ in range(3)]

    outcome(run, spoilt, f"MomentumObserver({which} {kind})")


# tuning ------------------------------------------------------------------------------

TUNING = {
    "contact_stiffness": (("K", "H", "Omega"), lambda a: tuning.contact_stiffness(a["K"], a["H"], a["Omega"])),
    "design_stiffness": (("K_eff", "H", "Omega"), lambda a: tuning.design_stiffness(a["K_eff"], a["H"], a["Omega"])),
    "static_deflection": (("K", "H", "Omega", "tau_ext"),
                          lambda a: tuning.static_deflection(a["K"], a["H"], a["Omega"], a["tau_ext"])),
    "shift_stiffness": (("K", "Omega", "Omega_new"), lambda a: tuning.shift_stiffness(a["K"], a["Omega"], a["Omega_new"])),
    "sampled_data_margin": (("H", "Omega", "dt", "K"), lambda a: tuning.sampled_data_margin(
        robot("lwr4plus"), a["H"], a["Omega"], a["dt"], K=a["K"], samples=3, warn=False)),
    "convergence_rate": (("K", "Omega", "H"), lambda a: tuning.convergence_rate(robot("lwr4plus"), a["K"], a["Omega"], a["H"], samples=3)),
    "inertia_stiffness": (("alpha", "K"), lambda a: tuning.inertia_stiffness(robot("lwr4plus"), a["alpha"], a["K"], np.zeros(7))),
}


@FUZZ
@given(data=st.data(), fn=st.sampled_from(sorted(TUNING)), kind=st.sampled_from((None,) + GAIN_SPOILS))
def test_tuning(data, fn, kind):
    keys, call = TUNING[fn]
    a = {k: gain(data.draw, 7) for k in keys}
    a["K_eff"] = gain(data.draw, 7, 2000.0, 5000.0)  # above H Omega: a certified design
    a["tau_ext"] = data.draw(vectors(7, -20, 20))
    a["dt"] = data.draw(st.sampled_from([1e-3, 5e-4, 2e-3]))
    a["alpha"] = data.draw(st.floats(0.5, 50.0))
    spoilt = None
    if kind is not None:
        spoilt = data.draw(st.sampled_from(keys))
        if spoilt == "dt":
            a["dt"] = {"negative": -1e-3, "zero": 0.0, "nan": math.nan, "inf": math.inf, "huge": 1e300, "shape": np.zeros(2),
                       "string": "abc", "none": None, "complex": 1e-3 + 1j, "list": [1e-3], "int": 1}[kind]
            if kind in ("huge", "int"):
                spoilt = None if kind == "int" else spoilt  # dt = 1 s is a valid (slow) rate
        elif spoilt == "alpha":  # a scalar: its spoils as for dt, and a value that overflows alpha^2 M
            a["alpha"] = {"negative": -1.0, "zero": 0.0, "nan": math.nan, "inf": math.inf, "huge": 1e300, "shape": np.zeros(2),
                          "string": "abc", "none": None, "complex": 1 + 1j, "list": [1.0], "int": 3}[kind]
            spoilt = None if kind == "int" else spoilt
        elif spoilt == "tau_ext":
            a["tau_ext"] = spoil(data.draw, kind if kind in SPOILS else "nan", a["tau_ext"])
        else:
            a[spoilt] = spoil_gain(data.draw, kind, a[spoilt], 7)
    outcome(lambda: call(a), spoilt, f"tuning.{fn}({spoilt} {kind})")


# scenarios ---------------------------------------------------------------------------


def scenario_kwargs(data):
    r = robot("lwr4plus")
    H = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
    q = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]) + data.draw(vectors(7, -0.2, 0.2))
    return dict(
        robot=r, controller=gtc.GTC(r, K=10 * H, Omega=30.0, H=H), trajectory=gtc.Hold(q),
        duration=data.draw(st.floats(0.002, 0.02)), dt=data.draw(st.sampled_from([1e-3, 5e-4, 2e-3])),
        seed=data.draw(st.integers(0, 2**63)), observer_gain=data.draw(st.sampled_from([None, 25.0])), max_error=1.0,
        plant=dict(robot=robot("lwr4plus-armature"), friction=dict(viscous=0.5, coulomb=0.2),
                   measurement=dict(q_noise_std=1e-4, delay_ticks=data.draw(st.integers(0, 2))), torque_limits=True,
                   mass_scale=1.0),
        disturbances=dict(joint="a2", value=5.0, t_start=0.001),
    )


SCENARIO_FIELDS = ("duration", "dt", "seed", "observer_gain", "max_error", "q0", "qd0", "viscous", "coulomb",
                   "q_noise_std", "delay_ticks", "torque_limits", "mass_scale", "joint", "value", "q")
SCALAR_SPOILS = {"negative": -1.0, "zero": 0.0, "nan": math.nan, "inf": math.inf, "huge": 1e300, "string": "abc",
                 "none": None, "complex": 1 + 1j, "list": [1.0, 2.0], "bool": True}


@FUZZ
@given(data=st.data(), field=st.sampled_from(SCENARIO_FIELDS), kind=st.sampled_from((None,) + tuple(SCALAR_SPOILS) + ("shape",)))
def test_scenario_and_simulate(data, field, kind):
    """Scenario + simulate with tiny durations: a finite log (success) or a failed run
    with a message, or an error naming the field."""
    kw = scenario_kwargs(data)
    plant, dist = kw.pop("plant"), kw.pop("disturbances")
    spoilt = None
    if kind is not None:
        spoilt = field
        if kind == "shape" or field in ("q0", "qd0", "q"):
            base = np.zeros(7) if field != "q" else kw["trajectory"].q
            bad = spoil(data.draw, "shape" if kind == "shape" else
                        {"negative": "huge", "zero": "nan", "string": "string", "none": "none", "complex": "complex",
                         "list": "shape", "bool": "object"}.get(kind, kind), base)
        else:
            bad = SCALAR_SPOILS[kind]
        valid_as_is = (field in ("observer_gain",) and kind == "none") or (field in ("viscous", "coulomb", "q_noise_std", "value")
                                                                          and kind == "zero") \
            or (field == "delay_ticks" and kind == "zero") or (field == "torque_limits" and kind in ("bool", "none"))
        if valid_as_is:
            spoilt = None
        if field in ("q0", "qd0"):
            kw[field] = bad
        elif field == "q":
            kw["trajectory"] = bad
            spoilt = None if spoilt is None else "q"
        elif field in kw:
            kw[field] = bad
        elif field in ("viscous", "coulomb"):
            plant["friction"] = dict(plant["friction"], **{field: bad})
        elif field in ("q_noise_std", "delay_ticks"):
            plant["measurement"] = dict(plant["measurement"], **{field: bad})
        elif field in ("torque_limits", "mass_scale"):
            plant[field] = bad
        else:
            dist[field] = bad

    def run():
        traj = kw.pop("trajectory")
        trajectory = traj if isinstance(traj, gtc.Hold) else gtc.Hold(traj)
        spec = gtc.PlantSpec(robot=plant["robot"], friction=gtc.Friction(**plant["friction"]),
                             measurement=gtc.Measurement(**plant["measurement"]), torque_limits=plant["torque_limits"],
                             mass_scale=plant["mass_scale"])
        sc = gtc.Scenario(trajectory=trajectory, plant=spec, disturbances=[gtc.Step(**dist)], **kw)
        res = gtc.simulate(sc, raise_on_failure=False)
        if res.success:
            return [res.q, res.qd, res.tau_cmd, res.tau_applied, res.metrics["rms_q_err"]]
        assert res.message, "a failed run without a message"
        return []

    outcome(run, spoilt, f"simulate({field} {kind})")


# the sampled-data check's delay and cutoff: work estimated and refused, never long ----------

# (value, the argument an error must name, or None: a valid value); pairs, not a dict: True == 1
DELAYS = [(0, None), (1, None), (5, None), (np.int64(2), None), (2.0, None), (57, "delay_ticks"), (58, "delay_ticks"),
          (300, "delay_ticks"), (10**6, "delay_ticks"), (2**40, "delay_ticks"), (-1, "delay_ticks"), (1.5, "delay_ticks"),
          (math.nan, "delay_ticks"), (math.inf, "delay_ticks"), ("1", "delay_ticks"), (None, "delay_ticks"), (True, "delay_ticks")]
CUTOFFS = [(100.0, None), (1e-300, None), (1e300, None), (np.float32(50.0), None), (3, None), (0.0, "velocity_cutoff"),
           (-1.0, "velocity_cutoff"), (math.nan, "velocity_cutoff"), (math.inf, "velocity_cutoff"), ("abc", "velocity_cutoff"),
           (None, "velocity_cutoff"), (True, "velocity_cutoff"), (1 + 1j, "velocity_cutoff")]


@FUZZ
@given(delay=st.sampled_from(DELAYS), cutoff=st.sampled_from([None] + CUTOFFS), plant=st.sampled_from(["rigid", "elastic"]),
       velocity=st.sampled_from(["true", "filtered_difference"]))
def test_sampled_data_margin_delay_and_cutoff(delay, cutoff, plant, velocity):
    """Any delay_ticks and velocity_cutoff: a finite check, or one error naming the one at
    fault; a delay whose check would take long is refused by its work estimate (item 5)."""
    H = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
    (delay, bad_delay) = delay
    kw = {} if cutoff is None else {"velocity_cutoff": cutoff[0]}
    spoilt = [bad_delay] + ([] if cutoff is None else [cutoff[1] if plant == "elastic" else "velocity_cutoff"])
    if plant == "elastic":
        kw.update(elastic=gtc.ElasticJoints.lwr4plus(), velocity=velocity, samples=1)
    else:
        kw.update(samples=3)
    call = lambda: tuning.sampled_data_margin(robot("lwr4plus"), H, 30.0, 1e-3, K=10 * H, delay_ticks=delay, plant=plant,
                                              warn=False, **kw)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = call()
    except ALLOWED as e:
        msg = str(e)
        assert any(s is not None and names(msg, s) for s in spoilt), f"delay {delay!r}, cutoff {cutoff!r} ({plant}): {msg[:300]}"
        assert "\n" not in msg and "incompatible function arguments" not in msg, msg
        return
    assert all(s is None for s in spoilt) or (delay in (57, 58) and bad_delay == "delay_ticks" and spoilt[1:] in ([], [None])), \
        f"accepted: delay {delay!r}, cutoff {cutoff!r} ({plant})"
    assert finite(out), out


# the command line: gtc gains and gtc info -----------------------------------------------

OPTION_SPOILS = ("nan", "inf", "-inf", "-1", "0", "1e300", "-1e300", "1e-300", "abc", "", "1,2", "1,2,3,4,5,6,7,8", "1e6",
                 "3000", "58", "1.5", "1e9", "1000000000", "0x10", "100H", "-30H", "2")
GAINS_BASE = {"--H": "15,15,15,6,3,1.5,1.5", "--Omega": "30", "--K": "10H"}
GAINS_OPTIONS = ("--K", "--K-eff", "--Omega", "--H", "--alpha", "--q", "--qd", "--dt", "--delay-ticks", "--velocity-cutoff",
                 "--armature", "--robot")


def option_named(message: str, option: str) -> bool:
    return re.search(rf"(?<![A-Za-z0-9_-]){re.escape(option)}(?![A-Za-z0-9_-])", message) is not None


def cli_outcome(argv, option):
    """gtc ARGV: rc 0 with finite JSON, or rc 2 with one error line naming `option`
    (argparse's own: usage lines, then `argument OPTION: ...`); never a traceback."""
    import contextlib
    import io
    import json

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            rc = gtc.cli.main(argv)
            parsed = True
        except SystemExit as e:  # argparse's refusal of a value it cannot convert
            rc, parsed = e.code, False
    lines = [line for line in err.getvalue().splitlines() if not line.startswith("gtc: warning:")]
    if rc == 0:
        assert not lines, f"{argv}: rc 0 with errors: {lines}"
        data = json.loads(out.getvalue(), parse_constant=lambda c: pytest.fail(f"{argv}: {c} in the output"))
        return data
    assert rc == 2, f"{argv}: rc {rc}: {err.getvalue()[-500:]}"
    error = lines[-1] if not parsed else (lines[0] if len(lines) == 1 else pytest.fail(f"{argv}: not one line: {lines}"))
    assert option is not None, f"{argv}: valid options refused: {error}"
    # the option, or the library's name of it inside a formula (gamma = K / (H Omega): expected > -1)
    library = option.lstrip("-").replace("-", "_")
    assert option_named(error, option) or (f"{option}:" not in error and re.search(rf"[=(/] ?{library}\b", error)), \
        f"{argv}: the error does not name {option}: {error}"
    return None


@FUZZ
@given(data=st.data(), option=st.sampled_from((None,) + GAINS_OPTIONS), value=st.sampled_from(OPTION_SPOILS),
       plant=st.sampled_from(["rigid", "elastic"]))
def test_gains_command_line(data, option, value, plant):
    opts = dict(GAINS_BASE, **{"--plant": plant})
    if option == "--alpha":
        del opts["--H"]
        opts["--K"] = "100"
    if option == "--K-eff":
        del opts["--K"]
    if option == "--velocity-cutoff":
        opts["--plant"] = "elastic"
    if option is not None:
        opts[option] = value
    argv = ["gains"] + [x for k, v in opts.items() for x in (k, v)] + ["--json"]
    # a value that merely looks odd may be valid (K = 0, q = 1e300): then it must work
    cli_outcome(argv, option)


INFO_OPTIONS = {"--repetitions": ("0", "-1", "1001", "1000000000", "1e9", "nan", "abc", "", "2", "1"),
                "--armature": OPTION_SPOILS, "--lock": ("x", "", "a1"), "--ee-frame": ("nope", "", "lwr_link_5")}


@FUZZ
@given(data=st.data(), option=st.sampled_from((None,) + tuple(INFO_OPTIONS)))
def test_info_command_line(data, option):
    argv = ["info", "lwr4plus", "--repetitions", "1", "--json"]
    if option is not None:
        value = data.draw(st.sampled_from(INFO_OPTIONS[option]))
        if option == "--repetitions":
            argv[3] = value
        else:
            argv += [option, value]
    cli_outcome(argv, option)
