"""The decision rules behind `gtc reproduce`'s verdicts, as plain predicates on
measured numbers: each returns whether a claim holds. gtc.paper.verdicts turns
them into Verdict records with the numbers as text; this module holds only the
decisions and their thresholds, so that tests can plant data either side of
every threshold and `make mutation` can attack exactly these lines.

Thresholds come from three places (see gtc.paper.verdicts for each claim):
the run-to-run spread over noise seeds (seed intervals), bounds the paper's
equations give, and the measurement itself. Arrays are (parameterizations,
seeds, ...) unless a docstring says otherwise.
"""

from __future__ import annotations

import math

import numpy as np

HALFWAY = 0.5  # between two hypotheses (e.g. a linear drift and a settling transient): decide for the nearer


# the spread over seeds --------------------------------------------------------------


def above(a, b) -> bool:
    """Every value of `a` exceeds every value of `b` (seed intervals disjoint, a on top)."""
    return bool(np.min(a) > np.max(b))


def common_value(groups) -> bool:
    """The seed intervals [min, max] of all groups share at least one value."""
    return bool(max(np.min(g) for g in groups) <= min(np.max(g) for g in groups))


def grows_every_period(per_period) -> bool:
    """(seeds, periods): every period's seed interval lies above the previous one's. For a
    stationary (bounded) signal each step happens with probability 1 / C(2S, S) at S
    seeds, so P periods give a false alarm rate of C(2S, S)^-(P-1)."""
    x = np.atleast_2d(np.asarray(per_period, dtype=float))
    return bool(x.shape[1] >= 2 and all(above(x[:, p + 1], x[:, p]) for p in range(x.shape[1] - 1)))


def false_alarm_rate(seeds: int, periods: int) -> float:
    """The chance that a stationary signal passes grows_every_period."""
    return float(math.comb(2 * seeds, seeds) ** -(periods - 1))


def drifts(per_period) -> bool:
    """A drift: the per-period RMS grows in every period beyond the seed spread, and the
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
    """values (len(k), seeds): each larger k gives a smaller value for every seed."""
    order = np.argsort(np.asarray(k, float))
    v = np.asarray(values, float)[order]
    return all(above(v[i], v[i + 1]) for i in range(len(v) - 1))


def unchanged(values) -> bool:
    """values (len(k), seeds): the seed intervals share a common value."""
    return common_value(values)


def negative_k(k, Omega: float) -> np.ndarray:
    """Indices of the paper's 'additional parameterization' -Omega < k < 0."""
    k = np.asarray(k, float)
    return np.flatnonzero((k < 0) & (k > -Omega))


def negative_k_larger(k, values, Omega: float) -> bool:
    """Every negative k above SLC (k = 0), beyond the spread."""
    i0 = int(np.flatnonzero(np.asarray(k, float) == 0)[0])
    return all(above(values[j], values[i0]) for j in negative_k(k, Omega))


def negative_k_smaller(k, values, Omega: float) -> bool:
    """Every negative k below SLC (k = 0), beyond the spread."""
    i0 = int(np.flatnonzero(np.asarray(k, float) == 0)[0])
    return all(above(values[i0], values[j]) for j in negative_k(k, Omega))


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


def fits_within(predicted, measured, tolerance) -> bool:
    """predicted (controllers,), measured and tolerance (controllers, seeds): every seed's
    |measured - predicted| at most its tolerance."""
    predicted, measured, tolerance = (np.asarray(x, float) for x in (predicted, measured, tolerance))
    return bool((np.abs(measured - predicted[:, None]) <= tolerance).all())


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
    """The largest k below SLC (k = 0) for every seed."""
    k = np.asarray(k, float)
    i0, ih = int(np.flatnonzero(k == 0)[0]), int(np.argmax(k))
    return above(values[i0], values[ih])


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


def every_law_unchanged(values) -> bool:
    """values (laws, len(k), seeds): unchanged(.) for every law: the paper's words for Exp. 1
    ("the velocity error remains unchanged"), judged on the measured spread."""
    return all(unchanged(v) for v in np.asarray(values, float))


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
