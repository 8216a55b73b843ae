"""The decision rules behind `gtc reproduce`'s verdicts, as plain predicates on
measured numbers: each returns whether a claim holds. gtc.paper.verdicts turns
them into Verdict records with the numbers as text; this module holds only the
decisions and their thresholds, so that tests can plant data either side of
every threshold and `make mutation` can attack exactly these lines.

Thresholds come from four places (see gtc.paper.verdicts for each claim): the
seeds (each one a drawn plant with its own noise: comparisons seed by seed), margins
declared before measuring (the constants below; seeds either side of one give None,
"inconclusive"), bounds the paper's equations give, and the measurement itself.
Arrays are (parameterizations, seeds, ...) unless a docstring says otherwise.
"""

from __future__ import annotations

import math

import numpy as np

HALFWAY = 0.5  # between two hypotheses (e.g. a linear drift and a settling transient): decide for the nearer
# declared margins (issue 25: fixed before measuring, planted either side in tests/test_verdicts.py)
NOISE_SIGMAS = 3.0  # a noise band: 3 standard deviations (a Gaussian leaves it with probability 0.27 %)
SETTLED = 0.1  # settled: back within 10 % of the peak deviation (the customary settling level)
EXP2_READ_PART = 0.5  # Exp. 2 reads the deflection over the last half of the torque window (the first half settles)
# "unchanged": a change at most a tenth of the change it accompanies, on a log scale (an order of magnitude
# smaller); the paper contrasts the velocity error ("remains unchanged") with the position error ("decreases")
EQUIVALENCE_SHARE = 0.1
# Exp. 2 "fits": the measured deflection, less the undisturbed twin's offset, within 10 % of K_eff^-1 tau_ext
# (the paper's Fig. 3d gives no number; 10 % is the margin declared here)
FIT_MARGIN = 0.1


# the spread over seeds --------------------------------------------------------------


def above(a, b) -> bool:
    """Every value of `a` exceeds every value of `b` (seed intervals disjoint, a on top)."""
    return bool(np.min(a) > np.max(b))


def paired_above(a, b) -> bool:
    """a, b (seeds,): for every seed a exceeds b. Each seed is one drawn plant with its own noise
    (gtc.paper.experiments.Setup.for_seed), so the comparison that is robust to what is not known
    is the one made on every plant: seed by seed, not across plants, whose spread is not noise."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(a.shape == b.shape and a.size and (a > b).all())


def grows_every_period(per_period) -> bool:
    """(seeds, periods): every seed's per-period value rises from each period to the next. The
    seeds draw their plants (gtc.paper.experiments.Setup.for_seed), so values of different seeds
    are not exchangeable, but the periods of one seed are for a stationary (bounded) signal: each
    seed's P values then come in rising order with probability 1 / P!, and S independent seeds all
    do with (1 / P!)^S (false_alarm_rate)."""
    x = np.atleast_2d(np.asarray(per_period, dtype=float))
    return bool(x.shape[1] >= 2 and (np.diff(x, axis=1) > 0).all())


def false_alarm_rate(seeds: int, periods: int) -> float:
    """The chance that a stationary signal passes grows_every_period: (1 / periods!)^seeds."""
    return float(math.factorial(periods) ** -seeds)


def drifts(per_period) -> bool:
    """A drift: the per-period RMS grows in every period for every seed, and the
    growth does not slow down: the last increase is at least half the first (halfway
    between a linear drift, ratio 1, and a settling transient, whose increases shrink
    geometrically towards 0)."""
    x = np.atleast_2d(np.asarray(per_period, dtype=float))
    if not grows_every_period(x):
        return False
    inc = np.diff(x.mean(axis=0))
    return bool(inc[-1] >= HALFWAY * inc[0])


# experiment 1 -------------------------------------------------------------------------


def falls(k, values) -> bool:
    """values (len(k), seeds): each larger k gives a smaller value, seed by seed (paired_above)."""
    order = np.argsort(np.asarray(k, float))
    v = np.asarray(values, float)[order]
    return all(paired_above(v[i], v[i + 1]) for i in range(len(v) - 1))


def negative_k(k, Omega: float) -> np.ndarray:
    """Indices of the paper's 'additional parameterization' -Omega < k < 0."""
    k = np.asarray(k, float)
    return np.flatnonzero((k < 0) & (k > -Omega))


def negative_k_larger(k, values, Omega: float) -> bool:
    """Every negative k above SLC (k = 0), seed by seed (paired_above)."""
    i0 = int(np.flatnonzero(np.asarray(k, float) == 0)[0])
    return all(paired_above(values[j], values[i0]) for j in negative_k(k, Omega))


def negative_k_smaller(k, values, Omega: float) -> bool:
    """Every negative k below SLC (k = 0), seed by seed (paired_above)."""
    i0 = int(np.flatnonzero(np.asarray(k, float) == 0)[0])
    return all(paired_above(values[i0], values[j]) for j in negative_k(k, Omega))


def certified_stable(k, finished, per_period_q, per_period_qd, Omega: float) -> bool:
    """Every run with k > -Omega (gamma > -1) finished and neither error drifts."""
    k = np.asarray(k, float)
    finished = np.asarray(finished, bool)
    cert = np.flatnonzero(k > -Omega)
    return bool(finished[cert].all() and not any(drifts(per_period_q[j]) or drifts(per_period_qd[j]) for j in cert))


def bounded(finished, per_period) -> bool:
    """finished (seeds,), per_period (seeds, periods): every seed finished, no drift."""
    return bool(np.asarray(finished, bool).all() and not drifts(per_period))


# experiment 2 -------------------------------------------------------------------------


def ratio_within(ratio, share) -> bool:
    """ratio (controllers, seeds), share (controllers,): |ratio - 1| at most the share."""
    ratio, share = np.asarray(ratio, float), np.asarray(share, float)
    return bool((np.abs(ratio - 1.0) <= share[:, None]).all())


# experiment 3 -------------------------------------------------------------------------


def stable_after_push(finished, drift_after_release) -> bool:
    return bool(np.asarray(finished, bool).all() and not np.asarray(drift_after_release, bool).any())


def remains(k, remaining, peak, Omega: float) -> bool:
    """Zero stiffness (k <= -Omega) keeps at least half its peak deviation, every other k
    less than half (halfway between no restoring force, 100 %, and a full return, 0 %)."""
    k = np.asarray(k, float)
    kept = np.asarray(remaining, float) / np.asarray(peak, float) >= HALFWAY
    zero = k <= -Omega
    return bool(kept[zero].all() and not kept[~zero].any())


def stiffest_below_slc(k, values) -> bool:
    """The largest k below SLC (k = 0), seed by seed (paired_above)."""
    k = np.asarray(k, float)
    i0, ih = int(np.flatnonzero(k == 0)[0]), int(np.argmax(k))
    return paired_above(values[i0], values[ih])


def within_band(value, predicted, band) -> bool:
    """Every component |value - predicted| at most its band (same shapes)."""
    value, predicted, band = (np.asarray(x, float) for x in (value, predicted, band))
    return bool((np.abs(value - predicted) <= band).all())


def at_most(value, allowed) -> bool:
    return bool((np.asarray(value, float) <= np.asarray(allowed, float)).all())


# theory -------------------------------------------------------------------------------


def richardson_rate(alpha: float, rates, max_devs) -> bool:
    """Rates (r(dt), r(dt/2)) of a first-order method: the extrapolation 2 r(dt/2) - r(dt)
    equals 2 alpha within |r(dt/2) - r(dt)|, and the deviation shrinks with dt."""
    r1, r2 = rates
    return bool(abs(2 * r2 - r1 - 2 * alpha) <= abs(r2 - r1) and max_devs[1] < max_devs[0])


def drifts_without_bound(growth: float, linear_growth: float) -> bool:
    """growth = end / middle: nearer a linear drift (linear_growth) than a bounded error (1)."""
    return bool(growth >= 1.0 + HALFWAY * (linear_growth - 1.0))


# the plants: sampled-data stability, the elastic plant's own predictions ----------------


def stable_sampled(radius, finished) -> bool:
    """radius (cases,): spectral radii of the sampled loop (gains, delay, plant) on the worst
    joint; finished (runs,): the simulated runs of those gains. Stable: every radius below 1
    (the lifted loop decays) and every run finished (none diverged)."""
    return bool(np.all(np.asarray(radius, float) < 1.0) and np.asarray(finished, bool).all())


def lower_in(k, values, Omega: float) -> list:
    """values (len(k), seeds): the negative k (-Omega < k < 0) whose every seed lies below every
    seed of SLC (k = 0); negative_k_smaller holds when this is all of them."""
    k = np.asarray(k, float)
    i0 = int(np.flatnonzero(k == 0)[0])
    return [float(k[j]) for j in negative_k(k, Omega) if above(values[i0], values[j])]


# task space ---------------------------------------------------------------------------


def tracks(finished, final_error, predicted, band) -> bool:
    return bool(np.asarray(finished, bool).all() and within_band(final_error, predicted, band))


# adaptation (gtc.paper.adaptation; the paper's Sec. 5 names it, no experiment) -------------------


def sag_removed(adaptive_sag, unadapted_sag, exact_sag) -> bool:
    """adaptive_sag (laws, seeds), unadapted_sag and exact_sag (seeds,) [rad], paired by
    seed: the zero-stiffness hold on the mismatched plant with adaptation, without it,
    and without mismatch (the controller's own model as plant). Removed = every law's
    sag is nearer the no-mismatch hold than the unadapted sag (halfway between 'adaptation
    does nothing' and 'adaptation removes the model error'), for every seed; a sag that
    is not there (unadapted no larger than the no-mismatch hold) removes nothing.
    Threshold: from the measurement (the two reference runs; the paper gives no number)."""
    a = np.atleast_2d(np.asarray(adaptive_sag, float))
    u, e = np.asarray(unadapted_sag, float), np.asarray(exact_sag, float)
    return bool((u > e).all() and (a - e <= HALFWAY * (u - e)).all())


def below_every_seed(adaptive, reference) -> bool:
    """adaptive (laws, seeds), reference (seeds,): every seed of every law below every seed
    of the reference (seed intervals disjoint). Threshold: the measured run-to-run spread."""
    a = np.atleast_2d(np.asarray(adaptive, float))
    return all(above(reference, row) for row in a)


def estimate_nearer_truth(estimate, initial: float, true: float) -> bool:
    """estimate (laws, seeds) of one parameter: every estimate nearer the true value than
    the initial estimate was (|estimate - true| <= half |initial - true|, halfway between
    'not learnt' and 'learnt'); a start already at the truth leaves nothing to learn.
    Threshold: from the measurement (the start and the plant's own value)."""
    err = np.abs(np.asarray(estimate, float) - true)
    gap = abs(initial - true)
    return bool(gap > 0 and (err <= HALFWAY * gap).all())


def every_law_falls(k, values) -> bool:
    """values (laws, len(k), seeds): falls(k, .) for every law: the paper's words for Exp. 1
    ("the position error decreases with higher values of K"), judged on the measured spread."""
    return all(falls(k, v) for v in np.asarray(values, float))


def every_law_unchanged_next_to(values, reference, share: float = EQUIVALENCE_SHARE) -> "bool | None":
    """values, reference (laws, len(k), seeds): unchanged_next_to for every law; False if any law
    changed, True if every law is unchanged, else None (inconclusive)."""
    d = [unchanged_next_to(v, r, share) for v, r in zip(np.asarray(values, float), np.asarray(reference, float))]
    if any(x is False for x in d):
        return False
    return True if all(x is True for x in d) else None


def lower_at_every_certified_k(k, adaptive, reference, Omega: float) -> bool:
    """adaptive (laws, len(k), seeds), reference (len(k), seeds): at every k > -Omega every
    law's seeds below the reference's (seed intervals disjoint). Threshold: the measured
    spread; k <= -Omega is left out (no certificate, eq. 26)."""
    k = np.asarray(k, float)
    a, r = np.asarray(adaptive, float), np.asarray(reference, float)
    cert = np.flatnonzero(k > -Omega)
    return bool(cert.size and all(above(r[j], a[law, j]) for law in range(a.shape[0]) for j in cert))


def every_law_certified_stable(k, finished, per_period_q, per_period_qd, Omega: float) -> bool:
    """finished (laws, len(k), seeds), per_period_q/qd (laws, len(k), seeds, periods):
    certified_stable(k, ...) for every law: the paper's stability range K > -H Omega (eq. 26),
    a drift judged on the measured spread (drifts)."""
    return all(certified_stable(k, f, pq, pqd, Omega) for f, pq, pqd in zip(finished, per_period_q, per_period_qd))


# three-valued rules and the thresholds once built into the experiments ------------------




def decided(inside) -> "bool | None":
    """inside: one bool per seed (within a declared margin or not). True if every seed is inside,
    False if none is, None (inconclusive) if the seeds straddle the margin: the run-to-run spread
    cannot tell the result from the margin."""
    inside = np.asarray(inside, bool).ravel()
    if inside.all():
        return True
    if not inside.any():
        return False
    return None


def log_change(values):
    """values (len(k), seeds) > 0: each seed's change over k on a log scale, log(max_k / min_k),
    as (forced, allowed): the smallest and the largest over the seeds (seed by seed: each seed is
    one drawn plant, paired_above)."""
    v = np.asarray(values, float)
    per_seed = np.log(v.max(axis=0) / v.min(axis=0))
    return float(per_seed.min()), float(per_seed.max())


def unchanged_next_to(values, reference, share: float = EQUIVALENCE_SHARE) -> "bool | None":
    """An equivalence test. values, reference (len(k), seeds) > 0: values is "unchanged" over k
    if its largest change over the seeds (allowed) is at most `share` of the smallest change the
    reference shows (forced); it changed if even its smallest change (forced) exceeds that
    margin; otherwise the seeds straddle the margin: None (inconclusive)."""
    margin = share * log_change(reference)[0]
    forced, allowed = log_change(values)
    if allowed <= margin:
        return True
    if forced > margin:
        return False
    return None


def fits_offset(measured, predicted, offset, margin: float = FIT_MARGIN) -> "bool | None":
    """Exp. 2, the paper's measurement with its expected offset. measured, offset (controllers,
    seeds) [rad]: the measured joint error over the read window and the undisturbed twin run's
    signed error over the same window (what the trajectory alone gives); predicted (controllers,):
    K_eff^-1 tau_ext. Inside: |measured - offset - predicted| <= margin |predicted|; decided()."""
    measured, predicted, offset = (np.asarray(x, float) for x in (measured, predicted, offset))
    p = predicted[:, None]
    return decided(np.abs(measured - offset - p) <= margin * np.abs(p))


def grows_after_release(last_mean, previous_mean, sigma) -> bool:
    """Exp. 3: the error's mean over the last half-second exceeds the one before it by more
    than NOISE_SIGMAS noise standard deviations (of the error before the push)."""
    return bool(last_mean - previous_mean > NOISE_SIGMAS * sigma)


def settle_time(t, e, t_release: float, base: float, peak: float) -> float:
    """Exp. 3: the time from the release until ||q_err|| is back within SETTLED of the peak
    deviation above its level before the push [s]; inf if never."""
    t, e = np.asarray(t, float), np.asarray(e, float)
    inside = np.flatnonzero((t >= t_release) & (e <= base + SETTLED * (peak - base)))
    return float(t[inside[0]] - t_release) if inside.size else math.inf


def read_window(t, t0: float, t1: float):
    """Exp. 2: the ticks of the torque window [t0, t1) over which the deflection is read (its
    last EXP2_READ_PART)."""
    t = np.asarray(t, float)
    return (t >= t1 - EXP2_READ_PART * (t1 - t0)) & (t < t1)


def residue(rate: float, elapsed: float) -> float:
    """The fraction exp(-rate elapsed) of a step that a mode decaying at `rate` [1/s] keeps
    after `elapsed` [s]."""
    return math.exp(-rate * elapsed)


def stiffness_band(friction_deflection, noise_std, step, residue_fraction: float):
    """Exp. 3's band around a predicted static deflection [rad], per joint: the deflection the
    friction can hold (K_eff^-1 |tau_f|), NOISE_SIGMAS noise standard deviations, and the part
    residue_fraction of the step |step| the slowest mode has not yet completed."""
    return (np.asarray(friction_deflection, float) + NOISE_SIGMAS * np.asarray(noise_std, float)
            + np.linalg.norm(step) * residue_fraction)


def coriolis_share(coriolis_action, stiffness_action) -> float:
    """Exp. 2's tolerance: the largest |(C Omega q_pred)_j| / |(K_eff q_pred)_j| over the window's
    samples (arrays of the same shape): Table 1's Coriolis part of the effective P-gain against
    K_eff, acting on the predicted deflection."""
    c, s = np.abs(np.asarray(coriolis_action, float)), np.abs(np.asarray(stiffness_action, float))
    return float(np.max(c / s)) if c.size else 0.0


def drift_onset(scales, drifting) -> tuple:
    """The gravity-error sweep at zero stiffness: scales (ascending) and whether each drifts;
    (the largest scale below the first drifting one, the first drifting scale); None where absent."""
    s, d = np.asarray(scales, float), np.asarray(drifting, bool)
    order = np.argsort(s)
    s, d = s[order], d[order]
    first = np.flatnonzero(d)
    if not first.size:
        return (float(s[-1]) if s.size else None, None)
    i = int(first[0])
    return (float(s[i - 1]) if i > 0 else None, float(s[i]))


# stability: inertia or elasticity (gtc.paper.stability, issue 25 item 6) -------------------------


def inertia_decides(rigid_invented, rigid_shaped, runs_stable, elastic_radius, rigid_at_shaped) -> bool:
    """Whether the arm's inertia, not its elasticity, makes the paper's gains stable with the delay.
    Radii are the sampled loop's spectral radius on the worst joint (< 1 decays; the threshold 1 is
    the theory of linear discrete loops): rigid_invented, rigid_shaped (cases,) the rigid plant with
    the invented armature and with armature B_theta; runs_stable (runs,) the delayed simulated runs on
    the latter that finished without a torque at its limit; elastic_radius (ratios, stiffnesses,
    cases) the elastic plant over B_theta x K_J; rigid_at_shaped (ratios, cases) the rigid plant with
    armature = each B_theta. Inertia: the rigid plant with armature B_theta is stable (every radius
    < 1, every run stable), it is stable wherever the elastic plant is (at every B_theta and K_J
    where every elastic radius is < 1, every rigid radius with that armature is too: the springs
    stabilize nothing), and the rigid plant with the invented armature is not stable (the answer
    changes with the armature alone)."""
    ea, ra = np.asarray(elastic_radius, float), np.asarray(rigid_at_shaped, float)
    elastic_ok = (ea < 1.0).all(axis=-1)  # (ratios, stiffnesses)
    rigid_ok = (ra < 1.0).all(axis=-1)  # (ratios,)
    return bool((np.asarray(rigid_shaped, float) < 1.0).all() and np.asarray(runs_stable, bool).all()
                and not (elastic_ok & ~rigid_ok[:, None]).any() and (np.asarray(rigid_invented, float) >= 1.0).any())
