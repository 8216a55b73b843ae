"""The property-based fuzz test (tests/test_fuzz.py) on the adaptive and elastic surfaces.

Each example starts from valid arguments of gtc.AdaptiveGTC (law, Gamma, gamma,
sigma, bodies, the nearest_physical floor of its start, ...) or of the elastic
plant (gtc.ElasticJoints, PlantSpec(model="elastic")) and spoils at most one of
them. Every call -- the constructor and a rollout of a few milliseconds -- must
then return finite numbers (or a failed run with its message), or raise
ValueError, TypeError or a gtc exception whose message names the spoilt argument
(not nanobind's signature dump). The valid case must succeed. Settings as in
tests/test_fuzz.py (GTC_FUZZ_EXAMPLES, GTC_FUZZ_RANDOM, GTC_FUZZ_SHRINK).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from test_fuzz import FUZZ, SPOILS, outcome, spoil

import gtc
from gtc.control import adaptive

H7 = np.array([50, 50, 50, 20, 10, 5, 5.0])
Q0 = np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0])
# a scalar argument made bad (or merely extreme: then it must work)
SCALAR_SPOILS = {"negative": -1.0, "zero": 0.0, "nan": math.nan, "inf": math.inf, "huge": 1e300, "tiny": 1e-300,
                 "string": "abc", "none": None, "complex": 1 + 1j, "list": [1.0, 2.0], "bool": True, "int_big": 2**40}


@functools.lru_cache(maxsize=None)
def lwr(inertia: str = "cad") -> gtc.Robot:
    return gtc.Robot.lwr4plus(inertia)


def rollout(ctrl, robot, duration: float, plant=None, dt: float = 1e-3):
    """A rollout of a few ticks: its arrays (success) or [] (a failed run, with a message)."""
    traj = gtc.SumOfCosines(Q0, [0.2 * np.ones(7)], [1.0], duration=1.0)
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=traj, duration=duration, dt=dt,
                      plant=plant or gtc.PlantSpec(payload=gtc.Payload(1.0)), name="fuzz")
    res = gtc.simulate(sc, raise_on_failure=False)
    if not res.success:
        assert res.message, "a failed run without a message"
        return []
    out = [res.q, res.qd, res.tau_cmd, res.tau_applied, res.metrics["rms_q_err"]]
    if res.pi_hat is not None:
        out += [res.pi_hat, float(res.metrics["frozen_steps"])]
    if res.theta is not None:
        out += [res.theta, res.tau_J, res.tau_m]
    return out


# the adaptive GTC ------------------------------------------------------------------------


def ticks(ctrl, x, k: int = 3):
    """k torques and the estimate; a diverged estimate is the documented RuntimeError
    naming the parameter (AdaptiveGTC.torque), a stop like a failed run."""
    try:
        return [ctrl.torque(**x) for _ in range(k)] + [ctrl.parameters]
    except RuntimeError as e:
        assert "torque: " in str(e) and ("diverged" in str(e) or "not finite" in str(e)), str(e)
        return []

ADAPTIVE_ARGS = ("law", "Gamma", "gamma", "sigma", "dead_zone", "dt", "bodies", "nearest_physical", "lower", "upper",
                 "theta0", "armature", "friction", "parameters")
BODY_SPOILS = (1.5, [1.5], [], "lwr_link_9", [7], [True], {"lwr_link_7"}, None, np.array([6]), "lwr_link_7", [-1],
               ["lwr_link_7", "lwr_link_7"], b"x", [None])


def adaptive_valid(draw, law: str) -> dict:
    """Valid arguments of the chosen law (the start from the CAD set: physical)."""
    bodies = draw(st.sampled_from([["lwr_link_7"], [5, 6], None]))
    kw = dict(K=10 * H7, Omega=30.0, H=H7, law=law, dt=1e-3, bodies=bodies, sigma=draw(st.sampled_from([0.0, 0.5])),
              dead_zone=draw(st.sampled_from([0.0, 1e-4])))
    if law == "gradient":
        kw["Gamma"] = draw(st.floats(1e-4, 1e-1))
    else:
        kw["gamma"] = draw(st.floats(0.2, 5.0))
    return kw


def adaptive_spoil(draw, name: str, kw: dict):
    """kw with `name` spoilt; returns the name an error must carry (None: the value is valid)."""
    law = kw["law"]
    pa = 10 * (7 if kw["bodies"] is None else len(kw["bodies"]))
    if name == "law":
        kw["law"] = draw(st.sampled_from(["newton", None, 3, ["gradient"], ""]))
        return "law"
    if name in ("Gamma", "gamma"):
        valid = kw.get(name, 0.5)
        if law == "gradient" and name == "gamma" or law == "natural" and name == "Gamma":
            kw[name] = valid  # the other law's gain: refused by name
            return name
        kind = draw(st.sampled_from(["negative", "zero", "nan", "inf", "huge", "shape", "string", "none", "complex",
                                     "list", "3d"]))
        if kind == "3d":
            kw[name] = np.ones((2, 2, 2))
        elif kind in ("negative", "zero"):
            kw[name] = -abs(valid) if kind == "negative" else 0.0
        else:
            size = pa if name == "Gamma" else (7 if kw["bodies"] is None else len(kw["bodies"]))
            kw[name] = spoil(draw, kind, np.full(size, float(valid)))
        return name
    if name in ("sigma", "dead_zone", "dt"):
        kw[name] = SCALAR_SPOILS[draw(st.sampled_from(sorted(SCALAR_SPOILS)))]
        return name
    if name == "bodies":
        kw["bodies"] = draw(st.sampled_from(BODY_SPOILS))
        return "bodies"
    if name == "nearest_physical":
        kw["_floor"] = SCALAR_SPOILS[draw(st.sampled_from(sorted(SCALAR_SPOILS)))]
        return "min_eigenvalue"
    if name in ("lower", "upper"):
        if law == "natural":
            kw[name] = 0.0
            return name
        kind = draw(st.sampled_from(["nan", "shape", "string", "complex", "object", "inside"]))
        kw[name] = {"lower": 1e9, "upper": -1e9}[name] if kind == "inside" else spoil(draw, kind, np.full(pa, 0.0))
        return name if kind != "inside" else "theta0"  # a start outside the bounds is refused as theta0's
    if name == "theta0":
        start = lwr().inertial_parameters()
        kw["theta0"] = spoil(draw, draw(st.sampled_from(SPOILS)), start)
        return "theta0"
    if name == "armature":
        kw["armature"] = draw(st.sampled_from(["no", 1, None, 0.5, True]))
        return "armature"
    if name == "friction":
        kw["friction"] = draw(st.sampled_from([3, "x", (math.nan, 0.0), (-1.0, 0.0), (0.5,), (0.5, 0.2), (np.ones(3), 0.0)]))
        return "friction"
    if name == "parameters":
        if law == "natural":
            kw["parameters"] = ["mass"]
            return "parameters"
        kw["parameters"] = draw(st.sampled_from([["com"], [], 3, "mass", ["mass", "inertia"], [None]]))
        return "parameters"
    raise AssertionError(name)


def build_adaptive(kw: dict):
    kw = dict(kw)
    robot = lwr()
    floor = kw.pop("_floor", 1e-5)
    bodies = kw["bodies"]
    if "theta0" not in kw:
        # the start: the nearest physical model with this floor, of the adapted bodies when given by index
        by_index = isinstance(bodies, list) and all(isinstance(b, int) and not isinstance(b, bool) for b in bodies)
        kw["theta0"] = adaptive.nearest_physical(robot.inertial_parameters(), floor, bodies=bodies if by_index else None)
    return gtc.AdaptiveGTC(robot, **kw)


@FUZZ
@given(data=st.data(), law=st.sampled_from(["gradient", "natural"]), name=st.sampled_from((None,) + ADAPTIVE_ARGS))
def test_adaptive_gtc(data, law, name):
    kw = adaptive_valid(data.draw, law)
    spoilt = None if name is None else adaptive_spoil(data.draw, name, kw)
    where = f"AdaptiveGTC({law}, {name} = {kw.get(name, kw.get('_floor'))!r})"
    ctrl = outcome(lambda: build_adaptive(kw), spoilt, where)
    if ctrl is None:
        return
    # accepted: a few ticks of the law, by hand and in a rollout (the scenario's dt is the controller's when valid)
    dt = ctrl.dt if np.isfinite(ctrl.dt) and 1e-4 <= ctrl.dt <= 1e-2 else 1e-3
    x = dict(q=Q0 + 0.01, qd=np.full(7, 0.1), q_des=Q0, qd_des=np.zeros(7), qdd_des=np.zeros(7))
    outcome(lambda: ticks(ctrl, x), spoilt, f"{where}.torque")
    outcome(lambda: rollout(ctrl, lwr(), 4 * dt, dt=dt), spoilt if dt != ctrl.dt else None, f"{where} rollout")


# the elastic plant -----------------------------------------------------------------------

VECTOR_FIELDS = ("stiffness", "motor_inertia", "damping", "shaped_inertia", "torque_damping", "gear_ratio")
SCALAR_FIELDS = ("torque_rate", "torque_noise_std", "torque_derivative_cutoff", "max_step_omega")
WHOLE_FIELDS = ("substeps", "encoder_counts")
CHOICE_FIELDS = ("integrator", "position_sensor", "torque_derivative")
ELASTIC_FIELDS = VECTOR_FIELDS + SCALAR_FIELDS + WHOLE_FIELDS + CHOICE_FIELDS + ("motor_friction", "model", "engine")


def elastic_spoil(draw, name: str, ej: dict, spec: dict) -> str:
    """ej (ElasticJoints fields) or spec (PlantSpec fields) with `name` spoilt; the name an error must carry."""
    if name in VECTOR_FIELDS:
        kind = draw(st.sampled_from(SPOILS + ("negative", "zero", "scalar_huge")))
        valid = np.broadcast_to(np.asarray(ej.get(name, 1.0), dtype=float), (7,)).copy()
        if kind == "negative":
            ej[name] = -valid - 1.0
        elif kind == "zero":
            ej[name] = 0.0
        elif kind == "scalar_huge":
            ej[name] = 1e30
        else:
            ej[name] = spoil(draw, kind, valid)
        return name  # "elastic.<name>" from the dataclass, the core's work bound names the rate it comes from
    if name in SCALAR_FIELDS or name in WHOLE_FIELDS:
        ej[name] = SCALAR_SPOILS[draw(st.sampled_from(sorted(SCALAR_SPOILS)))]
        return name  # "elastic.<name>" from the dataclass, "<name>" from the core
    if name in CHOICE_FIELDS:
        ej[name] = draw(st.sampled_from(["joint", None, 1, ""]))
        return f"elastic.{name}"
    if name == "motor_friction":
        ej[name] = draw(st.sampled_from([3, "x", (0.5, 0.2), gtc.Friction(0.5, 0.2, 0.02)]))
        return "motor_friction"
    if name == "model":
        spec["model"] = draw(st.sampled_from(["plastic", None, 1, "rigid"]))
        return "model" if spec["model"] != "rigid" else "elastic"
    if name == "engine":
        spec["engine"] = draw(st.sampled_from(["mujoco", "bullet", None]))
        return "engine"
    raise AssertionError(name)


def elastic_valid(draw) -> dict:
    return dict(torque_noise_std=draw(st.sampled_from([0.0, 0.05])),
                integrator=draw(st.sampled_from(["trapezoidal", "rk4"])),
                position_sensor=draw(st.sampled_from(["motor", "link"])),
                encoder_counts=draw(st.sampled_from([0, 4096])))


@FUZZ
@given(data=st.data(), name=st.sampled_from((None,) + ELASTIC_FIELDS))
def test_elastic_plant(data, name):
    ej, spec = elastic_valid(data.draw), dict(model="elastic")
    spoilt = None if name is None else elastic_spoil(data.draw, name, ej, spec)
    where = f"elastic({name} = {ej.get(name, spec.get(name))!r})"
    robot = lwr("identified")
    ctrl = gtc.GTC(robot, K=10 * H7, Omega=30.0, H=H7)

    def run():
        joints = gtc.ElasticJoints.lwr4plus(**ej)
        plant = gtc.PlantSpec(robot=lwr("cad"), elastic=joints if spec["model"] == "elastic" else None,
                              **{k: v for k, v in spec.items()})
        return rollout(ctrl, robot, 0.003, plant=plant)

    outcome(run, spoilt, where)


@FUZZ
@given(data=st.data(), name=st.sampled_from((None, "stiffness", "motor_inertia", "substeps", "max_step_omega", "base")))
def test_elastic_plant_without_a_base(data, name):
    """ElasticJoints(...) from nothing (base = "none" in TOML): the two required fields, on a robot that is not the LWR."""
    panda = gtc.Robot.example("panda")
    ej = dict(stiffness=data.draw(st.floats(5e3, 2e4)), motor_inertia=data.draw(st.floats(0.1, 2.0)))
    spoilt = None
    if name == "base":  # the LWR's table on another arm: refused, naming elastic
        ej = None
        spoilt = "elastic"
    elif name is not None:
        ej[name] = SCALAR_SPOILS[data.draw(st.sampled_from(sorted(SCALAR_SPOILS)))]
        spoilt = name

    def run():
        ctrl = gtc.PDGravity(panda, K=100.0, D=10.0)
        plant = gtc.PlantSpec(model="elastic", elastic=None if ej is None else gtc.ElasticJoints(**ej))
        traj = gtc.Hold(np.zeros(7))
        sc = gtc.Scenario(robot=panda, controller=ctrl, trajectory=traj, duration=0.003, plant=plant, name="fuzz")
        res = gtc.simulate(sc, raise_on_failure=False)
        return [res.q, res.theta] if res.success else []

    outcome(run, spoilt, f"ElasticJoints({name})")
