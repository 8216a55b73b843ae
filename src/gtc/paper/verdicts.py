"""The verdicts of `gtc reproduce`: each claim of the paper, the numbers the
simulation measured, the rule that decides it, and where the rule's threshold
comes from.

The decisions themselves are the predicates of gtc.paper.rules (tested with
planted data either side of every threshold in tests/test_verdicts.py and
attacked by `make mutation`); this module names the claims in the paper's words
and writes the numbers. Three kinds of threshold are used, and each rule says
which:

- the seeds: each realistic run is repeated with several seeds, each drawing
  its own plant (armature, friction, the size of the CAD mismatch, on the
  elastic plant K_J and B_theta, from their documented ranges) and its own
  noise; "A is smaller than B" means A is below B for every seed, seed by seed
  (the claim must hold on every drawn plant); a drift is a rise in every
  period for every seed;
- margins declared before measuring (gtc.paper.rules: "unchanged" is an
  equivalence test against a tenth of the accompanying change, Exp. 2's fit
  is within 10 % of the prediction); seeds either side of a margin make the
  verdict "inconclusive";
- a bound the paper's own equations give (friction holding a static
  deflection, the Coriolis share of the effective P-gain of Table 1, the slow
  pole of (13)-(14), a linear drift at zero stiffness);
- the measurement itself (the undisturbed twin run's error over the same
  window, the observer's output before any push).

A verdict that is not a claim of the paper (task space, the observer's
accuracy, sensitivities) says so in `paper_claim`; one that holds by construction
(plant = the controller's model) is marked `identity`, an implementation check;
a finding has holds=None.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Optional, Sequence

import numpy as np

from . import rules


@dataclass(frozen=True)
class Verdict:
    key: str  # stable identifier, e.g. "exp1.velocity_unchanged" (columns of several plants join on it)
    experiment: str
    claim: str  # the paper's claim, in its words where it has them
    measured: str  # the numbers the simulation gives
    holds: Optional[bool]  # None: a finding, not a claim
    rule: str  # the decision rule and where its threshold comes from
    note: str = ""
    paper_claim: bool = True  # False: checked here, but not a claim of the paper
    # True: holds by construction (plant = the controller's model): an implementation check, not evidence
    identity: bool = False
    # True (with holds=None): judged, but the seeds straddle the rule's declared margin
    inconclusive: bool = False

    @property
    def status(self) -> str:
        if self.holds is None:
            return "inconclusive" if self.inconclusive else "finding"
        return "holds" if self.holds else "does not hold"

    @property
    def kind(self) -> str:
        """"claim" (the paper's), "check" (judged here, not the paper's), "identity" (an
        implementation check that holds by construction) or "finding" (reported, not judged)."""
        if self.holds is None and not self.inconclusive:
            return "finding"
        return "identity" if self.identity else ("claim" if self.paper_claim else "check")

    def to_dict(self) -> dict:
        return asdict(self) | {"status": self.status, "kind": self.kind}


def judged(key, experiment, claim, measured, decision, rule, note="", **kw) -> "Verdict":
    """A verdict from a three-valued rule (True, False, or None: inconclusive)."""
    return Verdict(key, experiment, claim, measured, decision, rule, note, inconclusive=decision is None, **kw)


# the spread helpers, re-exported for readers of this module
above, grows_every_period, drifts, false_alarm_rate = (
    rules.above, rules.grows_every_period, rules.drifts, rules.false_alarm_rate)


def _interval(x, scale=1.0, fmt=".1f") -> str:
    lo, hi = scale * float(np.min(x)), scale * float(np.max(x))
    return f"{lo:{fmt}}" if f"{lo:{fmt}}" == f"{hi:{fmt}}" else f"{lo:{fmt}}-{hi:{fmt}}"


# experiment 1 -----------------------------------------------------------------------


def exp1_position_falls(k, rms_q) -> Verdict:
    """rms_q: (len(k), seeds) RMS ||q_err|| [rad]."""
    k = np.asarray(k, float)
    order = np.argsort(k)
    rq = np.asarray(rms_q, float)[order]
    holds = rules.falls(k, rms_q)
    return Verdict(
        "exp1.position_falls", "Exp. 1", "\"the position error decreases with higher values of K\"",
        "RMS ||q_err|| [mrad] for k = " + ", ".join(f"{kk:g}: {_interval(r, 1e3, '.2f')}" for kk, r in zip(k[order], rq)),
        holds, "each larger k gives a smaller error for every seed, seed by seed (each seed a drawn plant: the claim must hold "
        "on every one)")


def exp1_velocity_unchanged(k, rms_q, rms_qd_measured, rms_qd, rms_qd_noise_free, rms_qd_noise_part) -> list[Verdict]:
    """K >= 0 only; all (len(k), seeds): RMS ||q_err|| [rad], RMS ||qd_err|| with the controller's
    measured velocity and with the true one [rad/s], the noise-free twin runs' true velocity error,
    and the RMS of the difference between a noisy run and its noise-free twin (the noise-driven part).
    An equivalence test with its margin declared before measuring (rules.EQUIVALENCE_SHARE): the
    velocity error is unchanged if it changes over K by at most that share of the position error's
    change, on a log scale; judged on the measured velocity (what the paper had: the robot's own
    velocity signal) and on the true one (simulation only)."""
    k = np.asarray(k, float)
    rq, free, part = (np.asarray(x, float) for x in (rms_q, rms_qd_noise_free, rms_qd_noise_part))
    q_forced = rules.log_change(rq)[0]
    margin = rules.EQUIVALENCE_SHARE * q_forced
    rule = (f"an equivalence test, margin declared before measuring: unchanged = the velocity error's largest change "
            f"over K >= 0 that the seeds allow is at most {rules.EQUIVALENCE_SHARE:g} of the position error's change "
            "that every seed shows (log scale); changed = even its smallest change exceeds that; between: inconclusive")
    note = ("the velocity error has two parts: a deterministic one driven by the model mismatch, which falls as K rises, "
            "and a part driven by the measurement noise, which the stiffer feedback amplifies and which rises with K; "
            "noise-free: " + ", ".join(f"k = {kk:g}: {_interval(v, 1e3, '.2f')}" for kk, v in zip(k, free))
            + " mrad/s; noise-driven part: " + ", ".join(_interval(v, 1e3) for v in part) + " mrad/s")
    out = []
    for key, values, which, paper in (("exp1.velocity_unchanged", rms_qd_measured, "the measured velocity (the paper's signal)", True),
                                      ("exp1.velocity_unchanged.true", rms_qd, "the true velocity (simulation only)", True)):
        v = np.asarray(values, float)
        forced, allowed = rules.log_change(v)
        mean = v.mean(axis=1)
        out.append(judged(
            key, "Exp. 1", f"\"the velocity error remains unchanged\" as K rises (K >= 0), {which}",
            "RMS ||qd_err|| [mrad/s]: " + ", ".join(f"k = {kk:g}: {_interval(r, 1e3)}" for kk, r in zip(k, v))
            + f" ({'rises' if mean[-1] > mean[0] else 'falls'} {mean[-1] / mean[0]:.2f}x); its change over K: "
            f"x{math.exp(forced):.3f}-x{math.exp(allowed):.3f} against a margin of x{math.exp(margin):.3f} "
            f"({rules.EQUIVALENCE_SHARE:g} of the position error's change x{math.exp(q_forced):.2f})",
            rules.unchanged_next_to(v, rq), rule, note, paper_claim=paper))
    return out


def exp1_negative_k(k, rms_q, rms_qd, Omega: float) -> list[Verdict]:
    """The paper's 'additional parameterization': -Omega < k < 0 against SLC (k = 0).
    rms_q, rms_qd: (len(k), seeds). k = -Omega (zero stiffness) is judged by exp1_zero_stiffness."""
    k = np.asarray(k, float)
    i0 = int(np.flatnonzero(k == 0)[0])
    neg = rules.negative_k(k, Omega)
    rule_pos = "every negative k above SLC for every seed, seed by seed (each seed a drawn plant)"
    rule_vel = "every negative k below SLC for every seed, seed by seed (each seed a drawn plant)"
    larger = rules.negative_k_larger(k, rms_q, Omega)
    smaller = rules.negative_k_smaller(k, rms_qd, Omega)
    return [
        Verdict("exp1.negative_k_position", "Exp. 1",
                "negative K (-H Omega < K < 0): \"the position error is significantly higher\" than with SLC (K = 0)",
                "RMS ||q_err|| [mrad]: " + ", ".join(f"k = {k[j]:g}: {_interval(rms_q[j], 1e3, '.2f')}" for j in neg)
                + f" vs SLC {_interval(rms_q[i0], 1e3, '.2f')}", larger, rule_pos),
        Verdict("exp1.negative_k_velocity", "Exp. 1", "negative K: \"in contrast, the velocity error is lower\" than with SLC",
                "RMS ||qd_err|| [mrad/s]: " + ", ".join(f"k = {k[j]:g}: {_interval(rms_qd[j], 1e3)}" for j in neg)
                + f" vs SLC {_interval(rms_qd[i0], 1e3)}", smaller, rule_vel),
    ]


def exp1_stability(k, finished, per_period_q, per_period_qd, Omega: float, period: float) -> list[Verdict]:
    """finished: (len(k), seeds) bool; per_period_q/qd: (len(k), seeds, periods) RMS per
    trajectory period, the first period (the transient from rest) left out."""
    k = np.asarray(k, float)
    finished = np.asarray(finished, bool)
    seeds, periods = np.shape(per_period_q)[1:]
    drift_q = [drifts(p) for p in per_period_q]
    drift_qd = [drifts(p) for p in per_period_qd]
    cert = np.flatnonzero(k > -Omega)
    return [Verdict(
        "exp1.stable", "Exp. 1", "stable for every K > -H Omega (gamma > -1, eq. 26)",
        f"{int(finished[cert].sum())} of {finished[cert].size} runs finished; position error drifts in "
        f"{sum(drift_q[j] for j in cert)}, velocity error in {sum(drift_qd[j] for j in cert)} of {cert.size} parameterizations",
        rules.certified_stable(k, finished, per_period_q, per_period_qd, Omega), drift_rule(seeds, periods, period))]


def drift_rule(seeds: int, periods: int, period: float, unit: str = "periods") -> str:
    return (f"drifts = the RMS per {unit[:-1]} ({period:g} s) rises from every {unit[:-1]} to the next for every seed "
            f"({periods} {unit}, {seeds} seeds: false-alarm rate {false_alarm_rate(seeds, periods):.1e} for a bounded "
            "signal) and the growth does not slow down (last increase >= half the first)")


def _growth(p) -> float:
    """The mean per-period growth factor of a (seeds, periods) array."""
    m = np.mean(p, axis=0)
    return float((m[-1] / m[0]) ** (1 / max(len(m) - 1, 1)))


def zero_stiffness(experiment: str, finished_exact, q_exact, qd_exact, finished_cad, q_cad, qd_cad, period: float,
                   unit: str = "periods", scales=None, drifting=None, mismatch: float = math.nan,
                   extra: str = "") -> list[Verdict]:
    """One reading of K = -H Omega (zero stiffness, gamma = -1: V* of (23) decreases only
    semidefinitely) for an experiment that runs it: the same boundedness rule (rules.bounded) on
    the plant equal to the controller's model (finished (seeds,), per-period RMS ||q_err|| and
    ||qd_err|| (seeds, periods)) and on the plant with the CAD gravity error. Without a persistent
    torque the claim holds if position and velocity stay bounded; with the CAD gravity error only the
    position is judged: a drift's velocity follows from the drift itself (H^-1 tau_d), so judging it
    would count the drift twice. scales, drifting: the gravity-error sweep (the plant's gravity
    between the model's, 0, and the CAD set's, 1) and whether each scale's position drifts;
    mismatch: ||g_cad - g_model|| / ||g_model|| at the start."""
    seeds, periods = np.shape(q_exact)
    rule = drift_rule(seeds, periods, period, unit)
    claim = "\"choosing K negative up to K = -H Omega yields a stable behavior\": the error at K = -H Omega stays bounded"
    per = lambda p, unit_: ", ".join(f"{1e3 * v:.0f}" for v in np.mean(p, axis=0)) + f" ({unit_}, x{_growth(p):.2f} per {unit[:-1]})"
    exact_ok = rules.bounded(finished_exact, q_exact) and rules.bounded(finished_exact, qd_exact)
    out = [
        Verdict(f"{experiment.lower().replace('. ', '')}.zero_stiffness.exact_model", experiment, claim + " (plant = the controller's model)",
                f"RMS ||q_err|| per {unit[:-1]} (mean over seeds): {per(q_exact, 'mrad')}; ||qd_err||: {per(qd_exact, 'mrad/s')}; "
                f"{int(np.sum(finished_exact))} of {np.size(finished_exact)} runs finished",
                exact_ok, rule + "; position and velocity judged",
                "friction, armature and noise kept; no persistent torque the model lacks"),
        Verdict(f"{experiment.lower().replace('. ', '')}.zero_stiffness.cad_gravity", experiment,
                claim + " (the plant's gravity from the CAD set)",
                f"RMS ||q_err|| per {unit[:-1]} (mean over seeds): {per(q_cad, 'mrad')}; ||qd_err|| (reported, not judged): {per(qd_cad, 'mrad/s')}; "
                f"{int(np.sum(finished_cad))} of {np.size(finished_cad)} runs finished{extra}",
                rules.bounded(finished_cad, q_cad), rule + "; the position judged (the velocity of a drift follows from it)",
                "at gamma = -1 nothing restores the position: the gravity-model error"
                + (f" ({100 * mismatch:.1f} % at the start)" if math.isfinite(mismatch) else "")
                + " is an unresisted torque that integrates into a drift"),
    ]
    if scales is not None:
        below, first = rules.drift_onset(scales, drifting)
        out.append(Verdict(
            f"{experiment.lower().replace('. ', '')}.zero_stiffness.gravity_sweep", f"{experiment} (finding)",
            "where the drift at zero stiffness begins: the plant's gravity error swept from none to the CAD set's",
            ", ".join(f"scale {sc:g}: {'drifts' if d else 'bounded'}" for sc, d in zip(scales, drifting))
            + ("; no scale drifts" if first is None else f"; the drift begins between {below:g} and {first:g} of the CAD "
               "gravity error" if below is not None else f"; already the smallest scale {first:g} drifts"),
            None, "reported, not judged: the same drift rule at every scale", paper_claim=False))
    return out


def exp1_delay(rms_qd: float, saturated_ticks: int, radius: float, delay_ticks: int, plant: str = "rigid") -> Verdict:
    if plant == "rigid":
        model = "the zero-order-hold loop M_ii x'' = u per joint (the rigid plant's form)"
        note = ("the real LWR closes a joint torque loop at 3 kHz behind elastic joints, which a rigid 1 kHz plant lacks; "
                "how much of the difference is inertia and how much elasticity: stability.inertia_or_elasticity")
    else:
        model = "the lifted multirate loop (elastic joints, the 3 kHz torque loop, the velocity filter)"
        note = "the elastic plant runs every experiment with this delay; this run repeats Exp. 1's K = 0"
    return Verdict(
        "exp1.delay", "Exp. 1 (sensitivity)", f"the paper's gains at 1 kHz with {delay_ticks} tick of measurement delay",
        f"K = 0 with {delay_ticks} tick delay on the {plant} plant: RMS ||qd_err|| {rms_qd:.2f} rad/s, {saturated_ticks} "
        f"saturated ticks; predicted spectral radius of {model} on the worst joint {radius:.3f} (>= 1: unstable)",
        None, "reported, not judged (tuning.sampled_data_margin predicts it)", note, paper_claim=False)


# experiment 2 -----------------------------------------------------------------------


def exp2_deflection_paper_way(labels, predicted, measured, offset) -> Verdict:
    """The paper's Fig. 3d: the measured joint-2 error during the torques against K_eff^-1
    tau_ext. predicted: (controllers,) [rad]; measured: (controllers, seeds) the mean measured
    joint-2 error (q_des - q_meas, the controller's own position signal) over the read window
    (rules.read_window); offset: (controllers, seeds) the undisturbed twin run's mean measured
    joint-2 error over the same window, what the trajectory alone gives there (the paper's
    measurement contains it; only a simulation can subtract it)."""
    predicted, measured, offset = (np.asarray(x, float) for x in (predicted, measured, offset))
    decision = rules.fits_offset(measured, predicted, offset)
    return judged(
        "exp2.deflection", "Exp. 2", "\"the measured joint deflections fit the stiffness parameterization\" "
        "(joint 2 during motion vs K_eff^-1 tau_ext, Fig. 3d)",
        "; ".join(f"{l}: measured {_interval(m, 1e3, '.2f')} vs predicted {1e3 * p:.2f} mrad (as the paper read it: ratio "
                  f"{_interval(m / p, 1, '.3f')}); the trajectory's own error there {_interval(o, 1e3, '.2f')} mrad; measured "
                  f"minus it: ratio {_interval((m - o) / p, 1, '.4f')}"
                  for l, p, m, o in zip(labels, predicted, measured, offset)),
        decision, f"fits = |measured - the undisturbed twin's error over the same window - K_eff^-1 tau| <= "
        f"{rules.FIT_MARGIN:g} |K_eff^-1 tau| (margin declared before measuring) for every seed; for none: does not fit; "
        "seeds either side: inconclusive",
        "the paper's measurement holds the trajectory's own tracking error at that phase, which the twin run removes")


def exp2_superposition(labels, ratio, coriolis_share) -> Verdict:
    """The deflection as the difference to an undisturbed twin run with the same noise
    (possible only in simulation). ratio: (controllers, seeds) deflection / K_eff^-1 tau;
    coriolis_share: (controllers,) max over the window of |(C(q, qd) Omega)_22| / K_eff_22."""
    ratio, share = np.asarray(ratio, float), np.asarray(coriolis_share, float)
    holds = rules.ratio_within(ratio, share)
    return Verdict(
        "exp2.superposition", "Exp. 2", "the deflection caused by the torques alone equals K_eff^-1 tau_ext",
        ", ".join(f"{l}: ratio {_interval(r, 1, '.4f')} (Coriolis share of the effective P-gain {100 * s:.2f} %)"
                  for l, r, s in zip(labels, ratio, share)),
        holds, "|ratio - 1| no larger than the Coriolis share of the effective P-gain (Table 1: -C Omega - H Omega - K), "
        "the deviation the paper names", "disturbed minus undisturbed twin run: a simulation-only measurement", paper_claim=False)


# experiment 3 -----------------------------------------------------------------------


def exp3_stable(k, finished, drift_after_release) -> Verdict:
    """finished, drift_after_release: (len(k), seeds) bool."""
    k = np.asarray(k, float)
    finished, drift = np.asarray(finished, bool), np.asarray(drift_after_release, bool)
    return Verdict(
        "exp3.stable", "Exp. 3", "\"the GTC is stable with all chosen gains\" (K = -H Omega, 0, 100 H) under a push",
        ", ".join(f"k = {kk:g}: {int(f.sum())}/{f.size} finished, {int(d.sum())} drifting" for kk, f, d in zip(k, finished, drift)),
        rules.stable_after_push(finished, drift),
        f"finished, and after the release the error does not grow by more than {rules.NOISE_SIGMAS:g} noise standard "
        "deviations (of the error before the push) from one half-second to the last (rules.grows_after_release)")


def exp3_remaining(k, remaining, peak, Omega: float) -> Verdict:
    """remaining: (len(k), seeds) mean ||q_err|| over the last 0.5 s after the release [rad];
    peak: (len(k), seeds) max ||q_err|| during the push."""
    k = np.asarray(k, float)
    frac = np.asarray(remaining, float) / np.asarray(peak, float)
    holds = rules.remains(k, remaining, peak, Omega)
    return Verdict(
        "exp3.remaining", "Exp. 3", "zero stiffness: \"application of external torques leads to remaining deviations\"; "
        "with K_eff > 0 the error returns",
        ", ".join(f"k = {kk:g}: remaining {_interval(f, 100, '.1f')} % of the peak" for kk, f in zip(k, frac)),
        holds, "remains = at least half the peak deviation is left at the end (halfway between no restoring force, 100 %, "
        "and a full return, 0 %), for every seed")


def exp3_smaller_faster(k, peak, settle) -> list[Verdict]:
    """peak: (len(k), seeds) max ||q_err|| during the push [rad]; settle: (len(k), seeds) time
    from the release to within 10 % of the peak deviation [s] (inf: never)."""
    k = np.asarray(k, float)
    i0, ih = int(np.flatnonzero(k == 0)[0]), int(np.argmax(k))
    return [
        Verdict("exp3.smaller", "Exp. 3", f"K = {k[ih]:g} H: \"the corresponding joint errors are smaller\" than with SLC",
                f"peak ||q_err|| {_interval(peak[ih], 1e3, '.2f')} vs SLC {_interval(peak[i0], 1e3, '.2f')} mrad",
                rules.stiffest_below_slc(k, peak), "K = 100 H below SLC for every seed, seed by seed (each seed a drawn plant)"),
        Verdict("exp3.faster", "Exp. 3", f"K = {k[ih]:g} H: the errors \"converge faster for the higher stiffness\"",
                f"time from the release to {100 * rules.SETTLED:g} % of the peak: {_interval(settle[ih], 1, '.3f')} vs SLC {_interval(settle[i0], 1, '.3f')} s",
                rules.stiffest_below_slc(k, settle), "K = 100 H below SLC for every seed, seed by seed (each seed a drawn plant)"),
    ]


def exp3_stiffness(label: str, k, deflection, predicted, band, identity: bool, tau=None, K_eff=None) -> Verdict:
    """The perceived stiffness K_eff = K + H Omega (K_eff > 0 only). deflection, predicted,
    band: (len(k), seeds, nv) [rad]: the static deflection at the end of the push (on the
    mismatched plant from the pose before the push), its prediction, and the band
    rules.stiffness_band allows around it (friction K_eff^-1 tau_f, noise, the residue of the
    slowest friction-damped mode). On plant = model (identity) the prediction is K_eff^-1
    tau_ext, which the static equilibrium of (13)-(14) gives by construction: an implementation
    check. On the mismatched plant it is the exact static equilibrium with the plant's own
    gravity (experiments.static_equilibrium, K_eff q_err = g_model - g_plant + J^T F), which the
    deflection must meet within the same band and nothing else. tau: (len(k), seeds, nv) the
    external torque at the end of the push, K_eff: (len(k), nv); with them each pushed joint's
    perceived stiffness tau / deflection is reported against K_eff."""
    k = np.asarray(k, float)
    d, p, b = (np.asarray(x, float) for x in (deflection, predicted, band))
    rel = np.linalg.norm(d - p, axis=2) / np.linalg.norm(p, axis=2)
    if identity:
        plant, against = "plant = the controller's model", "K_eff^-1 tau"
        note = ("an implementation check: on the controller's own model the static equilibrium of (13)-(14) is "
                "K_eff q_err = tau_ext by construction, up to friction and noise")
    else:
        plant, against = "mismatched plant", "the exact static equilibrium"
        note = ("the plant's gravity differs from the controller's model: the deflection is measured from the pose before "
                "the push and judged against the exact static equilibrium with the plant's gravity")
    text = ", ".join(f"k = {kk:g}: |deflection - {against}| / |{against}| {_interval(r, 100, '.1f')} %" for kk, r in zip(k, rel))
    if tau is not None and K_eff is not None:
        t, K = np.asarray(tau, float), np.asarray(K_eff, float)
        parts = []
        for i, kk in enumerate(k):
            pushed = np.flatnonzero(np.abs(t[i]).max(axis=0) >= 0.1 * np.abs(t[i]).max())
            parts.append(f"k = {kk:g}: " + ", ".join(
                f"J{j + 1} {_interval(t[i, :, j] / d[i, :, j] / K[i, j], 1, '.3f')}" for j in pushed))
        text += "; perceived stiffness tau / deflection over K_eff on the pushed joints: " + "; ".join(parts)
    return Verdict(
        f"exp3.stiffness.{label}", "Exp. 3", f"\"the theoretically resulting perceived stiffness\" K_eff = K + H Omega ({plant})",
        text, rules.within_band(d, p, b),
        f"every joint within {against} +- (friction K_eff^-1 tau_f + {rules.NOISE_SIGMAS:g} noise std + the residue of the "
        "slowest friction-damped mode of the linearized loop, rules.stiffness_band), every seed",
        note, identity=identity)


def exp3_observer(k, error, unmodelled_error, allowed, friction, gain: float) -> Verdict:
    """All (len(k), seeds, nv) [Nm], means over the end of the push: error = |tau_hat -
    tau_ext|; unmodelled_error = |tau_hat - F(tau_ext - tau_f - B qdd)| with F the first-order
    filter of gain K_O the observer's theory predicts, applied to every torque its model lacks
    (the plant's friction tau_f and armature B); allowed = the same difference's largest
    mean before the push (the observer's noise); friction = |tau_f|."""
    k = np.asarray(k, float)
    err, un, allowed, fr = (np.asarray(x, float) for x in (error, unmodelled_error, allowed, friction))
    return Verdict(
        "exp3.observer", "Exp. 3", f"the momentum observer (gain {gain:g} 1/s) estimates the external torques",
        ", ".join(f"k = {kk:g}: |tau_hat - tau_ext| up to {_interval(np.max(e, axis=1), 1, '.3f')} Nm, friction of the arm "
                  f"up to {_interval(np.max(f, axis=1), 1, '.3f')} Nm" for kk, e, f in zip(k, err, fr))
        + f"; against its theory: largest excess over its noise {np.max(un - allowed):.2e} Nm",
        rules.at_most(un, allowed), "the estimate equals the first-order filter (gain K_O) of tau_ext minus every torque "
        "the model lacks (friction, armature), within the observer's own noise (its largest 0.2 s mean before the push, or "
        "3 standard deviations of a 0.2 s mean of its filtered noise), every joint and seed",
        "the paper gives only the gain; the observer reports every torque its model lacks, friction included, so its "
        "error against tau_ext is the friction of the still-moving arm", paper_claim=False)


# theory --------------------------------------------------------------------------------


def theory_decay(alpha: float, dts, rates, max_devs, plant: str = "rigid") -> Verdict:
    """Eq. (30) at two control periods dts (dt, dt/2): fitted decay rates of V [1/s] and the
    max relative deviation from V(0) exp(-2 alpha t). A zero-order hold perturbs the rate to
    first order in dt, so the Richardson extrapolation 2 r(dt/2) - r(dt) estimates the
    continuous-time rate, with the change r(dt/2) - r(dt) as its uncertainty. Eq. (30) assumes
    the plant equals the controller's model: on the rigid plant (an ideal copy of the model) the
    check holds by construction (an implementation check); on the elastic plant the premise
    fails (the torque loop lags behind the command: the link is not the rigid arm the model
    describes), so the rate is reported as a finding."""
    r1, r2 = rates
    extrapolated = 2 * r2 - r1
    measured = (f"fitted rate {r1:.4f} (dt = {dts[0]:g} s), {r2:.4f} (dt = {dts[1]:g} s), extrapolated to dt -> 0: "
                f"{extrapolated:.4f} vs 2 alpha = {2 * alpha:g} 1/s; max deviation from the exponential "
                f"{100 * max_devs[0]:.3f} %, {100 * max_devs[1]:.3f} %")
    claim = "H = alpha M, Omega = alpha I: V(t) = V(0) exp(-2 alpha t) (eq. 30)"
    if plant != "rigid":
        return Verdict(
            "theory.decay", "Theory (finding)", claim + " on the elastic plant, whose link lags the command",
            measured, None, "reported, not judged: eq. (30) needs the plant to equal the model, which the torque loop "
            "breaks (the controller's model has armature B_theta, the link's low-frequency inertia)",
            f"the rate is {100 * (1 - extrapolated / (2 * alpha)):.1f} % below 2 alpha: the shaped motor inertia and the "
            "spring delay the torque the law asks for", paper_claim=False)
    return Verdict(
        "theory.decay", "Theory", claim, measured,
        rules.richardson_rate(alpha, rates, max_devs), "the rate extrapolated to continuous time equals 2 alpha within the "
        "discretization effect |r(dt/2) - r(dt)|, and the deviation shrinks with dt",
        "an implementation check: the plant is the controller's model, where (30) holds by construction", identity=True)


def theory_gamma(gammas, deflection, predicted, tolerance, identity: bool = True) -> Verdict:
    """gamma > -1 under a constant torque: deflection, predicted, tolerance (len(gammas), nv)
    [rad]; tolerance = |K_eff^-1 tau| exp(-lambda_slow t) (the slow pole's residue at the end).
    identity: the plant is the controller's model (the rigid theory runs), where the static
    equilibrium K_eff q_err = tau holds by construction; on the elastic plant it is a prediction
    of the elastic physics (gtc.paper.elastic)."""
    d, p, tol = (np.asarray(x, float) for x in (deflection, predicted, tolerance))
    return Verdict(
        "theory.gamma", "Theory", "K = gamma H Omega is stable for gamma > -1 (eq. 26): under a constant torque the "
        "error settles at K_eff^-1 tau",
        ", ".join(f"gamma = {g:g}: max joint |deflection - K_eff^-1 tau| {np.max(np.abs(dd - pp)):.2e} rad "
                  f"(allowed {np.min(tt):.2e}, |K_eff^-1 tau| {np.linalg.norm(pp):.2e})" for g, dd, pp, tt in zip(gammas, d, p, tol)),
        rules.within_band(d, p, tol), "every joint within the residue of the slowest pole of (13)-(14) at the end of the run",
        "an implementation check: plant = the controller's model" if identity else
        "the elastic plant: the link's static deflection is K_eff^-1 tau (gtc.paper.elastic)", identity=identity)


def theory_gamma_boundary(gamma: float, growth: float, linear_growth: float) -> Verdict:
    """gamma = -1: growth = ||q_err(end)|| / ||q_err(middle)||; a bounded error gives 1, a
    linear drift from the torque's onset gives linear_growth."""
    threshold = 1.0 + rules.HALFWAY * (linear_growth - 1.0)
    return Verdict(
        "theory.gamma_boundary", "Theory", "at gamma = -1 there is no restoring stiffness: a constant torque moves the "
        "arm without bound",
        f"gamma = {gamma:g}: end / middle {growth:.3f} (bounded: 1, linear drift: {linear_growth:.3f})",
        rules.drifts_without_bound(growth, linear_growth), f"closer to a linear drift than to a bounded error (>= {threshold:.3f}, halfway)")


# the plants (rigid and elastic) ----------------------------------------------------------


def stability_paper_gains(plant: str, cases, radius, finished, delay_ticks: int) -> Verdict:
    """The paper ran its gains on the real LWR at 1 kHz. cases: labels of the gain sets (gamma > -1
    only: K = -H Omega is marginal by design); radius: (cases,) the sampled-data analysis's spectral
    radius on the worst joint (tuning.sampled_data_margin, the plant's own form) with delay_ticks;
    finished: (runs,) the simulated runs of those gains with that delay. On the elastic plant a
    verdict (rules.stable_sampled); on the rigid plant a finding (holds=None): its answer is about
    the armature it assumes (gtc.paper.experiments.ARMATURE, no public value), not about the paper
    (gtc.paper.stability: with armature B_theta the rigid plant is stable)."""
    radius, finished = np.asarray(radius, float), np.asarray(finished, bool)
    j = int(np.argmax(radius))
    rigid = plant == "rigid"
    measured = (f"{plant} plant: largest spectral radius {radius[j]:.5f} ({cases[j]}), smallest {radius.min():.5f}, over "
                f"{radius.size} gain sets; {int(finished.sum())} of {finished.size} simulated runs with the delay finished")
    rule = ("stable = every gain set's lifted sampled-data loop has spectral radius < 1 on every joint (worst case over "
            "sampled configurations) and every simulated run finished")
    if rigid:
        stable = rules.stable_sampled(radius, finished)
        return Verdict(
            "stability.paper_gains", "Stability (finding)", f"the paper's exact gains (Exps. 1 and 3) at 1 kHz with "
            f"{delay_ticks} tick of measurement delay on the rigid plant with an assumed armature",
            measured + f": {'stable' if stable else 'not stable'} with the invented armature (an assumption: no public "
            "value)", None, "reported, not judged: " + rule,
            "a finding about the assumed armature, not a verdict on the paper: the rigid plant has no torque loop, and its "
            "answer changes with the armature alone (stability.inertia_or_elasticity)", paper_claim=False)
    return Verdict(
        "stability.paper_gains", "Stability", f"the paper's exact gains (Exps. 1 and 3) are stable at 1 kHz with "
        f"{delay_ticks} tick of measurement delay (the paper ran them on the LWR)",
        measured, rules.stable_sampled(radius, finished), rule,
        "the elastic plant has the LWR's springs, rotor inertia and joint torque loop at 3 kHz "
        "(tuning.elastic_sampled_data_margin)", paper_claim=False)


def exp3_motor_side(k, deflection, predicted, band, series) -> Verdict:
    """The elastic plant only: the motor-side static deflection under the push, (len(k), seeds, nv)
    [rad]; predicted = (K_eff^-1 - K_J^-1) tau_ext + K_J^-1 (g(q_end) - g(q_before)) (the link
    position the controller sees is theta - tau_J / K_J, gtc.paper.elastic.static_deflections);
    series = (K_eff^-1 + K_J^-1) tau_ext, what a loop on the motor position alone would give."""
    k = np.asarray(k, float)
    d, p, b, sr = (np.asarray(x, float) for x in (deflection, predicted, band, series))
    rel = np.linalg.norm(d - p, axis=2) / np.linalg.norm(p, axis=2)
    rel_s = np.linalg.norm(d - sr, axis=2) / np.linalg.norm(sr, axis=2)
    return Verdict(
        "exp3.stiffness.motor_side", "Exp. 3 (elastic)", "the motor side deflects by (K_eff^-1 - K_J^-1) tau_ext (the "
        "link by K_eff^-1 tau_ext: the controller measures the link as theta - tau_J / K_J)",
        ", ".join(f"k = {kk:g}: |deflection - prediction| / |prediction| {_interval(r, 100, '.1f')} % (against the series "
                  f"spring (K_eff^-1 + K_J^-1) tau: {_interval(rs, 100, '.1f')} %)" for kk, r, rs in zip(k, rel, rel_s)),
        rules.within_band(d, p, b), "every joint within the link's band plus K_J^-1 tau_f and 3 noise std of theta, every seed",
        "a prediction of the elastic physics, not of the paper", paper_claim=False)


# task space (Sec. 3.3, no experiment in the paper) --------------------------------------


def task_tracks(stiffness, finished, final_error, predicted, band) -> Verdict:
    """final_error, predicted, band: (len(stiffness), seeds, 3): the flange position error at
    the end [m], the static deflection of (34) under the plant's model mismatch, and the
    band Coulomb friction can add around it."""
    fe, pr, b = (np.asarray(x, float) for x in (final_error, predicted, band))
    ok = rules.tracks(finished, fe, pr, b)
    norm = lambda x: np.linalg.norm(x, axis=-1)
    return Verdict(
        "task.tracks", "Task space", "the task-space law (34)-(36) tracks a Cartesian circle on the realistic plant",
        ", ".join(f"K_x = {k:g}: final flange error {_interval(norm(f), 1e3, '.2f')} mm, static prediction "
                  f"{_interval(norm(p), 1e3, '.2f')} mm, friction band {_interval(norm(bb), 1e3, '.2f')} mm"
                  for k, f, p, bb in zip(stiffness, fe, pr, b)),
        ok, "finished, and every component of the final flange error equals the static deflection of (34) under the "
        "plant's model mismatch within the Coulomb-friction band, every seed",
        "Sec. 3.3 has no experiment; an implementation check: the static deflection is computed from the same law "
        "and the plant's own gravity", paper_claim=False, identity=True)


def task_stiffer(stiffness, rms) -> Verdict:
    """rms: (len(stiffness), seeds) RMS flange position error [m]."""
    order = np.argsort(stiffness)
    return Verdict(
        "task.stiffer", "Task space", "a stiffer task-space K_x gives a smaller end-effector error (as K in joint space)",
        "RMS flange error " + ", ".join(f"K_x = {np.asarray(stiffness)[i]:g}: {_interval(rms[i], 1e3, '.2f')} mm" for i in order),
        rules.falls(stiffness, rms), "the stiffer K_x below the softer for every seed, seed by seed (each seed a drawn plant)",
        "Sec. 3.3 has no experiment", paper_claim=False)


def table(verdicts: Sequence[Verdict]) -> list[dict]:
    return [v.to_dict() for v in verdicts]


# stability: inertia or elasticity --------------------------------------------------------


def stability_inertia_or_elasticity(cases, rigid_invented, rigid_shaped, runs_stable, shaped_ratios, stiffnesses,
                                    elastic_radius, rigid_at_shaped, threshold_armature, shaped_inertia, joint_names,
                                    delay_ticks: int, invented_armature=None) -> Verdict:
    """Which of inertia and elasticity makes the paper's gains stable at 1 kHz with delay_ticks of
    delay (gtc.paper.stability). Radii: spectral radius on the worst joint; rigid_invented,
    rigid_shaped (cases,): the rigid plant with the invented armature and with armature B_theta;
    runs_stable (runs,): the delayed Exp. 1 runs on the latter that finished without a torque at its
    limit; elastic_radius (ratios, stiffnesses, cases): the elastic plant over B_theta = ratio B x
    K_J [Nm/rad]; rigid_at_shaped (ratios, cases): the rigid plant with armature = that B_theta;
    threshold_armature, shaped_inertia, invented_armature (nv,) [kg m^2]: per joint the smallest
    stable armature on the path from the invented set to B (the invented value itself where that
    is already stable), B_theta and the invented armature."""
    ri, rs = np.asarray(rigid_invented, float), np.asarray(rigid_shaped, float)
    ea, ra = np.asarray(elastic_radius, float), np.asarray(rigid_at_shaped, float)
    runs_stable = np.asarray(runs_stable, bool)
    holds = rules.inertia_decides(ri, rs, runs_stable, ea, ra)
    elastic_ok, rigid_ok = (ea < 1.0).all(axis=-1), (ra < 1.0).all(axis=-1)
    if holds:
        answer = ("inertia: the rigid plant with armature B_theta is stable wherever the elastic plant is, and the rigid "
                  "plant with the invented armature is not")
    elif (elastic_ok & ~rigid_ok[:, None]).any():
        answer = ("elasticity (the springs and the torque loop): the elastic plant is stable where the rigid plant with "
                  "armature B_theta is not")
    elif not (ri >= 1.0).any():
        answer = "neither: the rigid plant with the invented armature is already stable"
    else:
        answer = "inertia alone does not make the gains stable: the rigid plant with armature B_theta is not stable"
    # where the springs destabilize (elastic unstable, the rigid plant with that armature stable)
    worse = [f"B_theta = {shaped_ratios[a]:g} B, K_J = {stiffnesses[b]:g} ({cases[int(np.argmax(ea[a, b]))]}: "
             f"{ea[a, b].max():.5f})" for a, b in zip(*np.nonzero(~elastic_ok & rigid_ok[:, None]))]
    inv = np.full(len(joint_names), np.nan) if invented_armature is None else np.asarray(invented_armature, float)
    thr = [f"{n} {'<= ' if a == i else ''}{a:.3g} (B_theta {b:.3g})"
           for n, a, b, i in zip(joint_names, threshold_armature, shaped_inertia, inv)]
    measured = (
        f"{answer}. Largest radius over {ri.size} gain sets: rigid, invented armature {ri.max():.5f}; rigid, armature "
        f"B_theta {rs.max():.5f}, {int(runs_stable.sum())} of {runs_stable.size} delayed Exp. 1 runs stable (finished, no "
        "torque at its limit); per gain set (invented / B_theta): "
        + ", ".join(f"{c}: {a:.4f} / {b:.4f}" for c, a, b in zip(cases, ri, rs))
        + ". Elastic plant, largest radius per B_theta / B and K_J [Nm/rad] (rigid with armature B_theta): "
        + "; ".join(f"{r:g} B: " + ", ".join(f"{K:g}: {x:.5f}" for K, x in zip(stiffnesses, row)) + f" ({rr:.5f})"
                    for r, row, rr in zip(shaped_ratios, ea.max(axis=-1), ra.max(axis=-1)))
        + ". The springs destabilize at " + ("; ".join(worse) if worse else "no grid point")
        + ". Smallest stable armature on the path from the invented set to B [kg m^2]: " + ", ".join(thr))
    return Verdict(
        "stability.inertia_or_elasticity", "Stability (elastic)",
        f"the paper's gains are stable at 1 kHz with {delay_ticks} tick of delay because of the inertia behind the "
        "torque loop (B_theta), not the elasticity",
        measured, holds,
        "inertia = the rigid plant with armature B_theta is stable (every radius < 1, every delayed run finished with "
        "no torque at its limit), at every B_theta and K_J of the documented ranges where the elastic plant is stable "
        "the rigid plant with that armature is too, and the rigid plant with the invented armature is not stable "
        "(threshold 1: the sampled loop's spectral radius)",
        "the torque loop's damping D is redesigned at every B_theta and K_J (damping ratio 0.7, "
        "gtc.models.lwr4plus_elastic); the rigid analysis has the true delayed velocity and the plant's M_ii in the "
        "velocity gain H + M Omega (the controller's model lacks the armature: the simulated runs have both), the "
        "elastic one the filtered-difference velocity, the controller's M_ii and the motor friction", paper_claim=False)
