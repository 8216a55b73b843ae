"""The report's "Adaptation" section: the adaptive GTC (gtc.AdaptiveGTC, the part
the paper's Sec. 5 leaves out "for clarity" and names as the extension that
"increases the robustness w.r.t. parameter uncertainties") on the paper's
simulated LWR IV+ (the setup of gtc.paper.experiments).

    a = adaptation(setup, e1)          # e1: Exp. 1's GTC numbers (None: rerun here)
    out = verdicts(a)                  # Verdict records, decided by gtc.paper.rules
    title, figures, table, runs = section(a, folder)

(i)   sag: Exp. 3's zero-stiffness hold (K = -H Omega) on the CAD plant, whose
      gravity differs from the controller's model: without adaptation, with the
      gradient and the natural law (every body adapts, from the same physically
      consistent start), and on a plant equal to the model (no mismatch);
(ii)  payload: Exp. 1's trajectory with an unknown payload at the flange
      (K = PAYLOAD_K H): RMS ||q_err||, ||qd_err|| per trajectory period, the
      flange body's estimate (mass, centre of mass) against the plant's;
(iii) sweep: Exp. 1's K sweep with adaptation on (every body, both laws)
      against Exp. 1's GTC numbers.

Every realistic run is repeated with the setup's noise seeds, on the nominal plant (the seeds of
Exps. 1-3 also draw their plants; here they vary the noise only, see adaptation()).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from . import rules
from ._html import _plt, _rng, _save, _table_html
from .experiments import Exp1, Setup, _gtc, _progress, per_period_rms
from .verdicts import Verdict, _interval
from ..control import adaptive
from ..control.adaptive import AdaptiveGTC
from ..control.trajectory import Hold
from ..simulation.plant import Payload
from ..simulation.scenario import Scenario, simulate

LAWS = ("gradient", "natural")
LABELS = ("GTC", "adaptive GTC (gradient)", "adaptive GTC (natural)")
# every body adapts in (i) and (iii); the gains: fast enough to learn within a
# trajectory period, slow enough to stay stable over the whole sweep. The gradient
# law leaks toward its start (sigma-modification, sigma [1/s]): without it its
# estimate drifts under the measurement noise and friction, and in the full 30 s
# sweep the loop went unstable after about 20 s at K = 100 H and K = -25 H
# (Gamma = 0.1, sigma = 0); the natural law needs no leakage here
GAINS_ALL = {"gradient": {"Gamma": 0.1, "sigma": 0.1}, "natural": {"gamma": 0.1}}
# (ii): only the payload's link adapts
PAYLOAD_BODY = "lwr_link_7"
PAYLOAD = Payload(2.5, com=(0.0, 0.0, 0.05), link=PAYLOAD_BODY)
PAYLOAD_K = 10.0  # K = PAYLOAD_K H [1/s]
GAINS_PAYLOAD = {"gradient": {"Gamma": 0.3, "sigma": 0.1}, "natural": {"gamma": 0.5}}
START_MIN_EIGENVALUE = 1e-4  # [kg m^2]: the start, nearest_physical of the identified model


@dataclass(frozen=True)
class Adaptation:
    seeds: tuple
    # (i) the zero-stiffness hold, ||q_err|| at the end [rad], (seeds,) or (laws, seeds)
    sag_unadapted: np.ndarray
    sag_adaptive: np.ndarray
    sag_exact: np.ndarray  # the plant equal to the controller's model
    sag_nonphysical: np.ndarray  # (laws, seeds) share of ticks with a non-physical estimate
    sag_results: tuple  # first seed: GTC, gradient, natural, exact model
    gravity_mismatch: float
    # (ii) the payload
    payload: Payload
    payload_k: float
    windows: tuple  # ((t0, t1), ...) [s], one per trajectory period
    payload_rms_q: np.ndarray  # (3, seeds, windows) GTC, gradient, natural [rad]
    payload_rms_qd: np.ndarray  # (3, seeds, windows) [rad/s]
    payload_finished: np.ndarray  # (3, seeds)
    mass_true: float  # the plant's payload body (link + payload) [kg]
    mass_initial: float  # the estimate's start [kg]
    mass_estimate: np.ndarray  # (laws, seeds, windows) mean over each window [kg]
    com_true: np.ndarray  # (3,) [m] in the link frame
    payload_nonphysical: np.ndarray  # (laws, seeds)
    payload_results: tuple  # first seed: GTC, gradient, natural
    payload_offset: int  # index of the payload body's mass in theta
    # (iii) the K sweep
    k_values: tuple
    sweep_rms_q: np.ndarray  # (laws, len(k), seeds) [rad]
    sweep_rms_qd: np.ndarray  # (laws, len(k), seeds) [rad/s]
    sweep_finished: np.ndarray  # (laws, len(k), seeds)
    sweep_per_period_q: np.ndarray  # (laws, len(k), seeds, periods - 1)
    sweep_per_period_qd: np.ndarray
    gtc_rms_q: np.ndarray  # (len(k), seeds): Exp. 1's GTC
    gtc_rms_qd: np.ndarray
    Omega: float
    period: float
    elapsed: float  # [s] the section's run time


def _nonphysical(r, n_bodies: int) -> float:
    """The share of ticks with at least one body's pseudo-inertia not positive definite."""
    return float(np.mean((adaptive.min_eigenvalues(r.pi_hat[:, :10 * n_bodies]) <= 0).any(axis=1)))


def _controller(setup: Setup, law: str, k: float, H, gains: dict, start, **kw) -> AdaptiveGTC:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # K = -H Omega is run on purpose (no certificate)
        return AdaptiveGTC(setup.controller_robot, K=k * H, Omega=setup.Omega, H=H, law=law, theta0=start, dt=setup.dt,
                           allow_uncertified=k <= -setup.Omega, **gains[law], **kw)


def _mean_over(r, key_values, windows) -> np.ndarray:
    return np.array([key_values[(r.t >= a) & (r.t < b)].mean() if np.any((r.t >= a) & (r.t < b)) else np.nan
                     for a, b in windows])


def adaptation(setup: Setup, e1: Optional[Exp1] = None, progress: Optional[Callable] = None) -> Adaptation:
    """Run (i)-(iii) (module docstring); e1 gives (iii)'s GTC side (None: run here). The study
    runs the nominal plant (its seeds vary the noise only, Setup.plant_draws off): (ii)'s truth is
    the plant's own payload link, one value for every seed; a setup whose seeds draw their plants
    (the default) has its Exp. 1 rerun here on the nominal plant for (iii)."""
    started = time.perf_counter()
    if setup.plant_draws:
        setup, e1 = dataclasses.replace(setup, plant_draws=False), None
    robot, Om, seeds = setup.controller_robot, setup.Omega, setup.seeds
    N = len(adaptive.body_names(robot))
    start = adaptive.nearest_physical(robot.inertial_parameters(), START_MIN_EIGENVALUE)

    def run(ctrl, trajectory, duration, plant, seed, name, max_error=3.0):
        sc = Scenario(robot=robot, controller=ctrl, trajectory=trajectory, duration=duration, plant=plant, dt=setup.dt,
                      seed=seed, max_error=max_error, name=name)
        return simulate(sc, raise_on_failure=False)

    # (i) the zero-stiffness hold: no adaptation, each law, and no mismatch
    _progress(progress, "adaptation: the zero-stiffness hold on the CAD plant")
    H3, hold, T3 = setup.H_interaction, Hold(setup.exp3_q), setup.exp3_duration
    S = len(seeds)
    sag_u, sag_e, sag_a, sag_np = np.zeros(S), np.zeros(S), np.zeros((2, S)), np.zeros((2, S))
    sag_runs = []
    for j, seed in enumerate(seeds):
        rs = [run(_gtc(robot, -Om, Om, H3), hold, T3, setup.plant(), seed, "adaptation sag GTC")]
        rs += [run(_controller(setup, law, -Om, H3, GAINS_ALL, start), hold, T3, setup.plant(), seed, f"adaptation sag {law}")
               for law in LAWS]
        rs.append(run(_gtc(robot, -Om, Om, H3), hold, T3, setup.plant(robot=setup.interaction_plant_robot), seed,
                      "adaptation sag GTC exact model"))
        final = [float(np.linalg.norm(r.q_err[-1])) for r in rs]
        sag_u[j], sag_a[:, j], sag_e[j] = final[0], final[1:3], final[3]
        sag_np[:, j] = [_nonphysical(r, N) for r in rs[1:3]]
        if j == 0:
            sag_runs = rs
    g_id, g_cad = robot.gravity(setup.exp3_q), setup.plant_robot.gravity(setup.exp3_q)

    # (ii) the unknown payload on Exp. 1's trajectory
    _progress(progress, f"adaptation: Exp. 1's trajectory with an unknown {PAYLOAD.mass:g} kg payload, {S} seeds")
    H1, traj, P = setup.H_tracking, setup.trajectory, setup.period
    plant = dataclasses.replace(setup.plant(), payload=PAYLOAD)
    b = adaptive.body_names(robot).index(PAYLOAD_BODY)
    pi_true = plant.plant_robot(robot).inertial_parameters()[10 * b:10 * b + 10]
    windows = tuple((p * P, (p + 1) * P) for p in range(int(round(traj.duration / P))))
    W = len(windows)
    rq, rqd, fin = np.zeros((3, S, W)), np.zeros((3, S, W)), np.zeros((3, S), bool)
    m_hat, pay_np = np.zeros((2, S, W)), np.zeros((2, S))
    pay_runs = []
    for j, seed in enumerate(seeds):
        ctrls = [_gtc(robot, PAYLOAD_K, Om, H1)] + [_controller(setup, law, PAYLOAD_K, H1, GAINS_PAYLOAD, start,
                                                                bodies=[PAYLOAD_BODY]) for law in LAWS]
        rs = [run(c, traj, traj.duration, plant, seed, f"adaptation payload {label}") for c, label in zip(ctrls, ("GTC",) + LAWS)]
        for i, r in enumerate(rs):
            fin[i, j] = r.success
            rq[i, j] = _window_rms(r.t, np.linalg.norm(r.q_err, axis=1), windows)
            rqd[i, j] = _window_rms(r.t, np.linalg.norm(r.qd_err, axis=1), windows)
        for i, r in enumerate(rs[1:]):
            m_hat[i, j] = _mean_over(r, r.pi_hat[:, 10 * b], windows)
            pay_np[i, j] = _nonphysical(r, N)
        if j == 0:
            pay_runs = rs

    # (iii) Exp. 1's K sweep with adaptation on, against Exp. 1's GTC
    ks = tuple(setup.k_values)
    _progress(progress, f"adaptation: Exp. 1's K sweep with adaptation, {len(ks)} K x {S} seeds x {len(LAWS)} laws")
    shape = (2, len(ks), S)
    sq, sqd, sfin = np.zeros(shape), np.zeros(shape), np.zeros(shape, bool)
    ppq, ppqd = [], []
    for li, law in enumerate(LAWS):
        rows_q, rows_qd = [], []
        for i, k in enumerate(ks):
            pq, pqd = [], []
            for j, seed in enumerate(seeds):
                r = run(_controller(setup, law, k, H1, GAINS_ALL, start), traj, traj.duration, setup.plant(), seed,
                        f"adaptation sweep {law} K = {k:g} H")
                sfin[li, i, j] = r.success
                sq[li, i, j], sqd[li, i, j] = r.metrics["rms_q_err"], r.metrics["rms_qd_err"]
                pq.append(per_period_rms(r.t, np.linalg.norm(r.q_err, axis=1), P))
                pqd.append(per_period_rms(r.t, np.linalg.norm(r.qd_err, axis=1), P))
            rows_q.append(pq)
            rows_qd.append(pqd)
        ppq.append(rows_q)
        ppqd.append(rows_qd)
    gq, gqd = (e1.rms_q, e1.rms_qd) if e1 is not None else _gtc_sweep(setup, run)
    elapsed = time.perf_counter() - started
    _progress(progress, f"adaptation: {elapsed:.1f} s")
    return Adaptation(
        tuple(seeds), sag_u, sag_a, sag_e, sag_np, tuple(sag_runs), float(np.linalg.norm(g_cad - g_id) / np.linalg.norm(g_id)),
        PAYLOAD, PAYLOAD_K, windows, rq, rqd, fin, float(pi_true[0]), float(start[10 * b]), m_hat,
        pi_true[1:4] / pi_true[0], pay_np, tuple(pay_runs), 10 * b,
        ks, sq, sqd, sfin, _cut(ppq), _cut(ppqd), np.asarray(gq), np.asarray(gqd), Om, P, elapsed)


def _window_rms(t, x, windows) -> np.ndarray:
    out = []
    for a, b in windows:
        w = (t >= a) & (t < b)
        out.append(float(np.sqrt(np.mean(np.square(x[w])))) if w.any() else np.nan)
    return np.array(out)


def _cut(rows) -> np.ndarray:
    """(laws, k, seeds, periods): runs that stopped early cut every row to the shortest."""
    n = min(len(p) for law in rows for k in law for p in k)
    return np.array([[[p[:n] for p in k] for k in law] for law in rows])


def _gtc_sweep(setup: Setup, run):
    """Exp. 1's GTC RMS errors, (len(k), seeds) each: the same runs as experiment1's."""
    robot, H = setup.controller_robot, setup.H_tracking
    rq, rqd = np.zeros((len(setup.k_values), len(setup.seeds))), np.zeros((len(setup.k_values), len(setup.seeds)))
    for i, k in enumerate(setup.k_values):
        for j, seed in enumerate(setup.seeds):
            r = run(_gtc(robot, k, setup.Omega, H), setup.trajectory, setup.trajectory.duration, setup.plant(), seed,
                    f"adaptation GTC K = {k:g} H")
            rq[i, j], rqd[i, j] = r.metrics["rms_q_err"], r.metrics["rms_qd_err"]
    return rq, rqd


# verdicts ----------------------------------------------------------------------------------------

_SEC5 = ("the paper (Sec. 5) leaves adaptation out \"for clarity\" and names it as the extension that \"increases "
         "the robustness w.r.t. parameter uncertainties\"; no experiment of the paper")


def verdicts(a: Adaptation) -> list[Verdict]:
    """Each claim of the section, decided by gtc.paper.rules."""
    out = []
    laws = LABELS[1:]
    np_text = ", ".join(f"{l}: {_interval(f, 100, '.0f')} %" for l, f in zip(laws, a.sag_nonphysical))
    out.append(Verdict(
        "adapt.sag", "Adaptation (i)", "adaptation removes the zero-stiffness sag that the gravity-model error causes",
        f"K = -H Omega on the CAD plant (gravity {100 * a.gravity_mismatch:.1f} % off the model at the pose): ||q_err|| at "
        f"the end {_interval(a.sag_unadapted, 1, '.3f')} rad without adaptation, "
        + ", ".join(f"{l} {_interval(s, 1e3, '.1f')} mrad" for l, s in zip(laws, a.sag_adaptive))
        + f"; with no mismatch (the model as plant) {_interval(a.sag_exact, 1e3, '.1f')} mrad; ticks with a non-physical "
        f"estimate: {np_text}",
        rules.sag_removed(a.sag_adaptive, a.sag_unadapted, a.sag_exact),
        "removed = every law's sag nearer the no-mismatch hold than the unadapted sag, seed by seed (halfway between the "
        "two measured hypotheses 'adaptation does nothing' and 'adaptation removes the model error')", _SEC5,
        paper_claim=False))

    last = [f"{a.windows[-1][0]:g}-{a.windows[-1][1]:g} s"]
    heads = ", ".join(f"{w0:g}-{w1:g}" for w0, w1 in a.windows)
    for key, name, unit, x in (("position", "||q_err||", "mrad", a.payload_rms_q), ("velocity", "||qd_err||", "mrad/s", a.payload_rms_qd)):
        text = "; ".join(f"{l}: " + ", ".join(_interval(x[i, :, w], 1e3, ".1f") for w in range(x.shape[2]))
                         for i, l in enumerate(LABELS))
        out.append(Verdict(
            f"adapt.payload_{key}", "Adaptation (ii)",
            f"with an unknown {a.payload.mass:g} kg payload at the flange, adaptation lowers the {key} error "
            f"(K = {a.payload_k:g} H, the payload link adapts)",
            f"RMS {name} [{unit}] per trajectory period ({heads} s): {text}; finished "
            + ", ".join(f"{int(f.sum())}/{f.size}" for f in a.payload_finished),
            rules.below_every_seed(x[1:, :, -1], x[0, :, -1]),
            f"lower = over the last period ({last[0]}, after learning) every seed of each law below every seed of the GTC "
            "(seed intervals disjoint)", _SEC5, paper_claim=False))
    m_end = a.mass_estimate[:, :, -1]
    out.append(Verdict(
        "adapt.payload_mass", "Adaptation (ii)", f"the payload link's mass estimate learns the unknown {a.payload.mass:g} kg",
        f"plant's link (with payload) {a.mass_true:.3f} kg, start {a.mass_initial:.3f} kg; mean estimate over the last "
        f"period: " + ", ".join(f"{l} {_interval(m, 1, '.3f')} kg (error {_interval(m - a.mass_true, 1, '+.3f')})"
                                  for l, m in zip(laws, m_end))
        + "; ticks with a non-physical estimate: " + ", ".join(f"{l}: {_interval(f, 100, '.0f')} %" for l, f in zip(laws, a.payload_nonphysical)),
        rules.estimate_nearer_truth(m_end, a.mass_initial, a.mass_true),
        "learnt = every law's estimate, every seed, at most half as far from the plant's mass as the start was (halfway "
        "between 'not learnt' and 'learnt')",
        "adaptive control drives s to zero, not the estimate to the truth: without persistent excitation of the payload "
        "link's columns the estimate may settle elsewhere (and it also absorbs the other links' mismatch)", paper_claim=False))

    k = np.asarray(a.k_values, float)
    pos = k >= 0
    zero = ", ".join(f"{l}: {int(a.sweep_finished[i, k <= -a.Omega].sum())}/{a.sweep_finished[i, k <= -a.Omega].size}"
                     for i, l in enumerate(laws))
    out.append(Verdict(
        "adapt.sweep_stable", "Adaptation (iii)", "the adaptive GTC is stable for every K > -H Omega over Exp. 1's sweep",
        ", ".join(f"{l}: {int(a.sweep_finished[i][k > -a.Omega].sum())}/{a.sweep_finished[i][k > -a.Omega].size} finished"
                  for i, l in enumerate(laws)) + f"; at K = -H Omega (no certificate) finished {zero}",
        rules.every_law_certified_stable(k, a.sweep_finished, a.sweep_per_period_q, a.sweep_per_period_qd, a.Omega),
        "finished, and neither error drifts (per-period RMS rising in every period for every seed, as exp1.stable)",
        "at K = -H Omega the adapted loop has no restoring stiffness either", paper_claim=False))

    def per_k(ks, x, scale, fmt):  # x (GTC + laws, len(ks), seeds)
        return "; ".join(f"{l}: " + ", ".join(f"{kk:g}: {_interval(v, scale, fmt)}" for kk, v in zip(ks, xi))
                         for l, xi in zip(LABELS, x))

    q_all = np.concatenate([a.gtc_rms_q[None], a.sweep_rms_q])
    qd_all = np.concatenate([a.gtc_rms_qd[None], a.sweep_rms_qd])
    out.append(Verdict(
        "adapt.sweep_position_falls", "Adaptation (iii)", "with adaptation \"the position error decreases with higher "
        "values of K\" (as exp1.position_falls)",
        "RMS ||q_err|| [mrad] for k = " + per_k(k, q_all, 1e3, ".2f"),
        rules.every_law_falls(k, a.sweep_rms_q), "for each law, each larger k gives a smaller error for every seed",
        paper_claim=False))
    out.append(Verdict(
        "adapt.sweep_velocity_unchanged", "Adaptation (iii)", "with adaptation \"the velocity error remains unchanged\" "
        "as K rises (K >= 0, as exp1.velocity_unchanged)",
        "RMS ||qd_err|| [mrad/s] for k >= 0 = " + per_k(k[pos], qd_all[:, pos], 1e3, ".1f"),
        rules.every_law_unchanged_next_to(a.sweep_rms_qd[:, pos], a.sweep_rms_q[:, pos]),
        f"for each law the equivalence test of exp1.velocity_unchanged (the velocity error's change over k >= 0 at most "
        f"{rules.EQUIVALENCE_SHARE:g} of the position error's, log scale; seeds either side of the margin: inconclusive); "
        "every law unchanged: holds, any law changed: does not hold", paper_claim=False,
        inconclusive=rules.every_law_unchanged_next_to(a.sweep_rms_qd[:, pos], a.sweep_rms_q[:, pos]) is None))
    for key, name, x, g in (("position", "||q_err||", a.sweep_rms_q, a.gtc_rms_q), ("velocity", "||qd_err||", a.sweep_rms_qd, a.gtc_rms_qd)):
        cert = k > -a.Omega
        ratio = np.mean(x[:, cert], axis=2) / np.mean(g[cert], axis=1)
        out.append(Verdict(
            f"adapt.sweep_{key}_lower", "Adaptation (iii)", f"adaptation lowers the {key} error at every K > -H Omega of "
            "Exp. 1's sweep",
            f"RMS {name}, adaptive / GTC (mean over seeds) for k = " + "; ".join(
                f"{l}: " + ", ".join(f"{kk:g}: {r:.2f}" for kk, r in zip(k[cert], rr)) for l, rr in zip(laws, ratio)),
            rules.lower_at_every_certified_k(k, x, g, a.Omega),
            "at every k > -Omega every seed of each law below every seed of the GTC (seed intervals disjoint)",
            paper_claim=False))
    return out


# figures and the report's section ---------------------------------------------------------------------


def fig_pi_hat(a: Adaptation, out: Path) -> list[str]:
    plt = _plt()
    o = a.payload_offset
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for i, (label, r) in enumerate(zip(LABELS[1:], a.payload_results[1:])):
        m = r.pi_hat[:, o]
        ax[0, 0].plot(r.t, m, color=f"C{i + 1}", label=label)
        for c, a_ in zip(range(3), (ax[0, 1], ax[1, 0], ax[1, 1])):
            a_.plot(r.t, 1e3 * r.pi_hat[:, o + 1 + c] / m, color=f"C{i + 1}", label=label)
    ax[0, 0].axhline(a.mass_true, color="k", ls="--", lw=1, label="plant (link + payload)")
    ax[0, 0].axhline(a.mass_initial, color="0.5", ls=":", lw=1, label="start (the model)")
    ax[0, 0].set(title=f"{PAYLOAD_BODY}: mass estimate", ylabel="m [kg]")
    for c, a_ in zip("xyz", (ax[0, 1], ax[1, 0], ax[1, 1])):
        a_.axhline(1e3 * a.com_true["xyz".index(c)], color="k", ls="--", lw=1, label="plant")
        a_.set(title=f"{PAYLOAD_BODY}: centre of mass, {c} (m c / m)", ylabel=f"c_{c} [mm]")
    for a_ in ax.flat:
        a_.grid(alpha=0.3)
        a_.legend(fontsize="small")
    for a_ in ax[1]:
        a_.set(xlabel="t [s]")
    fig.suptitle(f"pi_hat of the payload link, unknown {a.payload.mass:g} kg payload, Exp. 1's trajectory, K = {a.payload_k:g} H")
    _save(fig, out / "adaptation_pi_hat.png")
    return ["adaptation_pi_hat.png"]


def fig_errors(a: Adaptation, out: Path) -> list[str]:
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    for i, (label, r) in enumerate(zip(LABELS + ("GTC, no mismatch",), a.sag_results)):
        ax[0].semilogy(r.t, np.linalg.norm(r.q_err, axis=1), color=f"C{i}", label=label)
    ax[0].set(title="(i) zero-stiffness hold, CAD plant", xlabel="t [s]", ylabel="||q_err|| [rad]")
    ax[0].set_ylim(bottom=1e-5)
    for i, (label, r) in enumerate(zip(LABELS, a.payload_results)):
        ax[1].semilogy(r.t, np.linalg.norm(r.q_err, axis=1), color=f"C{i}", lw=0.8, label=label)
    ax[1].set(title=f"(ii) unknown {a.payload.mass:g} kg payload", xlabel="t [s]", ylabel="||q_err|| [rad]")
    ax[1].set_ylim(bottom=1e-3)
    x = np.arange(len(a.k_values))
    q_all = np.concatenate([a.gtc_rms_q[None], a.sweep_rms_q])
    for i, label in enumerate(LABELS):
        ax[2].bar(x + (i - 1) * 0.27, 1e3 * q_all[i].mean(axis=1), 0.27, color=f"C{i}", label=label)
    ax[2].set_xticks(x, [f"{k:g} H" for k in a.k_values])
    ax[2].set(title="(iii) Exp. 1's K sweep: RMS ||q_err||", xlabel="K", ylabel="[mrad]", yscale="log")
    for a_ in ax:
        a_.grid(alpha=0.3)
        a_.legend(fontsize="small")
    _save(fig, out / "adaptation_errors.png")
    return ["adaptation_errors.png"]


def section(a: Adaptation, out: Path):
    """(title, figures, table html, runs to save) for gtc.paper.report."""
    k = np.asarray(a.k_values, float)
    rows = [(f"{kk:g} H", _rng(a.gtc_rms_q[i], 1e3), *(_rng(a.sweep_rms_q[l, i], 1e3) for l in range(2)),
             _rng(a.gtc_rms_qd[i], 1e3, ".1f"), *(_rng(a.sweep_rms_qd[l, i], 1e3, ".1f") for l in range(2)),
             " ".join(f"{int(a.sweep_finished[l, i].sum())}/{a.sweep_finished.shape[2]}" for l in range(2)))
            for i, kk in enumerate(k)]
    table = (f"<p>Run time of this section: {a.elapsed:.1f} s. Gains: every body {GAINS_ALL}, the payload link "
             f"{GAINS_PAYLOAD}; the estimate starts at the identified model's nearest physically consistent parameters "
             f"(gtc.control.adaptive.nearest_physical, {START_MIN_EIGENVALUE:g} kg m^2).</p>"
             + _table_html(rows, ["K", "RMS ||q_err|| GTC [mrad]", "gradient", "natural", "RMS ||qd_err|| GTC [mrad/s]",
                                  "gradient", "natural", "finished (gradient, natural)"]))
    figs = fig_pi_hat(a, out) + fig_errors(a, out)
    return "Adaptation: the adaptive GTC (Sec. 5, refs. [5, 6])", figs, table, a.sag_results + a.payload_results
