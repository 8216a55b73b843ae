"""A rollout's Result: its arrays and metrics, and its results folder (Result.save;
Result.load, with the checks of what it reads back; robot.urdf + replay.json, what a
3D replay of the run needs).

Figures and replays (Result.plot, Result.replay, Result.save(..., plot=True,
replay={...})) are drawn by gtc.viz, one layer above this one. So that this module
never imports viz, the methods take the writer from WRITERS, which gtc.viz fills
when it is imported (gtc/viz/__init__.py: gtc.viz.plots.plot_result and
gtc.viz.replay.write_replay). Importing any part of gtc imports gtc, and gtc
imports gtc.viz, so the writers are in place before a Result exists: the methods
behave as when they imported viz themselves.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from .. import _results_dir

# the figure writers, filled by gtc.viz (see the module docstring):
# "plot": f(result, path=None), "replay": f(result, path, **options)
WRITERS: dict[str, Callable] = {}


def _writer(kind: str) -> Callable:
    try:
        return WRITERS[kind]
    except KeyError:
        raise RuntimeError(f"Result: no {kind} writer registered (gtc.viz registers it when it is imported: "
                           "import gtc.viz)") from None


@dataclass(frozen=True)
class Result:
    """One rollout, as ``gtc.simulate`` returns it: arrays per logged control tick, row
    k at time t[k] = k dt (before that tick's step), with the metrics computed from them.

    Parameters
    ----------
    t
        Time [s], (T,).
    q, qd
        The plant's true joint position [rad] and velocity [rad/s], (T, nv).
    q_meas, qd_meas
        What the controller measured (noise, filter, delay of ``PlantSpec.measurement``).
    q_des, qd_des, qdd_des
        The desired trajectory [rad], [rad/s], [rad/s^2]; ``q_err`` and ``qd_err`` are
        q - q_des and qd - qd_des.
    tau_cmd, tau_applied
        The controller's torque and the torque the plant applied after its limits [Nm].
    tau_ext, tau_ext_hat
        The disturbances' joint torque, and the observer's estimate (NaN without one) [Nm].
    s, V
        The sliding variable (8) [rad/s] and V_GTC (15) [J]; NaN outside the GTC family.
    success, message
        False, with the reason, for a run that stopped (a runaway, a non-finite state).
    saturated_ticks, saturated_ticks_per_joint
        Control ticks with a torque at its limit, over the whole run.
    x, xd, x_des, xd_des, x_err, task_labels
        Task-space runs (TaskGTC): the task coordinates per tick; None otherwise.
    pi_hat, parameter_names
        Adaptive runs: the parameter estimate used at each tick, (T, p); None otherwise.
    theta, theta_d, tau_J, tau_m
        Elastic plant: motor position [rad] and velocity [rad/s], joint torque and motor
        torque [Nm]; None for a rigid plant.
    log_every
        The log keeps every log_every-th tick and the last one.

    Notes
    -----
    ``metrics`` holds RMS and peak of the error norms, per joint too, torque peaks and
    saturation; ``plot()`` draws the run, ``to_pandas()`` tabulates it, ``save(dir)``
    writes a results folder that ``Result.load(dir)`` reads back.

    Examples
    --------
    >>> import numpy as np
    >>> import gtc
    >>> panda = gtc.Robot.example("panda", armature=[0.195] * 4 + [0.074] * 3)
    >>> hold = gtc.Hold([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    >>> result = gtc.simulate(gtc.Scenario(robot=panda, controller=gtc.SlotineLi(panda, Omega=20.0, H=10.0),
    ...                                    trajectory=hold, duration=0.1))
    >>> result.success, result.q.shape, result.metrics["saturated_ticks"]
    (True, (100, 7), 0)
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_meas: np.ndarray
    qd_meas: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    tau_cmd: np.ndarray
    tau_applied: np.ndarray
    tau_ext: np.ndarray
    tau_ext_hat: np.ndarray  # NaN without an observer
    s: np.ndarray  # sliding variable; NaN for controllers outside the GTC family
    V: np.ndarray  # V_GTC of (15); NaN likewise
    joint_names: tuple
    success: bool
    message: str
    saturated_ticks: int
    saturated_ticks_per_joint: np.ndarray
    name: str = "scenario"
    # task-space runs (TaskGTC): task coordinates per tick; q_des etc. are NaN then
    x: Optional[np.ndarray] = None
    xd: Optional[np.ndarray] = None
    x_des: Optional[np.ndarray] = None
    xd_des: Optional[np.ndarray] = None
    x_err: Optional[np.ndarray] = None
    task_labels: Optional[tuple] = None
    log_every: int = 1  # the log keeps every log_every-th tick (and the last one)
    # what a 3D replay needs: the controller's robot (URDF + build arguments) and the
    # disturbances as data; set by simulate, saved as robot.urdf + replay.json
    replay_info: Optional[dict] = None
    # adaptive runs (AdaptiveGTC): the estimate used at each tick, (T, p), and its labels
    pi_hat: Optional[np.ndarray] = None
    parameter_names: Optional[tuple] = None
    # adaptive runs: (steps tried, steps not taken) over the run (AdaptiveGTC.adaptation_steps, .frozen_steps)
    adaptation_steps: Optional[tuple] = None
    # elastic plant (PlantSpec(model="elastic")): the motor side per tick; None for a rigid plant
    theta: Optional[np.ndarray] = None  # motor position at the joint [rad]
    theta_d: Optional[np.ndarray] = None  # [rad/s]
    tau_J: Optional[np.ndarray] = None  # joint torque K_J (theta - q) + D_J (theta_d - qd) [Nm]
    tau_m: Optional[np.ndarray] = None  # motor torque, mean over the tick's period [Nm]
    # a robot run (gtc.hardware; tau_applied is then the measured joint torque tau_J): the
    # command sent (without gravity), the robot's record of the last command, the loop's own
    # time per tick (read -> write) and the robot's command success rate; None for a simulation
    tau_d: Optional[np.ndarray] = None  # [Nm]
    tau_J_d: Optional[np.ndarray] = None  # [Nm]
    loop_time: Optional[np.ndarray] = None  # [s], (T,)
    success_rate: Optional[np.ndarray] = None  # (T,)
    # a robot run: what ran and how (model check, filter counts, timing), saved as hardware.json,
    # and every tick of every phase (move, track, ramp-down), saved as hardware.npz
    hardware: Optional[dict] = None
    hardware_log: Optional[dict] = None

    UNITS = {
        "t": "s", "q": "rad", "qd": "rad/s", "q_meas": "rad", "qd_meas": "rad/s", "q_des": "rad",
        "qd_des": "rad/s", "qdd_des": "rad/s^2", "tau_cmd": "Nm", "tau_applied": "Nm", "tau_ext": "Nm",
        "tau_ext_hat": "Nm", "s": "rad/s", "V": "J",
    }
    ARRAYS = tuple(UNITS)

    TASK_ARRAYS = ("x", "xd", "x_des", "xd_des", "x_err")
    ELASTIC_ARRAYS = ("theta", "theta_d", "tau_J", "tau_m")
    ELASTIC_UNITS = {"theta": "rad", "theta_d": "rad/s", "tau_J": "Nm", "tau_m": "Nm"}
    ROBOT_ARRAYS = ("tau_d", "tau_J_d", "loop_time", "success_rate")
    ROBOT_UNITS = {"tau_d": "Nm", "tau_J_d": "Nm", "loop_time": "s", "success_rate": ""}
    # the optional arrays, by group: (its arrays, the field of its column labels or None for
    # one column per joint). A group is present whole or not at all; each array is
    # (T, columns), or (T,) if named in PER_TICK. arrays(), save and load (and load's
    # checks) follow this table.
    OPTIONAL_GROUPS = {
        "task": (TASK_ARRAYS, "task_labels"),
        "adaptive": (("pi_hat",), "parameter_names"),
        "elastic": (ELASTIC_ARRAYS, None),
        "robot": (ROBOT_ARRAYS, None),
    }
    PER_TICK = ("t", "V", "loop_time", "success_rate")  # one value per tick, (T,)

    def arrays(self) -> dict:
        """Every logged array by name, the optional groups (task space, adaptive,
        elastic, robot: OPTIONAL_GROUPS) included when present."""
        out = {k: getattr(self, k) for k in self.ARRAYS}
        for names, _ in self.OPTIONAL_GROUPS.values():
            if getattr(self, names[0]) is not None:
                out.update({k: getattr(self, k) for k in names})
        return out

    @property
    def q_err(self) -> np.ndarray:
        return self.q - self.q_des

    @property
    def qd_err(self) -> np.ndarray:
        return self.qd - self.qd_des

    @property
    def metrics(self) -> dict:
        """RMS and maximum of ||q_err|| and ||qd_err|| (Euclidean over joints), per
        joint too, torque peaks, saturation, V at the start and end.

        Computed from the logged ticks: with log_every = N that is every N-th
        tick and the last one (or the failure tick), so a peak between logged
        ticks can be missed; "ticks" counts the logged rows. saturated_ticks
        counts every control tick of the run.

        Adaptive runs (pi_hat logged) add adaptation_steps (the law's steps tried:
        per tick one per adapted block, natural law, or one, gradient law),
        frozen_steps (those not taken: AdaptiveGTC.frozen_steps, 0 for sane gains)
        and adapting: False when the estimate never moved over the logged ticks (in
        a dead zone never left, or every step frozen) or most of its steps froze
        (frozen_steps > adaptation_steps / 2: the law stopped, whatever its first
        steps did). A sweep should count a point with adapting False (or any
        frozen step: a gain beyond what dt resolves) as not a working adaptive
        controller."""
        e, ed = self.q_err, self.qd_err
        ne, ned = np.linalg.norm(e, axis=1), np.linalg.norm(ed, axis=1)
        rms = lambda x: float(np.sqrt(np.mean(x**2))) if x.size else math.nan
        return {
            "rms_q_err": rms(ne),
            "max_q_err": float(ne.max()) if ne.size else math.nan,
            "rms_qd_err": rms(ned),
            "max_qd_err": float(ned.max()) if ned.size else math.nan,
            "rms_q_err_per_joint": np.sqrt(np.mean(e**2, axis=0)).tolist(),
            "max_q_err_per_joint": np.abs(e).max(axis=0).tolist() if e.size else [],
            "rms_qd_err_per_joint": np.sqrt(np.mean(ed**2, axis=0)).tolist(),
            "tau_peak_per_joint": np.abs(self.tau_applied).max(axis=0).tolist() if e.size else [],
            "saturated_ticks": int(self.saturated_ticks),
            "V_start": float(self.V[0]) if self.V.size else math.nan,
            "V_end": float(self.V[-1]) if self.V.size else math.nan,
            "ticks": int(self.t.size),
            "log_every": int(self.log_every),
            "success": bool(self.success),
            **(self._task_metrics() if self.x is not None else {}),
            **(self._adaptive_metrics() if self.pi_hat is not None else {}),
        }

    def _adaptive_metrics(self) -> dict:
        tried, frozen = self.adaptation_steps or (0, 0)
        return {"adaptation_steps": int(tried), "frozen_steps": int(frozen),
                "adapting": _adapting(self.pi_hat, tried, frozen)}

    def _task_metrics(self) -> dict:
        labels = list(self.task_labels)
        pos = [i for i, l in enumerate(labels) if l in ("x", "y", "z")]
        ori = [i for i, l in enumerate(labels) if l in ("yaw", "pitch", "roll")]
        out = {}
        for name, idx, unit in (("position", pos, "m"), ("orientation", ori, "rad")):
            if idx:
                e = np.linalg.norm(self.x_err[:, idx], axis=1)
                out[f"rms_{name}_err"] = float(np.sqrt(np.mean(e**2)))
                out[f"max_{name}_err"] = float(e.max())
                out[f"final_{name}_err"] = float(e[-1])
        return out

    def summary(self) -> str:
        m = self.metrics
        lines = [
            f"{self.name}: {'ok' if self.success else 'FAILED: ' + self.message}",
            f"  {m['ticks']} ticks ({self.t[-1] if self.t.size else 0:.3f} s)"
            + (f", every {self.log_every}th tick logged" if self.log_every > 1 else ""),
        ]
        if self.x is not None:  # task space: the task errors
            for name, unit in (("position", "m"), ("orientation", "rad")):
                if f"rms_{name}_err" in m:
                    lines.append(f"  {name} error  RMS {m[f'rms_{name}_err']:.3e} {unit}  max {m[f'max_{name}_err']:.3e} {unit}"
                                 f"  final {m[f'final_{name}_err']:.3e} {unit}")
        else:
            lines += [f"  ||q_err||  RMS {m['rms_q_err']:.3e} rad    max {m['max_q_err']:.3e} rad",
                      f"  ||qd_err|| RMS {m['rms_qd_err']:.3e} rad/s  max {m['max_qd_err']:.3e} rad/s"]
        lines += [
            "  torque peaks [Nm]: " + ", ".join(f"{n} {v:.1f}" for n, v in zip(self.joint_names, m["tau_peak_per_joint"])),
            f"  saturated ticks: {m['saturated_ticks']}",
        ]
        return "\n".join(lines)

    def to_pandas(self):
        """A DataFrame (needs pandas), one row per logged tick. Columns: t; per
        joint q[a1], qd[a1], q_meas, qd_meas, q_des, qd_des,
        qdd_des, tau_cmd, tau_applied, tau_ext, tau_ext_hat, s (named by the
        joint names); q_err[a1] and qd_err[a1] for joint-space runs; x[y],
        xd, x_des, xd_des, x_err per task coordinate for task-space runs; V."""
        import pandas as pd

        return pd.DataFrame(self._columns())

    def _columns(self) -> dict:
        """Flat columns name -> (T,), in the order of to_pandas (also the CSV's)."""
        cols = {"t": self.t}
        per_joint = {k: v for k, v in self.arrays().items()
                     if k not in ("t", "V", "pi_hat", "loop_time", "success_rate") and k not in self.TASK_ARRAYS}
        if self.x is None:  # the task-space runs have x_err instead (q_des is not defined)
            per_joint.update(q_err=self.q_err, qd_err=self.qd_err)
        for name, arr in per_joint.items():
            for j, label in enumerate(self.joint_names):
                cols[f"{name}[{label}]"] = arr[:, j]
        if self.x is not None:
            for name in self.TASK_ARRAYS:
                for j, label in enumerate(self.task_labels):
                    cols[f"{name}[{label}]"] = getattr(self, name)[:, j]
        if self.pi_hat is not None:
            for j, label in enumerate(self.parameter_names):
                cols[f"pi_hat[{label}]"] = self.pi_hat[:, j]
        for name in ("loop_time", "success_rate"):
            if getattr(self, name) is not None:
                cols[name] = getattr(self, name)
        cols["V"] = self.V
        return cols

    # saving and loading -------------------------------------------------------

    FORMAT = "gtc-result-1"

    def _npz_fields(self) -> dict:
        """Everything a Result holds, as numpy arrays (no pickles): the arrays and the metadata."""
        meta = {
            "format": np.array(self.FORMAT), "gtc_version": np.array(_results_dir._version()),
            "joint_names": np.array(self.joint_names, dtype=str), "name": np.array(self.name),
            "message": np.array(self.message), "success": np.array(bool(self.success)),
            "saturated_ticks": np.array(int(self.saturated_ticks)),
            "saturated_ticks_per_joint": np.asarray(self.saturated_ticks_per_joint),
            "log_every": np.array(int(self.log_every)),
        }
        for _, labels in self.OPTIONAL_GROUPS.values():
            if labels is not None and getattr(self, labels) is not None:
                meta[labels] = np.array(getattr(self, labels), dtype=str)
        if self.adaptation_steps is not None:
            meta["adaptation_steps"] = np.array(self.adaptation_steps, dtype=np.int64)
        return dict(meta, **self.arrays())

    # the metadata of results.npz (besides the arrays): every one required by load
    _META = ("format", "gtc_version", "joint_names", "name", "message", "success", "saturated_ticks",
             "saturated_ticks_per_joint", "log_every")

    def _write(self, directory: Path, *, csv: bool = True, compress: bool = False, plot: bool = False,
               replay: Optional[dict] = None):
        """results.npz (every array and the metadata), results.csv, metrics.json
        (and result.png) into an existing folder."""
        (np.savez_compressed if compress else np.savez)(directory / "results.npz", **self._npz_fields())
        if csv:
            cols = self._columns()
            np.savetxt(directory / "results.csv", np.column_stack(list(cols.values())), delimiter=",",
                       header=",".join(cols), comments="")
        units = dict(self.UNITS, **(self.ELASTIC_UNITS if self.theta is not None else {}),
                     **(self.ROBOT_UNITS if self.tau_d is not None else {}))
        meta = dict(self.metrics, name=self.name, message=self.message, joint_names=list(self.joint_names), units=units)
        (directory / "metrics.json").write_text(json.dumps(meta, indent=2))
        save_replay_info(self.replay_info, directory)
        if self.hardware is not None:
            (directory / "hardware.json").write_text(json.dumps(self.hardware, indent=2))
        if self.hardware_log is not None:
            np.savez(directory / "hardware.npz", **self.hardware_log)
        if plot and self.t.size:
            self.plot(directory / "result.png")
        if replay is not None and self.t.size:
            self.replay(directory / "replay.html", **replay)

    def save(self, directory, *, plot: bool = False, replay: Optional[dict] = None) -> Path:
        """Write the results folder `directory`: results.npz (every array and the
        metadata, read back by Result.load), results.csv (the columns of
        to_pandas), metrics.json, robot.urdf + replay.json (what a 3D replay needs,
        when the robot has its URDF), with plot=True result.png, and with replay
        a dict of write_replay options (e.g. {"fps": 30}) replay.html.

        gtc replaces only what gtc wrote: a folder that does not exist or is
        empty is created, an earlier gtc results folder is replaced whole (all
        files together, in one swap), and a folder holding anything else is
        refused with ValueError (gtc._results_dir.ResultsDirError) naming it and
        its first foreign files; see gtc._results_dir. Returns the folder."""
        with _results_dir.writing(directory, "result", name="directory") as tmp:
            self._write(tmp, plot=plot, replay=replay)
        return Path(directory)

    @classmethod
    def load(cls, directory) -> "Result":
        """The Result saved in `directory` by Result.save (or one of the raw/
        folders of gtc reproduce): every array bit-identical, the metadata too.

        What it loads is checked: ValueError (one line naming the file) for a
        folder that is not a gtc result, an empty, truncated or damaged
        results.npz, a missing array or metadata entry, an optional group
        (OPTIONAL_GROUPS) in part, an array whose shape does not match t and the
        joints (or its group's labels), log_every < 1, or a broken replay.json."""
        path = Path(directory) / "results.npz"
        if not path.is_file():
            what = "does not exist" if not Path(directory).exists() else "is not a gtc result folder (no results.npz)"
            raise ValueError(f"directory: '{directory}' {what}")
        data = _read_npz(path)
        if data.get("format", np.array("")).ndim != 0 or str(data.get("format", np.array("")).item()) != cls.FORMAT:
            raise ValueError(f"directory: '{path}' is not a gtc result saved by Result.save "
                             f"(expected format {cls.FORMAT!r}, got {str(data['format']) if 'format' in data else 'none'})")
        missing = [k for k in cls._META + cls.ARRAYS if k not in data]
        if missing:
            raise ValueError(f"directory: '{path}' is not a complete gtc result: no {', '.join(missing)}")

        def scalar(key, kind):
            v = data[key]
            if v.ndim != 0:
                raise ValueError(f"directory: '{path}' is not a valid gtc result: {key} has shape {v.shape}, expected a single value")
            try:
                return kind(v.item())
            except (TypeError, ValueError):
                raise ValueError(f"directory: '{path}' is not a valid gtc result: {key} = {v.item()!r} is not "
                                 f"a {kind.__name__}") from None

        def labels(key):
            v = data[key]
            if v.ndim != 1:
                raise ValueError(f"directory: '{path}' is not a valid gtc result: {key} has shape {v.shape}, expected a list")
            return tuple(str(x) for x in v)

        kw = {k: data[k] for k in cls.ARRAYS}
        kw.update(joint_names=labels("joint_names"), success=scalar("success", bool), message=scalar("message", str),
                  saturated_ticks=scalar("saturated_ticks", int), saturated_ticks_per_joint=data["saturated_ticks_per_joint"],
                  name=scalar("name", str), log_every=scalar("log_every", int))
        for group, (names, label) in cls.OPTIONAL_GROUPS.items():
            keys = names + ((label,) if label else ())
            present = [k for k in keys if k in data]
            if present and len(present) != len(keys):
                raise ValueError(f"directory: '{path}' is not a complete gtc result: its {group} arrays are in part "
                                 f"(no {', '.join(k for k in keys if k not in data)})")
            kw.update({k: data.get(k) for k in names})
            if label:
                kw[label] = labels(label) if present else None
        steps = data.get("adaptation_steps")
        if steps is not None and steps.shape != (2,):
            raise ValueError(f"directory: '{path}' is not a valid gtc result: adaptation_steps has shape {steps.shape}, "
                             "expected (2,) (tried, frozen)")
        kw["adaptation_steps"] = None if steps is None else tuple(int(x) for x in steps)
        result = cls(**kw, replay_info=load_replay_info(directory), **_load_hardware(Path(directory)))
        result._check_loaded(path)
        return result

    def _check_loaded(self, path: Path) -> None:
        """The shapes and values a loaded Result must have (load's docstring)."""
        def bad(what):
            return ValueError(f"directory: '{path}' is not a valid gtc result: {what}")

        if self.log_every < 1:
            raise bad(f"log_every = {self.log_every}, expected a whole number >= 1")
        if self.t.ndim != 1:
            raise bad(f"t has shape {self.t.shape}, expected (T,)")
        T, n = self.t.size, len(self.joint_names)
        if np.shape(self.saturated_ticks_per_joint) != (n,):
            raise bad(f"saturated_ticks_per_joint has shape {np.shape(self.saturated_ticks_per_joint)}, "
                      f"expected ({n},) (one per joint name)")
        width = {k: n for k in self.ARRAYS}
        for names, label in self.OPTIONAL_GROUPS.values():
            width.update({k: n if label is None else len(getattr(self, label) or ()) for k in names})
        width.update({k: None for k in self.PER_TICK})
        for k, a in self.arrays().items():
            expected = (T,) if width.get(k, n) is None else (T, width.get(k, n))
            if not isinstance(a, np.ndarray) or a.dtype.kind not in "fiub":
                raise bad(f"{k} is not an array of numbers (dtype {getattr(a, 'dtype', type(a).__name__)})")
            if a.shape != expected:
                raise bad(f"{k} has shape {a.shape}, expected {expected} ({T} ticks in t"
                          + (f", {expected[1]} columns" if len(expected) > 1 else "") + ")")

    def replay(self, path, **options):
        """A self-contained 3D replay page (HTML) of this run; options as
        gtc.viz.replay.write_replay (title, fps, ...). Needs meshcat."""
        return _writer("replay")(self, path, **options)

    def plot(self, path=None):
        """Errors, torques and V over time (matplotlib); saved to `path` if given."""
        return _writer("plot")(self, path)


def _adapting(pi_hat, tried: int, frozen: int) -> bool:
    """The estimate moved over the logged ticks, and at most half of the law's steps froze."""
    moved = pi_hat is not None and len(pi_hat) > 0 and bool(np.any(pi_hat != pi_hat[0]))
    return moved and not frozen > tried / 2


def save_replay_info(info: Optional[dict], directory) -> None:
    """robot.urdf and replay.json (the rest) in `directory`; nothing for None."""
    if info is None:
        return
    directory = Path(directory)
    (directory / "robot.urdf").write_text(info["robot"]["urdf"])
    rest = dict(info, robot={k: v for k, v in info["robot"].items() if k != "urdf"})
    (directory / "replay.json").write_text(json.dumps(rest, indent=2))


def _load_hardware(directory: Path) -> dict:
    """hardware.json and hardware.npz of a robot run (None each if absent)."""
    out = {"hardware": None, "hardware_log": None}
    if (directory / "hardware.json").is_file():
        try:
            out["hardware"] = json.loads((directory / "hardware.json").read_text())
        except ValueError as e:
            raise ValueError(f"directory: '{directory / 'hardware.json'}' is not valid JSON: {e}") from None
    if (directory / "hardware.npz").is_file():
        try:
            with np.load(directory / "hardware.npz", allow_pickle=False) as z:
                out["hardware_log"] = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError) as e:
            raise ValueError(f"directory: '{directory / 'hardware.npz'}' is not a readable gtc robot log: {e}") from None
    return out


def load_replay_info(directory) -> Optional[dict]:
    """What save_replay_info wrote, or None if the folder has no replay.json;
    ValueError naming the file for one that cannot be read back."""
    directory = Path(directory)
    path = directory / "replay.json"
    if not path.is_file():
        return None
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"directory: '{path}' is not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"directory: '{path}' cannot be read ({getattr(e, 'strerror', None) or e})") from None
    if not isinstance(info, dict) or not isinstance(info.get("robot"), dict):
        raise ValueError(f"directory: '{path}' is not a gtc replay file (expected an object with 'robot')")
    try:
        info["robot"]["urdf"] = (directory / "robot.urdf").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"directory: '{directory / 'robot.urdf'}' cannot be read (replay.json needs it): "
                         f"{getattr(e, 'strerror', None) or e}") from None
    return info


def _read_npz(path: Path) -> dict:
    """Every entry of an npz archive (no pickles); ValueError naming the file for one
    that is empty, truncated, damaged or not an npz archive at all."""
    import zipfile
    import zlib

    try:
        if path.stat().st_size == 0:
            raise ValueError(f"directory: '{path}' is not a readable gtc result: the file is empty")
        with open(path, "rb") as f:
            head = f.read(4)
        if head != b"PK\x03\x04":  # numpy would try a pickle (and advise allow_pickle) or a bare .npy
            raise ValueError(f"directory: '{path}' is not a readable gtc result: not an npz archive")
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        other = [k for k, v in data.items() if not isinstance(v, np.ndarray)]
        if other:
            raise ValueError(f"directory: '{path}' is not a readable gtc result: entry {other[0]!r} is not a numpy array")
        return data
    except ValueError as e:
        if str(e).startswith("directory: "):
            raise
        raise ValueError(f"directory: '{path}' is not a readable gtc result: a damaged entry ({_first_words(e)})") from None
    except (zipfile.BadZipFile, EOFError, zlib.error) as e:
        raise ValueError(f"directory: '{path}' is not a readable gtc result: a truncated or damaged npz archive "
                         f"({type(e).__name__})") from None
    except OSError as e:
        raise ValueError(f"directory: '{path}' is not a readable gtc result: {e.strerror or e}") from None


def _first_words(e: Exception) -> str:
    """An exception's message cut to its first sentence (numpy's advice left out)."""
    text = str(e).split(". ")[0].splitlines()[0] if str(e) else type(e).__name__
    return text if "allow_pickle" not in text else "it holds a pickled object"
