"""Gain sweeps and robustness studies on Dask: from a laptop to a cluster.

    gtc sweep sweep.toml [--out DIR] [--scheduler tcp://host:port] [--workers N] [--resume]

A sweep file names a base scenario file and the points to run:

    name = "k-omega"
    base = "lwr_tracking.toml"      # a scenario file, relative to this one
    duration = 3.0                  # optional: override the base's duration [s]
    batch = 4                       # rollouts per Dask task

    [grid]                          # every combination
    k = [-20.0, 0.0, 10.0, 100.0]   # K = k H [1/s]      (controller parameters)
    Omega = [10.0, 30.0]            # [1/s]
    H_scale = [1.0]                 # H = H_scale H_base

    [random]                        # a seeded sample, crossed with the grid
    samples = 8
    seed = 0
    mass_scale = [0.9, 1.1]         # uniform ranges  (plant uncertainty)
    friction_scale = [0.5, 2.0]
    q_noise_std = [0.0, 1e-4]

Parameters: k, Omega, H_scale, alpha (H = alpha M, Omega = alpha) for a GTC
controller, task_K_scale (K_x times this) and task_Omega for a task_gtc one,
adaptation_scale (the adaptation rate times this: Gamma x, or gamma / x) for an
adaptive one (which also takes k, Omega, H_scale); mass_scale, inertia_scale, payload_mass, friction_scale,
q_noise_std, delay_ticks (whole numbers), velocity_cutoff [Hz] for the plant; on an elastic
base plant also stiffness_scale (K_J times this), motor_inertia_scale (B), shaped_inertia_scale
(B_theta) and torque_damping_scale (D) of the torque loop, torque_rate [Hz], torque_noise_std [Nm],
encoder_counts (0: exact) and link_sensor (0: the motor-side position, 1: a link encoder);
amplitude_scale for the trajectory (a sum-of-cosines base). Each point is one rollout of the simulator; its
metrics (RMS and max errors, torque peak, saturation, certificate,
diverged, error) stream to DIR/results/part-*.parquet as batches finish, so
a crash or Ctrl-C loses no finished point and --resume skips what is done
(Ctrl-C closes the cluster and prints how many points are saved and the
command that resumes). Every point is checked when the file is loaded: each
value against its parameter's range, each grid value once, each combination
of parameters against the base scenario (its scenario is built, no rollout);
an error names the key and the point; the plant core of each point is
built as the run builds it (e.g. torque_rate * dt a whole number >= 1).

The folder: a new or empty folder, which gets a manifest (gtc-manifest.json,
gtc._results_dir) naming the parts and the sweep's identity (a hash of the
base scenario's text, and the duration); --resume continues only a gtc sweep
folder of the same identity (a point's id hashes the identity and its
parameters); the working directory, a folder holding files gtc did not write
(a user's best.csv or notes.txt) and a gtc folder of another kind are refused
before anything runs. best.csv (the best point per metric with every swept
parameter) and the plots are gtc's own files there, written atomically and
listed in the manifest.
The embedded default starts a LocalCluster on loopback (one worker process
per core); --scheduler uses an existing cluster; the Python API takes a Client.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import os
import sys
import time
try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from .. import _results_dir

CONTROLLER_PARAMS = ("k", "Omega", "H_scale", "alpha", "task_K_scale", "task_Omega", "adaptation_scale")
PLANT_PARAMS = ("mass_scale", "inertia_scale", "payload_mass", "friction_scale", "q_noise_std",
                "delay_ticks", "velocity_cutoff")
# an elastic base plant ([plant] model = "elastic") only
ELASTIC_PARAMS = ("stiffness_scale", "motor_inertia_scale", "shaped_inertia_scale", "torque_damping_scale",
                  "torque_rate", "torque_noise_std", "encoder_counts", "link_sensor")
PLANT_PARAMS = PLANT_PARAMS + ELASTIC_PARAMS
TRAJECTORY_PARAMS = ("amplitude_scale",)
PARAMS = CONTROLLER_PARAMS + PLANT_PARAMS + TRAJECTORY_PARAMS
METRICS = ("rms_q_err", "max_q_err", "rms_qd_err", "max_qd_err", "tau_peak", "saturated_ticks",
           "rms_position_err", "rms_orientation_err")  # the last two for task-space runs


# the values a parameter may take, checked at load for every grid value and both
# ends of a random range: "> 0" unless listed here
_DOMAINS = {"k": "finite", "amplitude_scale": "finite", "task_K_scale": ">= 0",
            "payload_mass": ">= 0", "friction_scale": ">= 0", "q_noise_std": ">= 0",
            "delay_ticks": ">= 0", "torque_noise_std": ">= 0", "encoder_counts": ">= 0", "link_sensor": ">= 0"}


def _in_domain(key: str, x: float) -> bool:
    d = _DOMAINS.get(key, "> 0")
    return math.isfinite(x) and (d == "finite" or (x >= 0 if d == ">= 0" else x > 0))


def _domain_text(key: str) -> str:
    d = _DOMAINS.get(key, "> 0")
    return "finite numbers" if d == "finite" else f"finite numbers {d}"


class SweepFileError(ValueError):
    pass


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) during run_sweep: every finished point is saved (`saved` of
    `total` points in `results`), the cluster is closed, and a run with resume=True
    continues where this one stopped."""

    def __init__(self, saved: int, total: int, results: Path):
        super().__init__(f"interrupted: {saved} of {total} points saved in {results}")
        self.saved, self.total, self.results = saved, total, results


@dataclass(frozen=True)
class SweepSpec:
    name: str
    base_text: str  # the base scenario file, as text (workers need no shared disk)
    base_dir: str
    duration: Optional[float]
    batch: int
    points: tuple  # of dicts

    @property
    def identity(self) -> dict:
        """What every point shares besides its parameters: a hash of the base
        scenario file's text and the duration (None: the base's). Recorded in the
        sweep folder's manifest; --resume needs the same."""
        return {"base_sha256": hashlib.sha256(self.base_text.encode()).hexdigest()[:16], "duration": self.duration}

    def point_id(self, p: dict) -> str:
        """The point's id: a hash of its parameters and of the sweep's identity
        (a point of another base scenario or duration has another id)."""
        key = {"identity": self.identity, "point": p}
        return hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]

    def swept(self) -> tuple:
        """The parameters this sweep varies, in the order of PARAMS."""
        return tuple(k for k in PARAMS if any(k in p for p in self.points))


def _numbers(key, v):
    if not isinstance(v, list) or not v or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise SweepFileError(f"{key}: expected a non-empty list of numbers, got {v!r}")
    return [float(x) for x in v]


def load_sweep(path) -> SweepSpec:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise SweepFileError(f"{path}: not valid TOML: {e}") from None
    except OSError as e:
        raise SweepFileError(f"sweep: cannot read the sweep file {str(path)!r}: {e.strerror or e}") from None
    known = {"name", "base", "duration", "batch", "grid", "random"}
    for k in data:
        if k not in known:
            raise SweepFileError(f"{k}: unknown key at the top level; expected one of {', '.join(sorted(known))}")
    if "base" not in data or not isinstance(data["base"], str):
        raise SweepFileError("base: required: the scenario file the sweep varies")
    base = (path.parent / data["base"]).resolve()
    if not base.is_file():
        raise SweepFileError(f"base: no scenario file {str(base)!r}")
    grid = data.get("grid", {})
    rand = dict(data.get("random", {}))
    if not isinstance(grid, dict) or not isinstance(data.get("random", {}), dict):
        raise SweepFileError("grid, random: expected tables ([grid], [random])")
    for k in grid:
        if k not in PARAMS:
            raise SweepFileError(f"grid.{k}: unknown parameter; expected one of {', '.join(PARAMS)}")
        vals = _numbers(f"grid.{k}", grid[k])
        bad = [x for x in vals if not _in_domain(k, x)]
        if bad:
            raise SweepFileError(f"grid.{k}: expected {_domain_text(k)}, got {bad[0]!r}")
        dup = sorted({x for x in vals if vals.count(x) > 1})
        if dup:
            raise SweepFileError(f"grid.{k}: duplicate value {dup[0]!r}: each value once (a point is run once, by its id)")
    samples = rand.pop("samples", 0)
    seed = rand.pop("seed", 0)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
        raise SweepFileError(f"random.samples: expected a whole number >= 0, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepFileError(f"random.seed: expected a whole number >= 0, got {seed!r}")
    if rand and samples == 0:
        raise SweepFileError(f"random.samples: expected a whole number >= 1 with random ranges ({', '.join(rand)}), got 0")
    if samples and not rand:
        raise SweepFileError(f"random.samples: {samples} samples of no parameter; give ranges, e.g. mass_scale = [0.9, 1.1]")
    for k, v in rand.items():
        if k not in PARAMS:
            raise SweepFileError(f"random.{k}: unknown parameter; expected one of {', '.join(PARAMS)}")
        r = _numbers(f"random.{k}", v)
        if len(r) != 2 or not r[0] <= r[1]:
            raise SweepFileError(f"random.{k}: expected a range [low, high], got {v!r}")
        if not all(_in_domain(k, x) for x in r):
            raise SweepFileError(f"random.{k}: expected a range [low, high] of {_domain_text(k)}, got {v!r}")
        if k in grid:
            raise SweepFileError(f"random.{k}: already a grid parameter (grid.{k}); vary it in one of them")
    names = list(grid)
    grid_points = [dict(zip(names, combo)) for combo in itertools.product(*(_numbers(f"grid.{k}", grid[k]) for k in names))] or [{}]
    rng = np.random.default_rng(seed)
    random_points = [{k: float(rng.uniform(*v)) for k, v in rand.items()} for _ in range(samples)] or [{}]
    points = tuple({**g, **r} for g in grid_points for r in random_points)
    batch = data.get("batch", 4)
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise SweepFileError(f"batch: expected a whole number >= 1, got {batch!r}")
    duration = data.get("duration")
    if duration is not None and not (isinstance(duration, (int, float)) and not isinstance(duration, bool)
                                     and math.isfinite(duration) and duration > 0):
        raise SweepFileError(f"duration: expected a finite number > 0 [s], got {duration!r}")
    spec = SweepSpec(str(data.get("name", path.stem)), base.read_text(), str(base.parent), duration, batch, points)
    _check_points(spec)
    return spec


def _point_text(p: dict) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in p.items()) or "the base scenario"


def _check_points(spec: SweepSpec) -> None:
    """Every point's scenario, built at load (cheap: no rollout), so that an invalid
    combination or value stops the sweep before it runs, naming the key and the point."""
    import warnings

    ids = {}
    for i, p in enumerate(spec.points):
        pid = spec.point_id(p)
        if pid in ids:
            raise SweepFileError(f"point {i + 1} ({_point_text(p)}): the same as point {ids[pid] + 1}: each point once")
        ids[pid] = i
    try:
        _base_scenario(spec.base_text, spec.base_dir, spec.duration)
    except (ValueError, OSError) as e:
        raise SweepFileError(f"base: {e}") from None
    from ..simulation.scenario import _plant_core

    plant_robots = {}
    for i, p in enumerate(spec.points):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sc = scenario_for(spec, p)
                # the plant model is rebuilt (URDF) only once per kind of change: its checks
                # (e.g. the payload's link) depend on the base, not on the values
                kind = tuple(k for k in ("mass_scale", "inertia_scale", "payload_mass") if p.get(k, 0) > 0)
                if kind not in plant_robots:
                    plant_robots[kind] = sc.plant.plant_robot(sc.robot)
                # the plant core, built as the run builds it: its own checks (e.g. torque_rate * dt
                # a whole number >= 1 on an elastic plant) at load, not at run time
                if sc.plant.engine != "mujoco":
                    q0 = sc.trajectory.sample(np.zeros(1))[0][0] if sc.q0 is None else np.asarray(sc.q0, dtype=float)
                    _plant_core(sc, plant_robots[kind], q0)
        except (ValueError, RuntimeError) as e:
            raise SweepFileError(f"point {i + 1} of {len(spec.points)} ({_point_text(p)}): {e}") from None


@functools.lru_cache(maxsize=8)
def _base_scenario(base_text: str, base_dir: str, duration: Optional[float]):
    """The base scenario, parsed once per worker process (scenarios are immutable)."""
    import tempfile

    from ..simulation.scenario_file import load_scenario

    with tempfile.NamedTemporaryFile("w", suffix=".toml", dir=base_dir, delete=False) as f:
        f.write(base_text)
        tmp = f.name
    try:
        return load_scenario(tmp, duration=duration)
    finally:
        os.unlink(tmp)


def scenario_for(spec: SweepSpec, p: dict):
    """The base scenario with the point's parameters applied."""
    from ..control import joint as control
    from ..control.adaptive import AdaptiveGTC
    from ..simulation import plant as plant_mod
    from ..control.trajectory import SumOfCosines

    sc = _base_scenario(spec.base_text, spec.base_dir, spec.duration)
    robot, ctrl = sc.robot, sc.controller
    changes = {}
    # controller: K = k H, Omega, H_scale, alpha; or the task-space gains
    from ..control.task import TaskGTC

    task_keys = [k for k in ("task_K_scale", "task_Omega") if k in p]
    joint_keys = [k for k in ("k", "Omega", "H_scale", "alpha") if k in p]
    base_kind = type(ctrl).__name__
    if task_keys:
        if not isinstance(ctrl, TaskGTC):
            raise ValueError(f"{task_keys[0]}: needs a task_gtc base controller, the base has {base_kind}")
        if joint_keys:
            raise ValueError(f"{joint_keys[0]}: a joint-space parameter, with {task_keys[0]} on a task_gtc controller")
        changes["controller"] = ctrl.with_gains(K=ctrl.K * p.get("task_K_scale", 1.0), Omega=p.get("task_Omega", ctrl.Omega))
    elif isinstance(ctrl, AdaptiveGTC) and (joint_keys or "adaptation_scale" in p):
        # an adaptive base: its own gains, and the adaptation rate times adaptation_scale
        # (Gamma * x for the gradient law, gamma / x for the natural law)
        if "alpha" in p:
            raise ValueError("alpha: an adaptive controller takes a diagonal or full H, not H = alpha M")
        kw = ctrl.arguments
        H = np.asarray(kw["H"], dtype=float) * p.get("H_scale", 1.0)
        new = {"H": H, "Omega": p.get("Omega", kw["Omega"]), "allow_uncertified": True}
        if "k" in p:
            if type(ctrl) is not AdaptiveGTC:
                raise ValueError("k: an adaptive Slotine-Li base has K = 0; use an adaptive_gtc base")
            new["K"] = p["k"] * H
        x = p.get("adaptation_scale", 1.0)
        if kw["law"] == "gradient":
            new["Gamma"] = np.asarray(kw["Gamma"], dtype=float) * x
        else:
            new["gamma"] = np.asarray(kw["gamma"], dtype=float) / x
        changes["controller"] = ctrl.replaced(**new)
    elif "adaptation_scale" in p:
        raise ValueError("adaptation_scale needs an adaptive_gtc or adaptive_slotine_li base controller")
    elif joint_keys:
        if not isinstance(ctrl, control.GTC) or isinstance(ctrl, control.PDPlus):
            raise ValueError(f"{joint_keys[0]}: needs a gtc or slotine_li base controller, the base has {base_kind}")
        if "alpha" in p and len(joint_keys) > 1:
            other = next(k for k in joint_keys if k != "alpha")
            raise ValueError(f"{other}: cannot be combined with alpha (alpha sets H = alpha M(q) and Omega = alpha; K stays the base's)")
        if "alpha" in p:
            new = control.GTC(robot, K=ctrl.K, Omega=p["alpha"], H=control.InertiaScaled(p["alpha"]))
        else:
            H = np.asarray(ctrl.H, dtype=float) * p.get("H_scale", 1.0)
            Omega = p.get("Omega", ctrl.Omega)
            K = p["k"] * H if "k" in p else ctrl.K
            new = control.GTC(robot, K=K, Omega=Omega, H=H, allow_uncertified=True)
        changes["controller"] = new
    # plant uncertainty
    ps = sc.plant
    pk = {}
    if "mass_scale" in p:
        pk["mass_scale"] = ps.mass_scale * p["mass_scale"]
    if "inertia_scale" in p:
        pk["inertia_scale"] = ps.inertia_scale * p["inertia_scale"]
    if "payload_mass" in p and p["payload_mass"] > 0:  # 0: no payload
        pk["payload"] = plant_mod.Payload(p["payload_mass"])
    if "friction_scale" in p:
        fr = ps.friction or plant_mod.Friction()
        f = p["friction_scale"]
        pk["friction"] = plant_mod.Friction(np.asarray(fr.viscous, float) * f, np.asarray(fr.coulomb, float) * f, fr.velocity_scale)
    meas = {k: p[k] for k in ("q_noise_std", "velocity_cutoff") if k in p}
    if "delay_ticks" in p:
        meas["delay_ticks"] = _whole("delay_ticks", p["delay_ticks"])
    if meas:
        pk["measurement"] = dataclasses.replace(ps.measurement, **meas)
    elastic_keys = [k for k in ELASTIC_PARAMS if k in p]
    if elastic_keys:
        pk["elastic"] = _elastic_point(ps, sc, p, elastic_keys)
    if pk:
        changes["plant"] = dataclasses.replace(ps, **pk)
    if "amplitude_scale" in p:
        tr = sc.trajectory
        if not isinstance(tr, SumOfCosines):
            raise ValueError(f"amplitude_scale: needs a sum_of_cosines base trajectory, the base has {type(tr).__name__}")
        changes["trajectory"] = SumOfCosines(tr.q0, tr.amplitudes * p["amplitude_scale"], tr.periods, tr.duration)
    return dataclasses.replace(sc, **changes) if changes else sc


def _whole(name: str, v: float) -> int:
    if v != int(v) or v < 0:
        raise ValueError(f"{name}: expected a whole number >= 0, got {v}")
    return int(v)


def _elastic_point(ps, sc, p: dict, keys: list):
    """The base plant's elastic joints with the point's elastic parameters."""
    if ps.model != "elastic":
        raise ValueError(f"{keys[0]}: needs an elastic base plant ([plant] model = \"elastic\")")
    ej = ps.elastic_joints(ps.plant_robot(sc.robot))
    n = sc.robot.nv
    a = ej.arrays(n)
    ch = {}
    for key, field in (("stiffness_scale", "stiffness"), ("motor_inertia_scale", "motor_inertia"),
                       ("torque_damping_scale", "torque_damping")):
        if key in p:
            ch[field] = a[field] * p[key]
    if "shaped_inertia_scale" in p:
        base = a["motor_inertia"] if a["shaped_inertia"].size == 0 else a["shaped_inertia"]
        ch["shaped_inertia"] = base * p["shaped_inertia_scale"]
    if "torque_rate" in p:
        ch["torque_rate"] = p["torque_rate"]
    if "torque_noise_std" in p:
        ch["torque_noise_std"] = p["torque_noise_std"]
    if "encoder_counts" in p:
        ch["encoder_counts"] = _whole("encoder_counts", p["encoder_counts"])
    if "link_sensor" in p:
        if p["link_sensor"] not in (0.0, 1.0):
            raise ValueError(f"link_sensor: expected 0 (motor-side position) or 1 (link encoder), got {p['link_sensor']}")
        ch["position_sensor"] = "link" if p["link_sensor"] == 1.0 else "motor"
    return dataclasses.replace(ej, **ch)


def run_point(spec: SweepSpec, p: dict) -> dict:
    """One rollout -> one row: the parameters, the metrics, and what went wrong."""
    import warnings

    from ..simulation.scenario import simulate

    row = {"id": spec.point_id(p), **{k: p.get(k, math.nan) for k in PARAMS}}
    row.update({m: math.nan for m in METRICS})
    row.update(certificate="", diverged=False, error="", wall_time=0.0)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sc = scenario_for(spec, p)
            row["certificate"] = getattr(sc.controller, "certificate", "")
            res = simulate(sc, raise_on_failure=False, check_gains=False)  # divergence is data here
        m = res.metrics
        row.update({k: m[k] for k in METRICS if k in m})
        row["tau_peak"] = float(max(m["tau_peak_per_joint"])) if m["tau_peak_per_joint"] else math.nan
        row["diverged"] = not res.success
        row["error"] = res.message
        if res.success and m.get("adapting") is False:  # an adaptive law that did not adapt is no result of it
            tried, frozen = m.get("adaptation_steps", 0), m.get("frozen_steps", 0)
            row["error"] = (f"the adaptive law did not adapt: {frozen} of {tried} adaptation steps frozen "
                            "(a gain beyond what dt resolves)")
    except (ValueError, RuntimeError) as e:  # invalid gains or parameters, a singular task: recorded, the sweep goes on
        row["error"] = f"{type(e).__name__}: {e}"
    row["wall_time"] = time.perf_counter() - t0
    return row


def run_batch(spec: SweepSpec, points: list) -> list:
    return [run_point(spec, p) for p in points]


def _write_part(rows: list, directory: Path, tag: str):
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(rows)
    tmp = directory / f".part-{tag}.parquet.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, directory / f"part-{tag}.parquet")


def read_results(out) -> "list[dict]":
    """All rows written so far (any order). A part that cannot be read (e.g. a
    file damaged outside gtc) raises ValueError naming the file to remove."""
    import pyarrow.parquet as pq

    d = Path(out) / "results"
    rows = []
    for f in sorted(d.glob("part-*.parquet")):
        try:
            part = pq.read_table(f).to_pylist()
        except Exception as e:  # pyarrow raises ArrowInvalid, OSError, ... for a damaged file
            raise ValueError(f"{f}: not a readable results part ({type(e).__name__}: {e}); "
                             "remove this file and run again with --resume: its points are run again") from None
        if part and "id" not in part[0]:
            raise ValueError(f"{f}: not a gtc results part (no 'id' column); remove this file and run again with --resume")
        rows += part
    return rows


def _check_workers(workers) -> None:
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers: expected a whole number >= 1 (LocalCluster worker processes), got {workers!r}")


# the files a sweep streams into its folder (gtc._results_dir: parts folders)
PART_PATTERNS = ("results/part-*.parquet", "results/.part-*.parquet.tmp")


def _option_names(name: str) -> tuple:
    return (name, "--resume") if name.startswith("--") else (name, "resume=True")


def check_out(out, spec: Optional[SweepSpec] = None, *, resume: bool = False, name: str = "out") -> Path:
    """Refuse (ResultsDirError, a ValueError naming `name`) a sweep folder gtc must
    not write, before anything runs: the working directory, a file, a folder
    holding files gtc did not write, a folder of another kind, an unwritable
    place; without resume a folder that holds results already, with resume
    anything but a gtc sweep folder (of `spec`'s identity when given). Creates nothing."""
    out_name, resume_name = _option_names(name)
    return _results_dir.check_parts_folder(out, "sweep", resume=resume, identity=None if spec is None else spec.identity,
                                           name=out_name, resume_name=resume_name, what="results")


def open_out(out, spec: SweepSpec, *, resume: bool = False, name: str = "out") -> Path:
    """check_out, then create or reopen the sweep folder with its manifest; its path."""
    out_name, resume_name = _option_names(name)
    return _results_dir.open_parts_folder(out, "sweep", patterns=PART_PATTERNS, resume=resume, identity=spec.identity,
                                          name=out_name, resume_name=resume_name, what="results")


def run_sweep(spec: SweepSpec, out, *, client=None, workers: Optional[int] = None, resume: bool = False,
              progress=True, serial: bool = False, _name: str = "out") -> dict:
    """Run every point not done yet; rows stream to out/results/. Returns
    {'rows': all rows, 'computed': how many this call ran, 'elapsed': s}.

    workers: LocalCluster worker processes (default: one per core), only when
    neither `client` nor `serial` is given. Ctrl-C raises SweepInterrupted (a
    KeyboardInterrupt) after closing the cluster: finished points stay saved.

    out: a new or empty folder (given a manifest, gtc-manifest.json: see
    gtc._results_dir), or with resume=True a gtc sweep folder of the same base
    scenario and duration (SweepSpec.identity); anything else is refused before
    a point runs (check_out). The rows returned are this spec's points only."""
    _check_workers(workers)
    if workers is not None and (client is not None or serial):
        raise ValueError("workers: sets the LocalCluster's size; not with a client or serial=True")
    if client is not None and serial:
        raise ValueError("serial: runs in this process; not with a client")
    out = open_out(out, spec, resume=resume, name=_name)
    results = out / "results"
    if not results.is_dir():
        results.mkdir()
        _results_dir.register(out, "results")
    if resume:  # half-written parts of a killed run: gtc's own temporary files
        for f in results.glob(".part-*.parquet.tmp"):
            f.unlink()
    ids = {spec.point_id(p) for p in spec.points}
    done = {r["id"] for r in read_results(out)} & ids if resume else set()
    todo = [p for p in spec.points if spec.point_id(p) not in done]
    batches = [todo[i : i + spec.batch] for i in range(0, len(todo), spec.batch)]
    t0 = time.perf_counter()
    written = set(done)

    def write(rows) -> int:
        # a batch that Dask ran twice (a worker lost after it finished) is written once
        new = [r for r in rows if r["id"] not in written]
        if new:
            _write_part(new, results, new[0]["id"])
            written.update(r["id"] for r in new)
        return len(new)

    def report(n):
        if not progress:
            return
        el = time.perf_counter() - t0
        rate = n / el if el > 0 else 0.0
        eta = (len(todo) - n) / rate if rate > 0 else math.inf
        print(f"\r  [{n}/{len(todo)}] {rate:.1f} rollouts/s, ETA {eta:.0f} s   ", end="", file=sys.stderr, flush=True)

    n_done = 0
    try:
        if serial:
            for b in batches:
                n_done += write(run_batch(spec, b))
                report(n_done)
        elif batches:
            stream = _run_on_dask(spec, batches, client, workers)
            try:
                for rows in stream:
                    n_done += write(rows)
                    report(n_done)
            finally:
                stream.close()  # closes the cluster now, also on Ctrl-C
    except KeyboardInterrupt:
        if progress:
            print(file=sys.stderr)
        saved = len({r["id"] for r in read_results(out)} & ids)
        raise SweepInterrupted(saved, len(spec.points), results) from None
    if progress:
        print(file=sys.stderr)
    # this sweep's points only (a folder resumed with more or fewer points holds others too)
    rows = [r for r in read_results(out) if r["id"] in ids]
    return {"rows": rows, "computed": n_done, "elapsed": time.perf_counter() - t0}


def _run_on_dask(spec: SweepSpec, batches: list, client, workers: Optional[int]):
    """The rows of each batch as it finishes, on `client` or on a LocalCluster of
    its own (closed at the end, also on Ctrl-C)."""
    from dask.distributed import Client, LocalCluster, wait

    own = client is None
    cluster = None
    futures = []
    try:
        if own:
            # worker processes started while Ctrl-C is ignored keep ignoring it (an ignored
            # signal stays ignored across exec; a signal mask does not survive the spawn):
            # a Ctrl-C at the terminal reaches the whole process group, and this process
            # alone stops the sweep and closes the cluster. The price: a Ctrl-C during the
            # few seconds of the start is not seen. No dashboard; the scheduler's small HTTP
            # server on a free port, not 8787, so that two sweeps at once do not warn.
            with _no_sigint():
                cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
            client = Client(cluster)
        spec_future = client.scatter(spec, broadcast=True)
        futures = [client.submit(run_batch, spec_future, b, pure=False) for b in batches]
        # a Ctrl-C is taken here, between results, never inside Dask's own code (an
        # interrupt raised there can leave its state half-made: a NameError in its finally)
        with _sigint_flag() as interrupted:
            pending = set(futures)
            while pending:
                try:
                    done, pending = wait(pending, timeout=0.1, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = ()
                for fut in done:
                    if interrupted():
                        raise KeyboardInterrupt
                    yield fut.result()
                if interrupted():
                    raise KeyboardInterrupt
    finally:
        with _no_sigint():
            if own:
                _close_local_cluster(client, cluster)
            elif futures:
                client.cancel(futures)  # an interrupted run leaves no work on a shared cluster


class _sigint_flag:
    """Ctrl-C recorded instead of raised while Dask works: the context gives a
    function that says whether one came (main thread only; elsewhere never)."""

    def __enter__(self):
        import signal
        import threading

        self.old = None
        self.seen = False
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, self._record)
        return lambda: self.seen

    def _record(self, signum, frame):
        self.seen = True

    def __exit__(self, *exc):
        import signal

        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)


class _no_sigint:
    """Ctrl-C ignored while the cluster starts or closes (a press while it closes
    would leave worker processes behind); only in the main thread, where signals
    are handled."""

    def __enter__(self):
        import signal
        import threading

        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, signal.SIG_IGN)

    def __exit__(self, *exc):
        import signal

        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)


def _close_local_cluster(client, cluster) -> None:
    """The client first, then the cluster (its workers, then its scheduler). The
    workers are told first that the records Dask logs when a busy worker is closed
    are expected now, and this process, that a slow worker is killed (_dask_quiet)."""
    from . import _dask_quiet

    if client is not None:
        try:
            client.run(_dask_quiet.expect_shutdown)
        except Exception:  # a worker already gone: nothing to quiet there
            pass
        client.close()
    if cluster is not None:
        with _dask_quiet.nanny_shutdown():
            cluster.close()


def best_table(spec: SweepSpec, rows: list) -> tuple:
    """The best point per metric (best_points) with every swept parameter
    (SweepSpec.swept): (lines to print, best.csv's text)."""
    swept = spec.swept()
    lines, csv = [], ["metric,value" + "".join("," + k for k in swept)]
    for m, r in best_points(rows):
        lines.append(f"best {m}: {r[m]:.4g} at " + (", ".join(f"{k} = {r[k]:g}" for k in swept if r[k] == r[k])
                                                    or "the base scenario"))
        csv.append(f"{m},{r[m]!r}" + "".join(f",{r[k]!r}" for k in swept))
    return lines, "\n".join(csv) + "\n"


def best_points(rows: list, metrics=("rms_q_err", "rms_qd_err", "max_q_err", "rms_position_err")) -> list:
    ok = [r for r in rows if not r["diverged"] and not r["error"]]
    out = []
    for m in metrics:
        valid = [r for r in ok if np.isfinite(r[m])]
        if valid:
            b = min(valid, key=lambda r: r[m])
            out.append((m, b))
    return out


PLOTS = ("heatmap_k_omega.png", "stability_gamma.png", "error_distribution.png")


def plots(rows: list, out: Path, *, name: str = "out") -> list:
    """The sweep's figures, written into the sweep folder `out` as gtc's own files
    (gtc._results_dir.write_into: atomic, listed in its manifest; a file of that
    name that gtc did not write is refused, naming `name`). Returns their names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    ok = [r for r in rows if not r["error"]]
    ks = sorted({r["k"] for r in ok if np.isfinite(r["k"])})
    oms = sorted({r["Omega"] for r in ok if np.isfinite(r["Omega"])})
    if len(ks) > 1 and len(oms) > 1:
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        for a, m, label in ((ax[0], "rms_q_err", "RMS ||q_err|| [rad]"), (ax[1], "rms_qd_err", "RMS ||qd_err|| [rad/s]")):
            Z = np.full((len(oms), len(ks)), np.nan)
            for i, om in enumerate(oms):
                for j, k in enumerate(ks):
                    vals = [r[m] for r in ok if r["k"] == k and r["Omega"] == om and not r["diverged"]]
                    if vals:
                        Z[i, j] = np.median(vals)
            im = a.imshow(np.log10(Z), origin="lower", aspect="auto", cmap="viridis")
            a.set_xticks(range(len(ks)), [f"{k:g}" for k in ks])
            a.set_yticks(range(len(oms)), [f"{o:g}" for o in oms])
            a.set(xlabel="k (K = k H) [1/s]", ylabel="Omega [1/s]", title=f"log10 median {label}")
            fig.colorbar(im, ax=a)
        fig.tight_layout()
        _save_figure(fig, out, "heatmap_k_omega.png", name)
        names.append("heatmap_k_omega.png")
    gam = [(r["k"] / r["Omega"], r["diverged"], r["certificate"]) for r in rows if np.isfinite(r["k"]) and np.isfinite(r["Omega"])]
    if gam:
        fig, ax = plt.subplots(figsize=(7, 3))
        g = np.array([x[0] for x in gam])
        d = np.array([x[1] for x in gam])
        ax.scatter(g[~d], np.zeros((~d).sum()), marker="o", label="converged")
        ax.scatter(g[d], np.ones(d.sum()), marker="x", color="C3", label="diverged")
        ax.axvline(-1, color="k", ls="--", label="gamma = -1 (eq. 26)")
        ax.set(xlabel="gamma = K / (H Omega)", yticks=[0, 1], yticklabels=["ok", "diverged"], title="stability over gamma")
        ax.legend(fontsize="small")
        fig.tight_layout()
        _save_figure(fig, out, "stability_gamma.png", name)
        names.append("stability_gamma.png")
    if any(np.isfinite(r.get(p, math.nan)) for r in ok for p in PLANT_PARAMS):
        fig, ax = plt.subplots(figsize=(7, 3.5))
        vals = [r["rms_q_err"] for r in ok if not r["diverged"]]
        ax.hist(vals, bins=30)
        ax.set(xlabel="RMS ||q_err|| [rad]", ylabel="points", title="error distribution under plant uncertainty")
        fig.tight_layout()
        _save_figure(fig, out, "error_distribution.png", name)
        names.append("error_distribution.png")
    # a figure of an earlier run that this one does not make (other points) is gtc's own: removed
    for old in PLOTS:
        if old not in names:
            _results_dir.remove_own(out, old)
    return names


def _save_figure(fig, out: Path, filename: str, name: str) -> None:
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=110, format="png")
    finally:
        plt.close(fig)
    _results_dir.write_into(out, filename, buf.getvalue(), name=name)
