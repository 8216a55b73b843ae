"""gtc reproduce: run the paper's experiments, write figures, tables, raw
results and one HTML page with the verdicts at the top."""

from __future__ import annotations

import dataclasses
import html
import re
import json
import platform
import time
from importlib.metadata import version
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from . import experiments as ex
from ._html import _plt, _rng, _save, _table_html
from .. import _results_dir
from ..models import lwr4plus

PARTS = ("exp1", "exp2", "exp3", "theory", "task", "adaptation")
PLANTS = ("rigid", "elastic")  # the plants of the verdict table's columns (gtc.paper.elastic)
ELASTIC_PARTS = ("exp1", "exp2", "exp3", "theory")  # Sec. 4 on the elastic plant (no task space, no adaptation)


# figures ----------------------------------------------------------------------


def fig_exp1(e1: ex.Exp1, out: Path) -> list[str]:
    plt = _plt()
    names = []
    r0 = e1.results[0]
    fig, ax = plt.subplots(figsize=(8, 4))
    for j, n in enumerate(r0.joint_names):
        ax.plot(r0.t, r0.q_des[:, j], label=f"J{j + 1} ({n})")
    ax.set(title="Fig. 2a: desired joint trajectory", xlabel="t [s]", ylabel="q_des [rad]")
    ax.legend(ncol=4, fontsize="small")
    ax.grid(alpha=0.3)
    _save(fig, out / "fig2a_trajectory.png")
    names.append("fig2a_trajectory.png")

    fig, ax = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for k, r in zip(e1.k_values, e1.results):
        ax[0].semilogy(r.t, np.linalg.norm(r.q_err, axis=1), label=f"K = {k:g} H")
        ax[1].semilogy(r.t, np.linalg.norm(r.qd_err, axis=1), label=f"K = {k:g} H")
    ax[0].set(title="Fig. 2b/c: tracking errors for each K (Omega = 30 1/s, H as in Exp. 1)", ylabel="||q_err|| [rad]")
    ax[1].set(xlabel="t [s]", ylabel="||qd_err|| [rad/s]")
    ax[0].legend(ncol=4, fontsize="small")
    for a in ax:
        a.grid(alpha=0.3)
    _save(fig, out / "fig2bc_errors.png")
    names.append("fig2bc_errors.png")

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(e1.k_values))
    labels = [f"{k:g} H" for k in e1.k_values]

    def bars(a, values, offset, width, **kw):  # mean over seeds, the seed range as error bar
        m = values.mean(axis=1) if values.ndim == 2 else values
        err = None if values.ndim == 1 else [m - values.min(axis=1), values.max(axis=1) - m]
        a.bar(x + offset, m, width, yerr=err, capsize=2, **kw)

    bars(ax[0], 1e3 * e1.rms_q, 0.0, 0.6, color="C0")
    ax[0].set(title="Fig. 1b: RMS ||q_err|| per parameterization", xlabel="K", ylabel="[mrad]", yscale="log")
    bars(ax[1], 1e3 * e1.rms_qd, -0.3, 0.3, color="C1", label="with noise (true velocity)")
    bars(ax[1], 1e3 * e1.rms_qd_measured, 0.0, 0.3, color="C3", label="with noise (measured velocity)")
    bars(ax[1], 1e3 * e1.rms_qd_noise_free, 0.3, 0.3, color="C2", label="noise-free")
    ax[1].set(title="RMS ||qd_err|| per parameterization", xlabel="K", ylabel="[mrad/s]", yscale="log")
    ax[1].legend(fontsize="small")
    for a in ax:
        a.set_xticks(x, labels)
        a.grid(alpha=0.3, axis="y")
    _save(fig, out / "fig1b_rms.png")
    names.append("fig1b_rms.png")
    return names


def fig_exp2(e2: ex.Exp2, setup: ex.Setup, out: Path) -> list[str]:
    plt = _plt()
    t0, t1 = setup.exp2_window
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    r = e2.disturbed[0]
    for j in range(3):
        ax[0, 0].plot(r.t, r.tau_ext[:, j], label=f"J{j + 1}")
    ax[0, 0].set(title="Fig. 3a: virtual external torques", xlabel="t [s]", ylabel="tau_ext [Nm]")
    ax[0, 0].legend()
    for label, rd in zip(e2.labels, e2.disturbed):
        ax[0, 1].semilogy(rd.t, np.linalg.norm(rd.q_err, axis=1), label=label)
        ax[1, 0].semilogy(rd.t, np.linalg.norm(rd.qd_err, axis=1), label=label)
    ax[0, 1].set(title="Fig. 3b: position error", xlabel="t [s]", ylabel="||q_err|| [rad]")
    ax[1, 0].set(title="Fig. 3c: velocity error", xlabel="t [s]", ylabel="||qd_err|| [rad/s]")
    for i, (label, rd, ru) in enumerate(zip(e2.labels, e2.disturbed, e2.undisturbed)):
        ax[1, 1].plot(rd.t, 1e3 * rd.q_err[:, 1], color=f"C{i}", label=f"{label}: measured joint-2 error")
        ax[1, 1].plot(rd.t, 1e3 * (rd.q_err[:, 1] - ru.q_err[:, 1]), color=f"C{i}", ls=":", lw=1,
                      label=f"{label}: minus an undisturbed twin run")
        ax[1, 1].hlines(1e3 * e2.predicted[i, 1], t0, t1, colors=f"C{i}", linestyles="dashed", label=f"{label}: K_eff^-1 tau_ext")
    ax[1, 1].set(title="Fig. 3d: joint-2 error vs static prediction", xlabel="t [s]", ylabel="[mrad]")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.axvspan(t0, t1, color="0.9", zorder=-1)
        a.legend(fontsize="small")
    _save(fig, out / "fig3_external_torques.png")
    return ["fig3_external_torques.png"]


def fig_exp3(e3: ex.Exp3, setup: ex.Setup, out: Path) -> list[str]:
    plt = _plt()
    names = []
    push = setup.exp3_push
    groups = [("fig5_interaction.png", "Fig. 5: physical interaction, SLC vs high stiffness", [1, 2]),
              ("fig6_zero_stiffness.png", "Fig. 6: physical interaction, zero perceived stiffness", [0])]
    for fname, title, idx in groups:
        fig, ax = plt.subplots(2, len(idx), figsize=(6 * len(idx), 6.5), squeeze=False)
        for c, i in enumerate(idx):
            r, k = e3.results[i], e3.k_values[i]
            for j in range(r.q.shape[1]):
                ax[0, c].plot(r.t, r.tau_ext_hat[:, j], color=f"C{j}", label=f"J{j + 1}")
                ax[0, c].plot(r.t, r.tau_ext[:, j], color=f"C{j}", ls=":", lw=1)
                ax[1, c].plot(r.t, 1e3 * r.q_err[:, j], color=f"C{j}", label=f"J{j + 1}")
            ax[0, c].set(title=f"K = {k:g} H, K_eff of J1 = {e3.K_eff[i][0]:g} Nm/rad",
                         ylabel="tau_ext: observer (solid), true (dotted) [Nm]")
            ax[1, c].set(xlabel="t [s]", ylabel="q_err [mrad]")
            for a in ax[:, c]:
                a.axvspan(push.t_start, push.t_end, color="0.9", zorder=-1)
                a.grid(alpha=0.3)
            ax[0, c].legend(ncol=4, fontsize="x-small")
        fig.suptitle(title)
        _save(fig, out / fname)
        names.append(fname)
    return names


def fig_theory(th: ex.Theory, out: Path) -> list[str]:
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    r = th.decay
    ax[0].semilogy(r.t, r.V / r.V[0], label="V_GTC(t) / V(0), simulated")
    ax[0].semilogy(r.t, np.exp(-2 * th.alpha * r.t), "--", label=f"exp(-2 alpha t), alpha = {th.alpha:g}")
    ax[0].set(title="Eq. (30): H = alpha M, Omega = alpha I", xlabel="t [s]", ylabel="V / V(0)")
    ax[0].legend()
    for g, rr, p in zip(th.gammas, th.gamma_runs, th.gamma_predicted):
        line, = ax[1].plot(rr.t, 1e3 * np.linalg.norm(rr.q_err, axis=1), label=f"gamma = {g:g}")
        if np.all(np.isfinite(p)):
            ax[1].axhline(1e3 * np.linalg.norm(p), color=line.get_color(), ls="--", lw=1)
    ax[1].set(title="K = gamma H Omega under a constant torque (dashed: K_eff^-1 tau)", xlabel="t [s]", ylabel="||q_err|| [mrad]")
    ax[1].legend()
    for a in ax:
        a.grid(alpha=0.3)
    _save(fig, out / "theory.png")
    return ["theory.png"]


def fig_task(ts: ex.TaskSpace, out: Path) -> list[str]:
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    r0 = ts.results[0]
    ax[0].plot(r0.x_des[:, 1], r0.x_des[:, 2], "k--", label="desired")
    for k, r in zip(ts.stiffness, ts.results):
        ax[0].plot(r.x[:, 1], r.x[:, 2], label=f"K_x = {k:g} N/m")
        ax[1].semilogy(r.t, 1e3 * np.linalg.norm(r.x_err[:, :3], axis=1), label=f"K_x = {k:g} N/m")
        ax[2].semilogy(r.t, np.linalg.norm(r.x_err[:, 3:6], axis=1), label=f"K_x = {k:g} N/m")
    ax[0].set(title="flange path (y-z plane)", xlabel="y [m]", ylabel="z [m]", aspect="equal")
    ax[1].set(title="flange position error", xlabel="t [s]", ylabel="||p_err|| [mm]")
    ax[2].set(title="orientation error (ZYX Euler)", xlabel="t [s]", ylabel="||euler_err|| [rad]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize="small")
    _save(fig, out / "task_space.png")
    return ["task_space.png"]


# report ----------------------------------------------------------------------


def versions() -> dict:
    return {
        "gtc": version("gtc"), "pin (Pinocchio)": version("pin"), "numpy": np.__version__,
        "matplotlib": version("matplotlib"), "mujoco": version("mujoco"), "Python": platform.python_version(),
        "platform": platform.platform(),
    }


MARKS = {"holds": "OK", "does not hold": "NO", "inconclusive": "??", "finding": "--"}
CLASSES = {"holds": "holds", "does not hold": "no", "inconclusive": "inconclusive", "finding": "finding"}
TAGS = {"claim": "", "check": " (not a claim of the paper)", "identity": " (implementation check: holds by construction)",
        "finding": ""}


def verdict_table_text(verdicts) -> str:
    """The verdicts as plain text: mark, experiment and claim, then the measured numbers."""
    lines = []
    for v in verdicts:
        lines.append(f"{MARKS[v.status]:<3}{v.experiment:<21}{v.claim}{TAGS[v.kind]}")
        lines.append(f"{'':<24}{v.measured}")
    return "\n".join(lines)


def verdict_columns_text(columns: dict) -> str:
    """One table, a column per plant: key, then each plant's mark (OK / NO / ?? inconclusive /
    -- finding, blank where the plant has no such verdict)."""
    keys = _keys(columns)
    by = {p: {v.key: v for v in vs} for p, vs in columns.items()}
    lines = ["".join(f"{p:<9}" for p in columns) + "key"]
    for k in keys:
        lines.append("".join(f"{MARKS[by[p][k].status] if k in by[p] else '':<9}" for p in columns) + k)
    return "\n".join(lines)


def _keys(columns: dict) -> list:
    keys = []
    for vs in columns.values():
        keys += [v.key for v in vs if v.key not in keys]
    return keys


def _cell_html(v) -> str:
    """One plant's verdict: its own status, kind, claim, numbers, rule and note (each plant's
    column carries its own text: a claim, rule or note may differ between plants)."""
    return (f"<td class='{CLASSES[v.status]}'><b>{v.status}</b>{html.escape(TAGS[v.kind])}<br>{html.escape(v.claim)}"
            f"<br><br>{html.escape(v.measured)}<br><br><i>rule:</i> {html.escape(v.rule)}"
            + (f"<br><i>note:</i> {html.escape(v.note)}" if v.note else "") + "</td>")


def _verdict_columns_html(columns: dict) -> str:
    """The verdict table with a column per plant, each cell its plant's own verdict (_cell_html)."""
    by = {p: {v.key: v for v in vs} for p, vs in columns.items()}
    rows = []
    for k in _keys(columns):
        first = next(by[p][k] for p in columns if k in by[p])
        cells = "".join(_cell_html(by[p][k]) if k in by[p] else "<td>(not run on this plant)</td>" for p in columns)
        rows.append(f"<tr><td>{html.escape(first.experiment)}<br><code>{k}</code></td>{cells}</tr>")
    head = "".join(f"<th>{html.escape(p)} plant</th>" for p in columns)
    return f"<h2>Verdicts</h2><table><tr><th>experiment</th>{head}</tr>" + "".join(rows) + "</table>"


def verdict_table_rst(columns: dict) -> str:
    """The site's verdict table (docs/tutorials/reproduce.rst, between its '.. verdicts:begin'
    and '.. verdicts:end' lines) from a run's verdicts: a column per plant ('\\-': the plant
    has no such verdict), the key, and the claim of the first plant that has it."""
    by = {p: {v.key: v for v in vs} for p, vs in columns.items()}
    plants = list(columns)
    lines = [".. list-table::", "   :header-rows: 1", "   :widths: 10 10 22 58", ""]
    lines += ["   * - " + plants[0]] + [f"     - {p}" for p in plants[1:]] + ["     - key", "     - claim"]
    for k in _keys(columns):
        first = next(by[p][k] for p in plants if k in by[p])
        cells = [by[p][k].status if k in by[p] else "\\-" for p in plants]
        claim = first.claim.replace("*", "\\*") + TAGS[first.kind]
        lines += ["   * - " + cells[0]] + [f"     - {c}" for c in cells[1:]] + [f"     - {k}", f"     - {claim}"]
    return "\n".join(lines) + "\n"


def write_verdict_table(doc: Path, columns: dict) -> bool:
    """Rewrite doc's verdict block from columns; True if it changed."""
    text = Path(doc).read_text()
    begin, end = ".. verdicts:begin", ".. verdicts:end"
    if begin not in text or end not in text:
        raise ValueError(f"doc: expected a file with '{begin}' and '{end}' lines, got {doc}")
    head, rest = text.split(begin, 1)
    marker_line, rest = rest.split("\n", 1)
    _, tail = rest.split(end, 1)
    new = head + begin + marker_line + "\n\n" + verdict_table_rst(columns) + "\n" + end + tail
    if new != text:
        Path(doc).write_text(new)
    return new != text


def write_html(out: Path, setup, verdicts, figures, elapsed: float, columns: Optional[dict] = None,
               elastic_setup=None) -> Path:
    css = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222} table{border-collapse:collapse;margin:1em 0}"
           " td,th{border:1px solid #bbb;padding:4px 8px;font-size:0.9em;vertical-align:top} th{background:#eee}"
           " .holds{background:#e3f6e3} .no{background:#fbe2e2} .inconclusive{background:#fff4cc} .finding{background:#eef}"
           " img{max-width:100%}")
    vrows = "".join(
        f"<tr class='{CLASSES[v.status]}'><td>{html.escape(v.experiment)}</td>"
        f"<td>{html.escape(v.claim)}{html.escape(TAGS[v.kind])}</td>"
        f"<td>{html.escape(v.measured)}</td><td><b>{v.status}</b></td><td>{html.escape(v.rule)}</td><td>{html.escape(v.note)}</td></tr>"
        for v in verdicts
    )
    parts = [
        f"<html><head><meta charset='utf-8'><title>gtc: reproduction of the GTC paper, Sec. 4</title><style>{css}</style></head><body>",
        "<h1>GTC on a simulated KUKA LWR IV+: the paper's Section 4</h1>",
        "<p>Generalized robot Tracking Controller, eq. (12), in simulation with <code>gtc reproduce</code>. "
        "Each claim of the paper, the numbers the simulation measured, the rule that decides it and where the rule's "
        "threshold comes from (<code>gtc.paper.verdicts</code>), and whether it holds. Realistic runs are repeated with "
        f"{len(setup.seeds)} noise seeds; ranges are over the seeds.</p>",
    ]
    if columns is None:
        parts += ["<h2>Verdicts</h2><table><tr><th>experiment</th><th>claim</th><th>measured</th><th>verdict</th>"
                  "<th>rule</th><th>note</th></tr>", vrows, "</table>"]
    else:
        parts.append(_verdict_columns_html(columns))
    for title, fig_list, tbl in figures:
        parts.append(f"<h2>{html.escape(title)}</h2>")
        if tbl is not None:
            parts.append(tbl)
        for f in fig_list:
            parts.append(f"<p><img src='{f}' alt='{f}'></p>")
    parts.append("<h2>Model, parameters and plant realism</h2>")
    parts.append("<pre>" + html.escape(lwr4plus.SOURCES) + "</pre>")
    parts.append(_table_html([(k, json.dumps(v) if not isinstance(v, str) else v) for k, v in setup.parameters().items()], ["parameter", "value"]))
    if elastic_setup is not None:
        from ..models import lwr4plus_elastic

        parts.append("<h3>The elastic plant</h3>")
        parts.append(_table_html([(k, json.dumps(v) if not isinstance(v, str) else v)
                                  for k, v in elastic_setup.parameters().items()], ["parameter", "value"]))
        parts.append(_table_html([(r["name"], r["symbol"], r["unit"], json.dumps(r["value"]), json.dumps(r["low"]),
                                   json.dumps(r["high"]), r["status"], r["source"]) for r in lwr4plus_elastic.table()],
                                 ["parameter", "symbol", "unit", "value", "low", "high", "status", "source"]))
    parts.append("<h2>Software</h2>" + _table_html(list(versions().items()), ["package", "version"]))
    parts.append(f"<p>Run time {elapsed:.1f} s. Raw results (npz, metrics; the first seed of each run, time series of more "
                 f"than {RAW_ROWS} ticks saved every k-th tick, k = log_every in metrics.json) in <code>raw/</code>; tables with every seed "
                 "in <code>*.csv</code>; every verdict with its rule in <code>verdicts.json</code>.</p>")
    parts.append("</body></html>")
    path = out / "report.html"
    path.write_text("\n".join(parts))
    return path


def _section_exp1(e1: ex.Exp1, out: Path):
    rows = [(f"{k:g} H", c, _rng(q, 1e3, ".3f"), _rng(qd, 1e3), _rng(qdm, 1e3), _rng(qf, 1e3), _rng(qn, 1e3),
             f"{int(f.sum())}/{f.size}")
            for k, c, q, qd, qdm, qf, qn, f in zip(e1.k_values, e1.certificates, e1.rms_q, e1.rms_qd, e1.rms_qd_measured,
                                                   e1.rms_qd_noise_free, e1.rms_qd_noise_part, e1.finished)]
    S = len(e1.seeds)
    cols = [np.asarray(e1.k_values, float)] + [a[:, j] for a in (e1.rms_q, e1.rms_qd, e1.rms_qd_measured) for j in range(S)]
    header = ["k [1/s]"] + [f"{name} seed {s} [{unit}]" for name, unit in (("rms_q_err", "rad"), ("rms_qd_err", "rad/s"),
                                                                          ("rms_qd_err_measured", "rad/s")) for s in e1.seeds]
    np.savetxt(out / "exp1_rms.csv", np.column_stack(cols + [e1.rms_qd_noise_free]), delimiter=",",
               header=",".join(header + ["rms_qd_err_noise_free [rad/s]"]), comments="")
    table = _table_html(rows, ["K", "certificate", "RMS ||q_err|| [mrad]", "RMS ||qd_err|| [mrad/s]",
                               "with the measured velocity", "noise-free", "noise-driven part", "finished"])
    return "Experiment 1: tracking", fig_exp1(e1, out), table, e1.results


def _section_exp2(e2: ex.Exp2, setup, out: Path):
    rows = [(l, f"{1e3 * p[1]:.3f}", _rng(m, 1e3, ".3f"), _rng(m / p[1], 1, ".3f"), _rng(o, 1e3, ".3f"), _rng(s, 1, ".4f"),
             f"{100 * c:.2f}")
            for l, p, m, o, s, c in zip(e2.labels, e2.predicted, e2.measured, e2.ordinary, e2.superposition, e2.coriolis_share)]
    table = _table_html(rows, ["controller", "predicted J2 deflection [mrad]", "measured J2 error [mrad]", "ratio (the paper's way)",
                               "ordinary J2 error, same phase [mrad]", "twin-run ratio (simulation only)", "Coriolis share [%]"])
    return ("Experiment 2: tracking with virtual external torques", fig_exp2(e2, setup, out), table,
            e2.undisturbed + e2.disturbed)


def _section_exp3(e3: ex.Exp3, setup, out: Path):
    rows = [(f"{k:g} H", " ".join(f"{x:g}" for x in Ke), _rng(p, 1e3), _rng(rem / p, 100, ".1f"), _rng(st, 1, ".3f"),
             _rng(np.linalg.norm(oe, axis=1), 1, ".3f"))
            for k, Ke, p, rem, st, oe in zip(e3.k_values, e3.K_eff, e3.peak, e3.remaining, e3.settle_time, e3.observer_error)]
    table = _table_html(rows, ["K", "K_eff = K + H Omega [Nm/rad]", "peak ||q_err|| [mrad]", "remaining [% of peak]",
                               "settling after release [s]", "||tau_hat - tau_ext|| [Nm]"])
    return "Experiment 3: physical interaction", fig_exp3(e3, setup, out), table, e3.results


def _section_theory(th: ex.Theory, out: Path):
    return "Theory: exact decay and the gamma boundary", fig_theory(th, out), None, (th.decay,) + th.gamma_runs


def fig_velocity(st, out: Path) -> list[str]:
    """Negative-K / SLC velocity error per variant of the velocity study (mean over seeds, the
    seed range of the ratio as error bar), true and measured velocity."""
    plt = _plt()
    i0 = list(st.k_values).index(0.0)
    neg = [i for i, k in enumerate(st.k_values) if k < 0]
    fig, ax = plt.subplots(1, 2, figsize=(13, 6), sharey=True)
    y = np.arange(len(st.labels))
    for a, (name, x) in zip(ax, (("true velocity", st.rms_qd), ("measured velocity", st.rms_qd_measured))):
        for c, i in enumerate(neg):
            r = x[:, i, :] / x[:, i0, :]  # per seed
            m = r.mean(axis=1)
            a.barh(y + (c - 0.5) * 0.4, m, 0.4, xerr=[m - r.min(axis=1), r.max(axis=1) - m], capsize=2,
                   label=f"K = {st.k_values[i]:g} H", color=f"C{c}")
        a.axvline(1.0, color="k", lw=1)
        a.set(title=f"RMS ||qd_err|| (K < 0) / SLC, {name}", xlabel="ratio (< 1: the paper's claim)")
        a.grid(alpha=0.3, axis="x")
        a.legend(fontsize="small")
    ax[0].set_yticks(y, st.labels)
    ax[0].invert_yaxis()
    _save(fig, out / "velocity_study.png")
    return ["velocity_study.png"]


def _section_velocity(st, verdict, out: Path):
    rows = []
    for lab, fac, rq, rqm, f, lo, lom in zip(st.labels, st.factors, st.rms_qd, st.rms_qd_measured, st.finished,
                                            st.lower(), st.lower(measured=True)):
        rows.append((lab, fac, ", ".join(f"{k:g}: {_rng(v, 1e3, '.1f')}" for k, v in zip(st.k_values, rq)),
                     ", ".join(f"{k:g}: {_rng(v, 1e3, '.1f')}" for k, v in zip(st.k_values, rqm)),
                     ", ".join(f"{k:g}" for k in lo) or "none", ", ".join(f"{k:g}" for k in lom) or "none",
                     f"{int(f.sum())}/{f.size}"))
    table = (f"<p><b>Answer: {html.escape(verdict.measured)}</b></p><p>Exp. 1's gains and trajectory "
             f"({st.duration:g} s, seeds {list(st.seeds)}), one factor changed at a time around the elastic plant "
             "(gtc.paper.velocity). Negative K counts as lower when every seed is below every seed of SLC.</p>"
             + _table_html(rows, ["variant", "factor", "RMS ||qd_err|| true [mrad/s] per k", "measured [mrad/s] per k",
                                  "negative k below SLC (true)", "(measured)", "finished"]))
    return ("The velocity claim (Fig. 1b): does any property of the real arm make negative K lower the velocity error?",
            fig_velocity(st, out), table, ())


def fig_stability(study, out: Path) -> list[str]:
    """The worst radius over the paper's gain sets against the armature (rigid plant, along the path
    from the invented set to B, the first joint's value on the axis) and, at each B_theta, the rigid
    plant with that armature and the elastic plant at every K_J (gtc.paper.stability)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.semilogx(study.path_armature[:, 0], study.path_worst, "o-", color="k", label="rigid plant, armature path")
    bt = np.asarray(study.shaped_ratios) * study.motor_inertia[0]
    ax.semilogx(bt, study.rigid_at_shaped.max(axis=-1), "s", color="C0", ms=9, mfc="none", label="rigid, armature = B_theta")
    for j, K in enumerate(study.stiffnesses):
        ax.semilogx(bt, study.elastic_worst[:, j], "x", color=f"C{j + 1}", ms=8, label=f"elastic, K_J = {K:g} Nm/rad")
    ax.axhline(1.0, color="r", lw=1)
    ax.axvline(study.invented_armature[0], color="gray", ls=":", label="invented armature")
    ax.set(title=f"The paper's gains at {1 / study.dt:g} Hz with {study.delay_ticks} tick of delay: worst radius (< 1 decays)",
           xlabel=f"joint {study.joint_names[0]}'s armature (rigid) or B_theta (elastic) [kg m^2]; every joint moves "
           "along ARMATURE^(1-t) B^t, B_theta = ratio B", ylabel="spectral radius")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    _save(fig, out / "stability_study.png")
    return ["stability_study.png"]


def _section_stability(stabilities, study=None, verdict=None, out: Optional[Path] = None) -> tuple:
    """The paper's gains at 1 kHz with one tick of delay: the spectral radius per gain set and plant, each
    plant's column under its own case labels (rows joined on the label); with the study of
    gtc.paper.stability (figure and raw arrays into out) its answer and numbers."""
    labels = list(dict.fromkeys(c for s in stabilities for c in s.cases))

    def cell(s, c):  # this plant's own value for the label, or nothing
        if c not in s.cases:
            return "-"
        i = s.cases.index(c)
        # ln(radius) / dt: the slowest mode's decay rate (a radius near 1 can be a slow tracking mode, not a sampling limit)
        return f"{c}: {s.radius[i]:.5f} ({s.worst_joint[i]}), rate {s.rate[i]:+.2f} 1/s"

    rows = [(c, *(cell(s, c) for s in stabilities)) for c in labels]
    rows.append(("simulated runs with the delay that finished",
                 *(f"{int(s.finished.sum())} of {s.finished.size}" for s in stabilities)))
    table = ("<p>Are the paper's exact gains stable at 1 kHz with one tick of measurement delay? The spectral radius of the "
             "sampled loop on the worst joint, worst case over sampled configurations (rigid: tuning.sampled_data_margin; "
             "elastic: the lifted multirate loop with the 3 kHz torque loop, tuning.elastic_sampled_data_margin); < 1 "
             "decays. Each plant's cell names its own gain set. The rigid plant's armature is an assumption.</p>"
             + _table_html(rows, ["gain set (K = k H)"] + [f"{s.plant} plant: gain set: radius (joint)" for s in stabilities]))
    figs = []
    if study is not None:
        from . import stability

        if verdict is not None:
            table += f"<p><b>Inertia or elasticity? {html.escape(verdict.measured.split('. ')[0])}</b></p>"
        table += ("<p>gtc.paper.stability: the rigid plant with armature B_theta and along the path from the invented "
                  "armature to B, the elastic plant over B_theta x K_J (torque damping redesigned for damping ratio 0.7 "
                  "at every point).</p><pre>" + html.escape("\n".join(stability.lines(study))) + "</pre>")
        if out is not None:
            figs = fig_stability(study, out)
            np.savez(out / "stability_study.npz", **stability.arrays(study))
    return ("Stability: the paper's gains at 1 kHz with one tick of delay", figs, table)


def _section_task(ts: ex.TaskSpace, out: Path):
    rows = [(f"{k:g}", _rng(rp, 1e3, ".3f"), _rng(fp, 1e3, ".3f")) for k, rp, fp in zip(ts.stiffness, ts.rms_position, ts.final_position)]
    table = _table_html(rows, ["K_x (position) [N/m]", "RMS flange error [mm]", "final flange error [mm]"])
    return ("Task space (Sec. 3.3): the flange on a circle, pose + elbow joint (m = n = 7)", fig_task(ts, out), table,
            ts.results)


def reproduce(out, *, only=PARTS, quick: bool = False, progress: Optional[Callable] = print, plants=PLANTS) -> dict:
    """Run the selected parts, write the report folder `out` and return the verdicts.

    plants: the rigid plant (the verdicts, verdicts.json) and the elastic one
    (Exps. 1-3 and the theory of `only` again on gtc.paper.elastic.elastic_setup();
    elastic_verdicts, verdicts_elastic.json, figures and raw runs in elastic/),
    one verdict table with a column per plant.

    gtc replaces only what gtc wrote (gtc._results_dir): `out` is created, or
    replaced whole if it is an earlier gtc folder; a folder holding anything
    else, a file, the working directory or an unwritable place is refused with
    ValueError before any experiment runs. The report is written beside `out`
    and swapped in at the end: a failed run leaves `out` as it was."""
    only = tuple(only)
    bad = [p for p in only if p not in PARTS]
    if bad:
        raise ValueError(f"only: expected some of {', '.join(PARTS)}, got {', '.join(bad)}")
    plants = tuple(plants)
    if not plants or any(p not in PLANTS for p in plants) or len(set(plants)) != len(plants):
        raise ValueError(f"plants: expected some of {', '.join(PLANTS)}, got {', '.join(map(str, plants)) or 'none'}")
    with _results_dir.writing(out, "report") as tmp:
        res = _run(tmp, only, quick, progress, plants)
    return dict(res, out=Path(out))


def _run(tmp: Path, only, quick: bool, progress, plants=("rigid",)) -> dict:
    """The experiments of `only`, their figures, tables, raw results and report.html, into the folder tmp."""
    from . import elastic as el

    (tmp / "raw").mkdir()
    started = time.perf_counter()
    setup = ex.paper_setup(quick=quick)
    e1 = ex.experiment1(setup, progress) if "exp1" in only and "rigid" in plants else None
    e2 = ex.experiment2(setup, progress) if "exp2" in only and "rigid" in plants else None
    e3 = ex.experiment3(setup, progress) if "exp3" in only and "rigid" in plants else None
    th = ex.theory(setup, progress) if "theory" in only and "rigid" in plants else None
    ts = ex.task_space(setup, progress) if "task" in only and "rigid" in plants else None
    st = el.stability(setup, e1, e3, progress) if ("exp1" in only or "exp3" in only) and "rigid" in plants else None
    verdicts = ex.verdicts(e1, e2, e3, th, ts, st) if "rigid" in plants else []
    ad = None
    if "adaptation" in only and "rigid" in plants:  # the adaptive GTC (gtc.paper.adaptation); its GTC side is Exp. 1's when run
        from . import adaptation

        ad = adaptation.adaptation(setup, e1, progress)
        verdicts += adaptation.verdicts(ad)
    elastic = _run_elastic(tmp, only, quick, progress) if "elastic" in plants else None
    rigid_time = time.perf_counter() - started - (elastic["elapsed"] if elastic else 0.0)
    if progress:
        progress("figures and report ...")
    figures = []
    for section in (_section_exp1(e1, tmp) if e1 is not None else None, _section_exp2(e2, setup, tmp) if e2 is not None else None,
                    _section_exp3(e3, setup, tmp) if e3 is not None else None, _section_theory(th, tmp) if th is not None else None,
                    _section_task(ts, tmp) if ts is not None else None,
                    adaptation.section(ad, tmp) if ad is not None else None):
        if section is not None:
            title, figs, tbl, runs = section
            figures.append((title, figs, tbl))
            for r in runs:
                _raw(r, tmp)
    if e3 is not None or ts is not None:  # 3D replays (needs meshcat; still frames need chromium)
        from ..viz.replay import report_replays

        figures.append(report_replays(tmp, e3, ts, setup))
    columns = {"rigid": verdicts} if "rigid" in plants else {}
    if elastic is not None:
        stab = [x for x in (st, elastic["stability"]) if x is not None]
        study = None
        if elastic["stability"] is not None:  # inertia or elasticity? (gtc.paper.stability, issue 25 item 6)
            from . import stability

            study = stability.study(quick=quick, progress=progress)
            elastic["verdicts"].append(stability.verdict(study))
        if stab:
            figures.append(_section_stability(stab, study, elastic["verdicts"][-1] if study is not None else None, tmp))
        figures += elastic["figures"]
        columns["elastic"] = elastic["verdicts"]
        (tmp / "verdicts_elastic.json").write_text(json.dumps([v.to_dict() for v in elastic["verdicts"]], indent=2))
    elapsed = time.perf_counter() - started
    if "rigid" in plants:
        (tmp / "verdicts.json").write_text(json.dumps([v.to_dict() for v in verdicts], indent=2))
    write_html(tmp, setup, verdicts, figures, elapsed, columns=columns,
               elastic_setup=None if elastic is None else elastic["setup"])
    return {"verdicts": verdicts, "elastic_verdicts": None if elastic is None else elastic["verdicts"], "columns": columns,
            "elapsed": elapsed, "elapsed_rigid": rigid_time, "elapsed_elastic": None if elastic is None else elastic["elapsed"],
            "adaptation_elapsed": None if ad is None else ad.elapsed,
            # the measurements behind the verdicts, per plant (tests recompute the printed numbers from them)
            "data": {"rigid": dict(e1=e1, e2=e2, e3=e3, th=th, ts=ts, st=st, ad=ad),
                     "elastic": None if elastic is None else elastic["data"]}}


def _run_elastic(tmp: Path, only, quick: bool, progress) -> dict:
    """Exps. 1-3 and the theory of `only` on the elastic plant (gtc.paper.elastic): verdicts,
    figures and raw runs in tmp/elastic/."""
    from . import elastic as el

    started = time.perf_counter()
    d = tmp / "elastic"
    (d / "raw").mkdir(parents=True)
    setup = el.elastic_setup(quick=quick)
    say = None if progress is None else (lambda s: progress("elastic " + s))
    e1 = ex.experiment1(setup, say) if "exp1" in only else None
    e2 = ex.experiment2(setup, say) if "exp2" in only else None
    e3 = ex.experiment3(setup, say) if "exp3" in only else None
    th = ex.theory(setup, say) if "theory" in only else None
    st = el.stability(setup, e1, e3, say) if e1 is not None or e3 is not None else None
    verdicts = ex.verdicts(e1, e2, e3, th, None, st)
    figures = []
    if "exp1" in only:  # the velocity claim, investigated (gtc.paper.velocity)
        from . import velocity

        vs = velocity.velocity_study(quick=quick, progress=progress)
        vv = velocity.velocity_verdict(vs.labels, vs.k_values, vs.rms_qd, vs.rms_qd_measured, vs.finished, vs.Omega)
        verdicts.append(vv)
        title, figs, tbl, _ = _section_velocity(vs, vv, d)
        figures.append((title, ["elastic/" + f for f in figs], tbl))
        np.savez(d / "velocity_study.npz", rms_qd=vs.rms_qd, rms_qd_measured=vs.rms_qd_measured, finished=vs.finished,
                 k_values=np.array(vs.k_values), labels=np.array(vs.labels), seeds=np.array(vs.seeds))
    for section in (_section_exp1(e1, d) if e1 is not None else None, _section_exp2(e2, setup, d) if e2 is not None else None,
                    _section_exp3(e3, setup, d) if e3 is not None else None, _section_theory(th, d) if th is not None else None):
        if section is not None:
            title, figs, tbl, runs = section
            figures.append(("Elastic plant: " + title, ["elastic/" + f for f in figs], tbl))
            for r in runs:
                _raw(r, d)
    return {"verdicts": verdicts, "figures": figures, "setup": setup, "stability": st,
            "elapsed": time.perf_counter() - started,
            "data": dict(e1=e1, e2=e2, e3=e3, th=th, st=st, vs=vs if "exp1" in only else None)}


RAW_ROWS = 10000  # raw time series longer than this are saved decimated (every k-th tick)


def _raw(result, directory: Path):
    """raw/<run name>/: results.npz (compressed; gtc.Result.load reads it back) and metrics.json."""
    d = directory / "raw" / re.sub(r"[^A-Za-z0-9.+-]+", "_", result.name)
    d.mkdir(parents=True, exist_ok=False)  # one folder per run: a name clash is a bug
    # a long run is kept every step-th tick (Result.log_every says so; Result.load reads it back)
    step = max(1, -(-result.t.size // RAW_ROWS))
    if step > 1:
        thin = {k: v[::step] for k, v in result.arrays().items()}
        result = dataclasses.replace(result, **thin, log_every=result.log_every * step)
    result._write(d, csv=False, compress=True)


def load_columns(run) -> dict:
    """A report folder's verdicts (verdicts.json, verdicts_elastic.json) as {plant: [Verdict]}."""
    from .verdicts import Verdict

    run = Path(run)
    names = (("rigid", "verdicts.json"), ("elastic", "verdicts_elastic.json"))
    found = {p: run / f for p, f in names if (run / f).is_file()}
    if not found:
        raise ValueError(f"run: expected a gtc reproduce folder with verdicts.json or verdicts_elastic.json, got {run}")
    fields = {f.name for f in dataclasses.fields(Verdict)}
    return {p: [Verdict(**{k: v for k, v in d.items() if k in fields}) for d in json.loads(f.read_text())]
            for p, f in found.items()}


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m gtc.paper.report",
                                 description="write the site's verdict table from a gtc reproduce folder")
    ap.add_argument("--table", required=True, metavar="RUN", help="the report folder of a full gtc reproduce")
    ap.add_argument("--doc", default="docs/tutorials/reproduce.rst", help="the page whose verdict block is rewritten")
    args = ap.parse_args(argv)
    changed = write_verdict_table(Path(args.doc), load_columns(args.table))
    print(f"{args.doc}: {'rewritten' if changed else 'unchanged'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
