"""Prediction against measurement: results side by side (gtc compare).

    gtc compare out/fr3_predicted out/fr3_measured --out out/fr3_compare

Any Result folders (simulated or recorded on a robot through gtc.hardware) of the
same arm and trajectory: their tracking errors per joint, the torques the links
got (tau_applied; the measured tau_J on a robot) and, where an observer ran, its
estimate of what the model does not explain. `compare_results` returns the
numbers; `write_comparison` writes compare.html (tables and a figure, one
self-contained page), compare.png and compare.json into a results folder.

Differences are reported, not explained away: the page lists, for each pair
against the first folder, the per-joint RMS error ratio, and the reasons a user
gives (`notes`).
"""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path
from typing import Optional, Sequence

import numpy as np


def _rms(x, axis=0):
    return np.sqrt(np.mean(np.asarray(x) ** 2, axis=axis))


def compare_results(results: dict) -> dict:
    """{label: Result} -> the numbers of the comparison (JSON-ready): per run its
    RMS and max ||q_err||, ||qd_err||, per-joint RMS q_err and tau_applied, the
    observer's mean |tau_ext_hat| per joint (NaN without one), and its ratio of
    per-joint RMS q_err to the first run's. Every run must have the same joints."""
    if len(results) < 2:
        raise ValueError(f"results: expected at least two runs to compare, got {len(results)}")
    labels = list(results)
    first = results[labels[0]]
    out = {"joints": list(first.joint_names), "runs": {}}
    for label, r in results.items():
        if tuple(r.joint_names) != tuple(first.joint_names):
            raise ValueError(f"results: {label!r} has joints {list(r.joint_names)}, the first run {list(first.joint_names)}")
        if r.x is not None:
            raise ValueError(f"results: {label!r} is a task-space run; compare joint-space runs")
        if not r.t.size:
            raise ValueError(f"results: {label!r} logged no tick")
        m = r.metrics
        hat = r.tau_ext_hat
        out["runs"][label] = {
            "source": "robot" if r.hardware is not None else "simulation",
            "success": bool(r.success), "message": r.message, "duration": float(r.t[-1]),
            "rms_q_err": m["rms_q_err"], "max_q_err": m["max_q_err"], "rms_qd_err": m["rms_qd_err"],
            "max_qd_err": m["max_qd_err"],
            "rms_q_err_per_joint": _rms(r.q_err).tolist(), "rms_tau_applied_per_joint": _rms(r.tau_applied).tolist(),
            "mean_abs_tau_ext_hat_per_joint": (np.mean(np.abs(hat), axis=0).tolist() if np.all(np.isfinite(hat))
                                               else [float("nan")] * len(r.joint_names)),
        }
    base = np.asarray(out["runs"][labels[0]]["rms_q_err_per_joint"])
    for label in labels:
        own = np.asarray(out["runs"][label]["rms_q_err_per_joint"])
        out["runs"][label]["rms_q_err_ratio_to_first"] = (own / np.where(base > 0, base, np.nan)).tolist()
    return out


def _figure(results: dict):
    from .plots import _pyplot

    plt = _pyplot()
    n = len(next(iter(results.values())).joint_names)
    fig, ax = plt.subplots(3, 1, figsize=(9, 10))
    for label, r in results.items():
        ax[0].plot(r.t, np.linalg.norm(r.q_err, axis=1), label=label)
    ax[0].set_ylabel("||q_err|| [rad]")
    ax[0].set_xlabel("t [s]")
    ax[0].legend(fontsize="small")
    width = 0.8 / len(results)
    x = np.arange(n)
    for i, (label, r) in enumerate(results.items()):
        ax[1].bar(x + i * width - 0.4 + width / 2, 1e3 * _rms(r.q_err), width, label=label)
    ax[1].set_xticks(x, list(next(iter(results.values())).joint_names))
    ax[1].set_ylabel("RMS q_err [mrad]")
    ax[1].legend(fontsize="small")
    j = int(np.argmax(_rms(next(iter(results.values())).tau_applied)))  # the first run's most loaded joint
    for label, r in results.items():
        ax[2].plot(r.t, r.tau_applied[:, j], label=f"{label}")
    ax[2].set_ylabel(f"tau applied, {next(iter(results.values())).joint_names[j]} [Nm]")
    ax[2].set_xlabel("t [s]")
    ax[2].legend(fontsize="small")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def _table(rows, header) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def page(numbers: dict, png: bytes, title: str, notes: Sequence[str] = ()) -> str:
    """The comparison as one self-contained HTML page."""
    runs = numbers["runs"]
    summary = [[label, r["source"], "ok" if r["success"] else f"stopped: {r['message']}",
                f"{1e3 * r['rms_q_err']:.2f}", f"{1e3 * r['max_q_err']:.2f}", f"{1e3 * r['rms_qd_err']:.2f}"]
               for label, r in runs.items()]
    per_joint = [[label] + [f"{1e3 * v:.2f}" for v in r["rms_q_err_per_joint"]] for label, r in runs.items()]
    ratio = [[label] + [f"{v:.2f}" for v in r["rms_q_err_ratio_to_first"]] for label, r in runs.items()]
    torques = [[label] + [f"{v:.2f}" for v in r["rms_tau_applied_per_joint"]] for label, r in runs.items()]
    observed = [[label] + [f"{v:.2f}" for v in r["mean_abs_tau_ext_hat_per_joint"]] for label, r in runs.items()
                if np.all(np.isfinite(r["mean_abs_tau_ext_hat_per_joint"]))]
    J = numbers["joints"]
    parts = [f"<!doctype html><meta charset='utf-8'><title>{html.escape(title)}</title>",
             "<style>body{font-family:sans-serif;max-width:1000px;margin:auto}td,th{padding:2px 8px;text-align:right}"
             "table{border-collapse:collapse}tr:nth-child(even){background:#f4f4f4}</style>",
             f"<h1>{html.escape(title)}</h1>",
             _table(summary, ["run", "source", "status", "RMS ||q_err|| [mrad]", "max ||q_err|| [mrad]",
                              "RMS ||qd_err|| [mrad/s]"]),
             "<h2>RMS q_err per joint [mrad]</h2>", _table(per_joint, ["run"] + J),
             f"<h2>RMS q_err per joint, relative to {html.escape(next(iter(runs)))}</h2>", _table(ratio, ["run"] + J),
             "<h2>RMS torque the links got [Nm] (tau_applied; on a robot the measured tau_J)</h2>",
             _table(torques, ["run"] + J)]
    if observed:
        parts += ["<h2>What the momentum observer sees: mean |tau_ext_hat| [Nm]</h2>",
                  "<p>With no external torque applied, the observer's estimate is every torque the "
                  "controller's model does not explain (friction, rotor inertia, mass errors).</p>",
                  _table(observed, ["run"] + J)]
    if notes:
        parts += ["<h2>Why they differ</h2><ul>"] + [f"<li>{html.escape(n)}</li>" for n in notes] + ["</ul>"]
    parts.append(f"<img alt='tracking errors and torques' style='max-width:100%' "
                 f"src='data:image/png;base64,{base64.b64encode(png).decode()}'>")
    return "\n".join(parts) + "\n"


def write_comparison(results: dict, out, *, title: Optional[str] = None, notes: Sequence[str] = ()) -> Path:
    """compare.html, compare.png and compare.json of `results` ({label: Result})
    into the results folder `out` (gtc._results_dir: created, or replaced if gtc
    wrote it; anything else is refused before any work)."""
    from .. import _results_dir
    from .plots import _pyplot

    _results_dir.check_writable(out, "out")
    numbers = compare_results(results)
    title = title or "Prediction against measurement: " + ", ".join(results)
    fig = _figure(results)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    _pyplot().close(fig)
    png = buf.getvalue()
    with _results_dir.writing(out, "comparison", name="out") as tmp:
        (tmp / "compare.png").write_bytes(png)
        (tmp / "compare.json").write_text(json.dumps(dict(numbers, title=title, notes=list(notes)), indent=2))
        (tmp / "compare.html").write_text(page(numbers, png, title, notes), encoding="utf-8")
    return Path(out)


def comparison_text(numbers: dict) -> str:
    """The comparison's summary for a terminal."""
    lines = [f"  {'run':<28}{'source':<12}{'RMS ||q_err||':>15}{'max ||q_err||':>15}{'RMS ||qd_err||':>16}",
             f"  {'':<28}{'':<12}{'[mrad]':>15}{'[mrad]':>15}{'[mrad/s]':>16}"]
    for label, r in numbers["runs"].items():
        lines.append(f"  {label:<28}{r['source']:<12}{1e3 * r['rms_q_err']:>15.2f}{1e3 * r['max_q_err']:>15.2f}"
                     f"{1e3 * r['rms_qd_err']:>16.2f}")
    return "\n".join(lines)
