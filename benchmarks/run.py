"""make bench: gtc's speed against its floors and its peers, as ratios that cannot contradict themselves.

Every row is a pair (A, B) measured alternately in one process (A B, B A, ...
over many short rounds) and reported as the median of the per-round ratios
time(A) / time(B) with its spread; benchmarks/bookkeeping.py works out the
ratios and marks a row "inconsistent" when a part takes longer than its whole,
a spread is wider than the effect the row is meant to show, or a side reports a
problem. Writes benchmarks/RESULTS.md and benchmarks/results.json (every sample)
and, on a full run, the "Measured cost" block of the docs site (docs/performance.rst).
Nothing is asserted.

    python benchmarks/run.py [--quick] [--out benchmarks/RESULTS.md] [--compare OLD.json]
    python benchmarks/run.py --render     # rewrite RESULTS.md and the docs' cost block from results.json

Adding a row is one line in PAIRS: Pair(section, side A, side B, source=...,
contains=..., difference=..., target=...). The sides must be measured by the
same process ("source"):
  - "cpp": a side of bench_core.cpp (`build/py/bench_core <urdf> <name> --list`
    names them; a new one is a lambda in its `sides` map); run on both arms;
  - "python": a side of python_sides() below: (robot, batch, units, check);
  - "dask": benchmarks/sweep_throughput.py (measure, machine_parallel);
  - benchmarks/python_overhead.py, when present, is run as it is: it prints one
    JSON object per line, {"kind": "pair", "a": name, "b": name, "a_samples": [...],
    "b_samples": [...] (per-round times per call), and optionally "unit" ("ns", the
    default, "us", "ms" or "s"), "robot", "check" (a problem, "" if none), "contains",
    "difference", "target": ["<=", 2.0]}; each becomes a row of the "Python overhead"
    section. It is run as `python benchmarks/python_overhead.py [--quick]`.
A new benchmark program (an elastic plant, an adaptive controller) either adds
its sides to bench_core, or prints the same "pair" lines and gets one line in
FOREIGN: (path from the repository root, section); a .py file runs with this
Python, anything else is executed; a missing one is noted, not an error.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from importlib.metadata import version
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bookkeeping as bk  # noqa: E402
from bookkeeping import Pair  # noqa: E402
from paired import alternate  # noqa: E402

import gtc  # noqa: E402
from gtc.models import examples, lwr4plus  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BENCH_CORE = ROOT / "build" / "py" / "bench_core"
# programs that measure their own pairs and print them as JSON lines (see above)
FOREIGN = [
    ("benchmarks/python_overhead.py", "Python overhead"),
    ("benchmarks/elastic.py", "Elastic plant"),
    ("benchmarks/fr3_loop.py", "FR3 loop (gtc.hardware)"),
    ("benchmarks/identify.py", "Identification (regressor stacking)"),
]
PANDA_LOCK = ("panda_finger_joint1", "panda_finger_joint2")
# armature [kg m^2]: uniform, so that semi-implicit Euler at 1 kHz is stable with the
# gains below (the LWR's 0.005 at the wrist is past the sampled-data limit for Euler)
PANDA_ARMATURE, LWR_ARMATURE = 0.1, 0.02
BATCH = 50  # C++ calls or control steps per batch: about 0.1 ms, short against the scheduler's slices

ONE_CALL, WHERE, LOOP, PY, DASK = "One call", "Where the time goes", "Closed loop at 1 kHz", "Python", "Sweeps on Dask"
PAIRS = [
    # the controller tick against its floor and its parts
    Pair(ONE_CALL, "GTC tick", "pinocchio::rnea"),
    Pair(ONE_CALL, "GTC tick", "gtc::passivityTorque", contains=True),
    Pair(ONE_CALL, "naive GTC tick (crba + coriolis + gravity)", "GTC tick", difference=True),
    Pair(ONE_CALL, "task-space tick (34)", "GTC tick"),
    # the passivity regressor against Pinocchio's RNEA regressor (issue 14: at most 1.5x one call),
    # the adaptive tick against the GTC tick (issue 14: at most 5x)
    Pair(ONE_CALL, "gtc::passivityRegressor", "pinocchio::computeJointTorqueRegressor", target=("<=", 1.5)),
    Pair(ONE_CALL, "three-call polarization of computeJointTorqueRegressor", "gtc::passivityRegressor", difference=True),
    Pair(ONE_CALL, "adaptive tick (gradient)", "GTC tick", target=("<=", 5.0)),
    Pair(ONE_CALL, "adaptive tick (natural)", "GTC tick", target=("<=", 5.0)),
    Pair(ONE_CALL, "adaptive tick (natural, last body)", "GTC tick", target=("<=", 5.0)),
    # forward dynamics: the plant's two methods
    Pair(ONE_CALL, "pinocchio::aba", "pinocchio::rnea"),
    Pair(ONE_CALL, "gtc::forwardDynamics (aba)", "pinocchio::aba", contains=True),
    Pair(ONE_CALL, "gtc::forwardDynamicsCholesky", "gtc::forwardDynamics (aba)", difference=True),
    # a control step of the C++ rollout against the work it cannot avoid
    Pair(WHERE, "gtc rollout (Euler)", "floor: GTC tick + 1 FD", contains=True),
    Pair(WHERE, "gtc rollout (RK4)", "floor: GTC tick + 4 FD", contains=True),
    Pair(WHERE, "gtc rollout (Euler, cholesky)", "gtc rollout (Euler, aba)", difference=True),
    Pair(WHERE, "gtc rollout (RK4, cholesky)", "gtc rollout (RK4, aba)", difference=True),
    Pair(WHERE, "gtc::forwardDynamicsCholesky", "mj_forward", difference=True),
    # the closed loop against MuJoCo stepping the same arm with no controller
    Pair(LOOP, "gtc rollout (Euler)", "mj_step (Euler)", difference=True, target=("<=", 1.0)),
    Pair(LOOP, "gtc rollout (RK4)", "mj_step (RK4)", difference=True),
    Pair(LOOP, "gtc rollout (Euler)", "mj_step (Euler) + GTC tick"),
    Pair(LOOP, "mj_step (Euler) + GTC tick", "mj_step (Euler)", contains=True),
    # what a Python user sees
    Pair(PY, "gtc.simulate (RK4)", "Python loop: naive GTC + RK4 with pin.aba", source="python", difference=True),
    Pair(PY, "gtc.simulate (Euler)", "Python loop: naive GTC + mj_step (Euler)", source="python", difference=True),
    Pair(PY, "naive GTC in numpy with pin", "GTC.torque (Python)", source="python", difference=True),
    # sweeps
    Pair(DASK, "sweep, 2 workers", "sweep, 1 worker", source="dask", difference=True),
    Pair(DASK, "2 CPU-bound processes at once", "1 CPU-bound process", source="dask"),
]


# --- the machine ----------------------------------------------------------------------------------

def _read(path: str) -> str:
    try:
        return Path(path).read_text().strip()
    except OSError:
        return ""


def load_average() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def machine(load_before: str) -> dict:
    cpu = next((line.split(":", 1)[1].strip() for line in _read("/proc/cpuinfo").splitlines()
                if line.startswith("model name")), "unknown")
    mhz = next((line.split(":", 1)[1].strip() for line in _read("/proc/cpuinfo").splitlines()
                if line.startswith("cpu MHz")), "")
    governor = _read("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor") or "not visible (no cpufreq in this VM)"
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    versions = (f"gtc {gtc.__version__}, pin {version('pin')}, mujoco {version('mujoco')}, numpy {np.__version__}, "
                f"dask {version('dask')}, Python {platform.python_version()}, {gcc}")
    return {"cpu": cpu + (f" at {float(mhz):.0f} MHz" if mhz else ""), "cores": os.cpu_count(), "governor": governor,
            "load_before": load_before, "load_after": load_average(), "versions": versions}


# --- C++: bench_core on both arms -----------------------------------------------------------------

def mujoco_urdf(xml: str, locked=()) -> str:
    """The arm for MuJoCo's URDF import: no meshes (dynamics only), locked joints fixed at 0."""
    root = ET.fromstring(xml)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    for joint in root.iter("joint"):
        if joint.get("name") in locked:
            joint.set("type", "fixed")
    return ET.tostring(root, encoding="unicode")


def bench_core(urdf: Path, mj_urdf: Path, name: str, args, rounds: int, latency: int) -> list:
    """One bench_core process: every C++ pair of PAIRS for one arm; its JSON lines."""
    cmd = [str(BENCH_CORE), str(urdf), name, *args, "--mujoco", str(mj_urdf), "--rounds", str(rounds),
           "--batch", str(BATCH), "--latency", str(latency)]
    for p in PAIRS:
        if p.source == "cpp":
            cmd += ["--pair", p.a, p.b]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"bench_core failed (exit {res.returncode}): {res.stderr[-2000:]}")
    return [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]


def cpp_rows(arms, rounds: int, passes: int, latency: int):
    """The C++ pairs on every arm, in `passes` bench_core runs per arm taken in turn
    (arm 1, arm 2, arm 1, ...), so that the rounds of each pair spread over the whole
    C++ phase and a passing disturbance (another process's burst) touches a part of
    each pair's rounds instead of all the rounds of a few pairs."""
    samples, checks, latency_rows, same_arm = {}, {}, [], []
    for k in range(passes):
        for urdf, mj_urdf, name, args in arms:
            for d in bench_core(urdf, mj_urdf, name, args, max(1, rounds // passes), latency if k == 0 else 0):
                if d["kind"] == "pair":
                    a, b = samples.setdefault((name, d["a"], d["b"]), ([], []))
                    a += d["a_samples"]
                    b += d["b_samples"]
                    checks[(name, d["a"], d["b"])] = checks.get((name, d["a"], d["b"])) or d["check"]
                elif d["kind"] == "latency":
                    latency_rows.append(d)
                elif d["kind"] == "same_arm" and k == 0:
                    same_arm.append(d)
    rows = []
    for _, _, name, _ in arms:
        for p in (p for p in PAIRS if p.source == "cpp"):
            a, b = samples[(name, p.a, p.b)]
            rows.append(bk.row(p, name, a, b, side_check=checks[(name, p.a, p.b)]))
    return rows, latency_rows, same_arm


# --- Python: the same process measures both sides -------------------------------------------------

def naive_gtc(model, data, K, Omega, H):
    import pinocchio as pin

    def tau(q, qd, q_des, qd_des, qdd_des):
        q_err = q - q_des
        qd_ref = qd_des - Omega * q_err
        qdd_ref = qdd_des - Omega * (qd - qd_des)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, qd)
        g = pin.computeGeneralizedGravity(model, data, q)
        return M @ qdd_ref + C @ qd_ref + g - K * q_err - H * (qd - qd_ref)

    return tau


def python_sides(quick: bool) -> dict:
    """name -> (robot, batch, units, check): each batch does `units` calls or control
    steps; check() says what went wrong in the last batch ("" when nothing)."""
    import mujoco
    import pinocchio as pin

    sides = {}
    # single calls on the Panda
    panda = gtc.Robot.example("panda", armature=PANDA_ARMATURE)
    full = pin.buildModelFromUrdf(str(examples.spec("panda").path()))
    pmodel = pin.buildReducedModel(full, [full.getJointId(j) for j in PANDA_LOCK], pin.neutral(full))
    pmodel.armature[:] = PANDA_ARMATURE
    pdata = pmodel.createData()
    n = panda.nv
    rng = np.random.default_rng(1)
    q, qd = rng.uniform(-0.5, 0.5, n), rng.uniform(-1, 1, n)
    q_des, qd_des, qdd_des = q + 0.01, rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    K, Omega, H = np.full(n, 500.0), np.full(n, 30.0), np.full(n, 10.0)
    ctrl = gtc.GTC(panda, K=K, Omega=Omega, H=H)
    out = np.empty(n)
    naive = naive_gtc(pmodel, pdata, K, Omega, H)
    # batches of about 0.3 ms, like bench_core's
    def repeat(f, calls):
        def batch():
            for _ in range(calls):
                f()
        return batch

    ok = lambda: ""  # noqa: E731
    sides["GTC.torque (Python)"] = ("panda", repeat(lambda: ctrl.torque(q, qd, q_des, qd_des, qdd_des, out=out), 100), 100, ok)
    sides["naive GTC in numpy with pin"] = ("panda", repeat(lambda: naive(q, qd, q_des, qd_des, qdd_des), 15), 15, ok)

    # loops at 1 kHz on the LWR, one motion
    lwr = gtc.Robot.lwr4plus("cad", armature=LWR_ARMATURE)
    model = pin.buildModelFromXML(lwr4plus.urdf("cad"))
    model.armature[:] = LWR_ARMATURE
    data = model.createData()
    n = lwr.nv
    K, Omega, H = np.full(n, 500.0), np.full(n, 30.0), np.full(n, 10.0)
    naive = naive_gtc(model, data, K, Omega, H)
    T = 200 if quick else 1000
    dt = 1e-3
    t = np.arange(T) * dt
    w = 2 * np.pi * 0.5
    qr = 0.2 * np.sin(w * t)[:, None] * np.ones(n)
    qdr = 0.2 * w * np.cos(w * t)[:, None] * np.ones(n)
    qddr = -0.2 * w * w * np.sin(w * t)[:, None] * np.ones(n)

    state = {}

    def pin_loop():
        q, qd = qr[0].copy(), qdr[0].copy()
        for k in range(T):
            tau = naive(q, qd, qr[k], qdr[k], qddr[k])
            a1 = pin.aba(model, data, q, qd, tau)
            q2, v2 = q + dt / 2 * qd, qd + dt / 2 * a1
            a2 = pin.aba(model, data, q2, v2, tau)
            q3, v3 = q + dt / 2 * v2, qd + dt / 2 * a2
            a3 = pin.aba(model, data, q3, v3, tau)
            q4, v4 = q + dt * v3, qd + dt * a3
            a4 = pin.aba(model, data, q4, v4, tau)
            q = q + dt / 6 * (qd + 2 * v2 + 2 * v3 + v4)
            qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        state["pin"] = q

    mj = mujoco.MjModel.from_xml_string(mujoco_urdf(lwr4plus.urdf("cad")))
    mj.dof_armature[:] = LWR_ARMATURE
    mj.dof_damping[:] = 0.0
    mj.opt.timestep = dt
    mj.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    mj.jnt_limited[:] = 0
    mjd = mujoco.MjData(mj)

    def mujoco_loop():
        mujoco.mj_resetData(mj, mjd)
        mjd.qpos[:], mjd.qvel[:] = qr[0], qdr[0]
        for k in range(T):
            mjd.qfrc_applied[:] = naive(mjd.qpos, mjd.qvel, qr[k], qdr[k], qddr[k])
            mujoco.mj_step(mj, mjd)
        state["mujoco"] = mjd.qpos.copy()

    def tracked(key):
        def check():
            err = np.abs(state[key] - qr[-1]).max()
            return "" if err < 0.1 else f"the {key} loop lost the trajectory (|q_err| = {err:.3g} rad)"
        return check

    def simulate(integrator):
        sc = gtc.Scenario(robot=lwr, controller=gtc.GTC(lwr, K=K, Omega=Omega, H=H),
                          trajectory=gtc.Sampled(t, qr, qdr, qddr), duration=T * dt, log_lyapunov=False,
                          plant=gtc.PlantSpec(integrator=integrator))
        def run():
            state[integrator] = gtc.simulate(sc, raise_on_failure=False).message
        return run

    def succeeded(key):
        return lambda: state[key] and f"gtc.simulate stopped: {state[key]}"

    sides["Python loop: naive GTC + RK4 with pin.aba"] = ("lwr4plus", pin_loop, T, tracked("pin"))
    sides["Python loop: naive GTC + mj_step (Euler)"] = ("lwr4plus", mujoco_loop, T, tracked("mujoco"))
    sides["gtc.simulate (RK4)"] = ("lwr4plus", simulate("rk4"), T, succeeded("rk4"))
    sides["gtc.simulate (Euler)"] = ("lwr4plus", simulate("semi_implicit_euler"), T, succeeded("semi_implicit_euler"))
    return sides


def python_rows(quick: bool, passes: int):
    """The Python pairs; each gets as many rounds as fit in about 3 s (0.3 s in --quick),
    5 to 201, taken in `passes` turns over the pairs (as cpp_rows does)."""
    sides = python_sides(quick)
    pairs = [p for p in PAIRS if p.source == "python"]
    plan = []
    for p in pairs:
        (_, fa, _, _), (_, fb, _, _) = sides[p.a], sides[p.b]
        t0 = time.perf_counter()
        fa()
        fb()
        plan.append(int(min(201, max(5, (0.3 if quick else 3.0) / (time.perf_counter() - t0)))))
    samples = {p: ([], []) for p in pairs}
    for _ in range(passes):
        for p, rounds in zip(pairs, plan):
            (_, fa, ua, _), (_, fb, ub, _) = sides[p.a], sides[p.b]
            a, b = alternate(fa, ua, fb, ub, max(1, rounds // passes))
            samples[p][0].extend(a)
            samples[p][1].extend(b)
    rows = []
    for p in pairs:
        (robot, _, _, ca), (_, _, _, cb) = sides[p.a], sides[p.b]
        rows.append(bk.row(p, robot, *samples[p], side_check=ca() or cb()))
    return rows


def dask_rows(quick: bool):
    import sweep_throughput

    rounds = 3 if quick else 9
    measured = {}
    for d in (sweep_throughput.measure(rounds, quick), sweep_throughput.machine_parallel(rounds)):
        measured[(d["a"], d["b"])] = d
    rows = []
    for p in (p for p in PAIRS if p.source == "dask"):
        d = measured[(p.a, p.b)]
        rows.append(bk.row(p, d["robot"], d["a_samples"], d["b_samples"], side_check=d["check"]))
    return rows


NS_PER = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}


def foreign_rows(rel: str, section: str, quick: bool):
    """Rows from a program that prints paired samples as JSON lines (see the module docstring)."""
    script = ROOT / rel
    if not script.exists():
        return [], f"{rel} is not on this branch: its ratios were not measured."
    cmd = [sys.executable, str(script)] if script.suffix == ".py" else [str(script)]
    res = subprocess.run([*cmd, *(["--quick"] if quick else [])], capture_output=True, text=True, cwd=ROOT)
    if res.returncode != 0:
        return [], f"{rel} failed (exit {res.returncode}): {res.stderr.strip()[-500:]}"
    rows = []
    for line in res.stdout.splitlines():
        line = line.strip()
        if not line.startswith("{"):
            continue
        d = json.loads(line)
        if d.get("kind", "pair") != "pair" or "a_samples" not in d or "b_samples" not in d:
            continue
        target = tuple(d["target"]) if d.get("target") else None
        scale = NS_PER.get(d.get("unit", "ns"))
        if scale is None:
            return [], f"{rel} printed the unit {d['unit']!r}; expected one of {', '.join(NS_PER)}."
        p = Pair(section, str(d["a"]), str(d["b"]), source=script.stem, contains=bool(d.get("contains", False)),
                 difference=bool(d.get("difference", False)), target=target)
        rows.append(bk.row(p, str(d.get("robot", "-")), [x * scale for x in d["a_samples"]],
                           [x * scale for x in d["b_samples"]], side_check=str(d.get("check", ""))))
    if not rows:
        return [], f"{rel} printed no pair (expected JSON lines with a, b, a_samples, b_samples)."
    return rows, ""


# --- the run --------------------------------------------------------------------------------------

def setup_text(same_arm) -> str:
    diffs = ", ".join(f"{d['robot']} {d['qacc_relative_difference']:.1e}" for d in same_arm)
    return (
        f"\nArms: Franka Panda (example-robot-data, fingers locked, armature {PANDA_ARMATURE} kg m^2) and the KUKA "
        f"LWR IV+ (CAD set, armature {LWR_ARMATURE} kg m^2). Controller gains: K = 500, Omega = 30, H = 10. A C++ batch "
        f"is {BATCH} calls, or {BATCH} control steps at 1 kHz of a swing on every joint with the full log (no V); the "
        "plant's forward dynamics is its default (CRBA + LDL^T + RNEA) unless a side names it; the floor of a step is the GTC tick plus the plant's forward dynamics (1 evaluation for Euler, 4 for "
        "RK4) and nothing else. MuJoCo (linked into bench_core, timed in C like gtc) loads the same URDF without meshes, "
        "with gtc's armature, no joint damping and no limits, Euler or RK4 at 1 ms; it steps with no controller "
        "(`mj_step (Euler) + GTC tick` adds gtc's tick). MuJoCo's qacc against gtc's at one state, relative: "
        f"{diffs or 'not checked'}."
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few rounds (a smoke run); the docs' cost block is left alone")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "RESULTS.md"))
    parser.add_argument("--compare", default=None, help="a results.json of an earlier run to compare with")
    parser.add_argument("--render", action="store_true",
                        help="measure nothing: rewrite RESULTS.md and the docs' cost block from benchmarks/results.json")
    args = parser.parse_args(argv)
    if args.render:
        results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
        (ROOT / "benchmarks" / "RESULTS.md").write_text(bk.results_markdown(results))
        page = ROOT / bk.COST_PAGE
        page.write_text(bk.replace_block(page.read_text(), bk.cost_block(results)))
        print(f"rewrote benchmarks/RESULTS.md and the 'Measured cost' block of {bk.COST_PAGE} from benchmarks/results.json")
        return 0
    out = Path(args.out)
    out_json = out.with_suffix(".json") if out.name != "RESULTS.md" else out.parent / "results.json"
    default_out = out.resolve() == (ROOT / "benchmarks" / "RESULTS.md").resolve()
    previous = Path(args.compare) if args.compare else (out_json if default_out and out_json.exists() else None)
    previous = json.loads(previous.read_text()) if previous else None

    rounds = 11 if args.quick else 300  # C++ rounds per pair (about 0.1 ms per side and round)
    load_before = load_average()
    notes = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        panda_xml = examples.spec("panda").path().read_text()
        (tmp / "lwr.urdf").write_text(lwr4plus.urdf("cad"))
        (tmp / "lwr_mj.urdf").write_text(mujoco_urdf(lwr4plus.urdf("cad")))
        (tmp / "panda_mj.urdf").write_text(mujoco_urdf(panda_xml, PANDA_LOCK))
        print("C++ pairs ...", flush=True)
        arms = [
            (examples.spec("panda").path(), tmp / "panda_mj.urdf", "panda",
             ("--locked", ",".join(PANDA_LOCK), "--armature", str(PANDA_ARMATURE))),
            (tmp / "lwr.urdf", tmp / "lwr_mj.urdf", "lwr4plus", ("--armature", str(LWR_ARMATURE))),
        ]
        rows, latency, same_arm = cpp_rows(arms, rounds, 1 if args.quick else 6, 100_000 if args.quick else 1_000_000)
    print("Python pairs ...", flush=True)
    rows += python_rows(args.quick, 1 if args.quick else 3)
    for rel, section in FOREIGN:
        print(f"{rel} ...", flush=True)
        r, note = foreign_rows(rel, section, args.quick)
        rows += r
        if note:
            notes.append(note)
    if args.quick:
        notes.append("Sweeps on Dask: not measured in --quick.")
    else:
        print("Dask pairs ...", flush=True)
        rows += dask_rows(args.quick)
        if _read("/proc/sys/kernel/sched_autogroup_enabled") == "1":
            notes.append(
                "Sweeps on Dask: this kernel schedules by session (sched_autogroup_enabled = 1), so the driver and "
                "every worker of a run share one session's share of the CPU; while other sessions are busy, 2 workers "
                "cannot use much more than one core, and their speed-up stays near 1 (the second Dask row shows what "
                "the machine gave two processes of this session at that time).")

    results = {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "quick": args.quick,
        "machine": machine(load_before),
        "setup": setup_text(same_arm),
        "rows": rows,
        "latency": latency,
        "notes": notes,
        "readme_notes": [n for n in notes if any(rel in n for rel, _ in FOREIGN)],
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(bk.results_markdown(results))
    out_json.write_text(bk.dumps(results))
    print(bk.results_markdown(results))
    print(f"wrote {out} and {out_json}")
    if default_out and not args.quick:
        page = ROOT / bk.COST_PAGE
        page.write_text(bk.replace_block(page.read_text(), bk.cost_block(results)))
        print(f"updated the 'Measured cost' block of {page}")
    if previous:
        both = bk.compare_runs(previous["rows"], rows)
        agreeing = sum(ok for _, _, ok in both)
        print(f"\nagainst the earlier run ({previous['date']}): {agreeing} of {len(both)} ratios agree within their 25-75 % spreads")
        for r1, r2, ok in both:
            if not ok:
                print(f"  differs: {r2['robot']}: {bk.pair_of(r2).title}: {r1['ratio']['median']:.2f} "
                      f"({r1['ratio']['p25']:.2f}-{r1['ratio']['p75']:.2f}) then {r2['ratio']['median']:.2f} "
                      f"({r2['ratio']['p25']:.2f}-{r2['ratio']['p75']:.2f})")
    bad = [r for r in rows if r["inconsistent"]]
    print(f"{len(bad)} inconsistent row(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
