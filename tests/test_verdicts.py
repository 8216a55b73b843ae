"""Every decision rule of gtc.paper.verdicts on planted data just either side of
its threshold: one side holds, the other does not, and each test asserts the
status (not only that something was returned). `make mutation` runs these tests
against mutants of the rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gtc.paper import verdicts as v

EPS = 1e-9


def status(verdict):
    return verdict.status


# the spread helpers -------------------------------------------------------------------


def test_above_needs_disjoint_intervals():
    assert v.above([3.0, 4.0], [1.0, 2.0])
    assert not v.above([2.0, 4.0], [1.0, 2.0])  # touching is not above
    assert v.above([2.0 + EPS, 4.0], [1.0, 2.0])
    assert not v.above([1.0, 2.0], [3.0, 4.0])


def test_paired_above_compares_seed_by_seed():
    assert v.rules.paired_above([3.0, 10.0], [2.0, 9.0])  # each seed's own plant: 10 > 9, 3 > 2
    assert not v.rules.paired_above([3.0, 9.0], [2.0, 9.0])  # equal on one seed
    assert v.rules.paired_above([3.0, 9.0 + EPS], [2.0, 9.0])
    assert not v.rules.paired_above([3.0, 10.0], [2.0, 9.0, 1.0])  # not the same seeds
    assert not v.rules.paired_above([], [])


def test_grows_every_period_and_its_false_alarm_rate():
    # seed by seed: each seed's own periods rise (the seeds draw different plants, so their levels differ)
    up = np.array([[1.0, 2.0, 3.0], [10.1, 10.2, 10.3]])
    assert v.grows_every_period(up)
    flat_step = up.copy()
    flat_step[1, 2] = 10.2  # one seed's last period equals the one before: not a rise
    assert not v.grows_every_period(flat_step)
    flat_step[1, 2] = 10.2 + EPS
    assert v.grows_every_period(flat_step)
    assert not v.grows_every_period([[1.0]])  # one period: nothing to compare
    assert v.grows_every_period([[1.0, 2.0], [1.1, 2.1]])  # two periods: one step
    assert not v.grows_every_period([[1.0], [2.0]])  # one period, two seeds
    assert v.false_alarm_rate(3, 5) == pytest.approx(120.0 ** -3)
    assert v.false_alarm_rate(2, 4) == pytest.approx(24.0 ** -2)
    # a stationary signal passes at about that rate (exchangeable periods within each seed)
    rng = np.random.default_rng(3)
    hits = sum(v.grows_every_period(rng.standard_normal((2, 3))) for _ in range(20000))
    assert abs(hits / 20000 - v.false_alarm_rate(2, 3)) < 0.006


def test_drifts_needs_growth_that_does_not_slow_down():
    linear = np.array([[1.0, 2.0, 3.0, 4.0], [1.05, 2.05, 3.05, 4.05]])
    assert v.drifts(linear)
    # increases 1.0 then 0.5 - EPS: slowing down past the halfway ratio -> settling, not drift
    settling = np.array([[1.0, 2.0, 2.5 - EPS], [1.0 + EPS, 2.0 + EPS, 2.5]])
    assert not v.drifts(settling)
    at_half = np.array([[1.0, 2.0, 2.5 + EPS], [1.0 + EPS, 2.0 + EPS, 2.5 + 2 * EPS]])
    assert v.drifts(at_half)
    noisy = np.array([[1.0, 1.1, 1.0, 1.1], [1.05, 1.0, 1.1, 1.0]])
    assert not v.drifts(noisy)
    # first increase 2, then 1.5, then exactly half the first (dyadic, exact): the last one decides
    exact_half = np.array([[0.0, 2.0, 3.5, 4.5], [2.0**-20, 2.0 + 2.0**-20, 3.5 + 2.0**-20, 4.5 + 2.0**-20]])
    assert v.drifts(exact_half)
    below_half = exact_half.copy()
    below_half[:, 3] -= 2.0**-10
    assert not v.drifts(below_half)
    faster_last = np.array([[0.0, 2.0, 2.5, 4.5], [2.0**-20, 2.0 + 2.0**-20, 2.5 + 2.0**-20, 4.5 + 2.0**-20]])
    assert v.drifts(faster_last)  # a slow middle step does not matter, the last one does


# experiment 1 ----------------------------------------------------------------------------


K = [-30.0, -25.0, 0.0, 10.0, 100.0]


def test_position_falls_seed_by_seed():
    # seed 2 is another plant: its errors are all larger, yet on each plant the error falls with k
    rq = np.array([[0.5, 0.6], [0.03, 0.31], [0.005, 0.051], [0.004, 0.041], [0.001, 0.011]])
    assert status(v.exp1_position_falls(K, rq)) == "holds"
    touching = rq.copy()
    touching[3, 1] = rq[2, 1]  # on seed 2's plant k = 10 gives the error of k = 0
    assert status(v.exp1_position_falls(K, touching)) == "does not hold"
    touching[3, 1] = rq[2, 1] - EPS
    assert status(v.exp1_position_falls(K, touching)) == "holds"
    # order of k given does not matter
    assert status(v.exp1_position_falls(K[::-1], rq[::-1])) == "holds"
    rising = rq.copy()
    rising[-1] = [0.01, 0.011]
    assert status(v.exp1_position_falls(K, rising)) == "does not hold"


def test_velocity_unchanged_is_an_equivalence_test_with_a_declared_margin():
    k = [0.0, 10.0, 100.0]
    free = np.full((3, 2), 0.005)
    part = np.full((3, 2), 0.02)
    # the position error falls by e^2 on every seed: the margin is a factor e^(0.1 * 2) = e^0.2
    rq = np.array([[1.0, 2.0], [0.5, 1.0], [math.exp(-2.0), 2 * math.exp(-2.0)]])
    margin = math.exp(v.rules.EQUIVALENCE_SHARE * 2.0)
    inside = np.array([[1.0, 1.0], [1.0, 1.0], [margin * (1 - 1e-9), margin * (1 - 1e-9)]])
    measured, true = v.exp1_velocity_unchanged(k, rq, inside, inside, free, part)
    assert (measured.key, true.key) == ("exp1.velocity_unchanged", "exp1.velocity_unchanged.true")
    assert status(measured) == "holds" and status(true) == "holds"
    outside = inside.copy()
    outside[2] = margin * (1 + 1e-9)  # every seed beyond the margin: changed
    assert status(v.exp1_velocity_unchanged(k, rq, outside, inside, free, part)[0]) == "does not hold"
    straddle = inside.copy()
    straddle[2, 1] = margin * (1 + 1e-9)  # one seed either side: inconclusive
    res = v.exp1_velocity_unchanged(k, rq, inside, straddle, free, part)[1]
    assert status(res) == "inconclusive" and res.holds is None and res.kind == "claim"
    # exactly at the margin (share 1, dyadic changes, so that the logarithms are equal bit for bit)
    ref = np.array([[1.0, 1.0], [2.0, 2.0]])
    assert v.rules.unchanged_next_to(np.array([[1.0, 1.0], [2.0, 2.0]]), ref, share=1.0) is True  # allowed = margin
    assert v.rules.unchanged_next_to(np.array([[1.0, 1.0], [2.0, 4.0]]), ref, share=1.0) is None  # forced = margin
    assert v.rules.unchanged_next_to(np.array([[1.0, 1.0], [4.0, 4.0]]), ref, share=1.0) is False
    # the margin is measured on the position's smallest per-seed change: a seed whose position
    # barely changes shrinks it
    rq_flat = rq.copy()
    rq_flat[2, 1] = 1.9
    assert status(v.exp1_velocity_unchanged(k, rq_flat, inside, inside, free, part)[0]) == "does not hold"


def test_negative_k_rules_compare_with_slc_seed_by_seed():
    k = np.array(K)
    rq = np.array([[0.5, 0.5], [0.03, 0.31], [0.005, 0.06], [0.004, 0.04], [0.001, 0.01]])
    rqd = np.array([[0.1, 0.1], [0.02, 0.21], [0.03, 0.31], [0.03, 0.3], [0.03, 0.3]])
    pos, vel = v.exp1_negative_k(k, rq, rqd, Omega=30.0)
    assert (status(pos), status(vel)) == ("holds", "holds")
    assert "-30" not in pos.measured  # the zero-stiffness boundary is judged apart
    rq2, rqd2 = rq.copy(), rqd.copy()
    rq2[1, 1] = rq[2, 1]  # on seed 2 the negative k equals SLC
    rqd2[1, 0] = rqd[2, 0]
    pos, vel = v.exp1_negative_k(k, rq2, rqd2, Omega=30.0)
    assert (status(pos), status(vel)) == ("does not hold", "does not hold")
    rq3, rqd3 = rq.copy(), rqd.copy()
    rq3[1, 1] = rq[2, 1] + EPS
    rqd3[1, 0] = rqd[2, 0] - EPS
    pos, vel = v.exp1_negative_k(k, rq3, rqd3, Omega=30.0)
    assert (status(pos), status(vel)) == ("holds", "holds")
    # k in any order; k below -Omega (negative stiffness) is not part of the comparison
    ku = np.array([100.0, 0.0, -25.0, -40.0, 10.0, -0.5])
    rqu = np.array([[0.05, 0.05], [0.005, 0.006], [0.03, 0.031], [0.0001, 0.0001], [0.004, 0.004], [0.007, 0.007]])
    rqdu = np.array([[0.01, 0.01], [0.03, 0.031], [0.02, 0.021], [0.9, 0.9], [0.03, 0.03], [0.025, 0.025]])
    pos, vel = v.exp1_negative_k(ku, rqu, rqdu, Omega=30.0)
    assert (status(pos), status(vel)) == ("holds", "holds")
    assert "-40" not in pos.measured and "k = -0.5" in pos.measured
    rqdu[5] = 0.04  # k = -0.5 is a negative k too
    assert status(v.exp1_negative_k(ku, rqu, rqdu, Omega=30.0)[1]) == "does not hold"


def _periods(drift_zero: bool, drift_cert: bool = False):
    rng = np.random.default_rng(0)
    bounded = 1.0 + 0.01 * rng.standard_normal((len(K), 3, 4))
    linear = np.array([[1.0, 2.0, 3.0, 4.0]] * 3) + 0.001 * np.arange(3)[:, None]
    pq = bounded.copy()
    if drift_zero:
        pq[0] = linear
    if drift_cert:
        pq[2] = linear
    return pq, bounded.copy()


def test_stability_counts_only_gamma_above_minus_one_as_certified():
    k = [-40.0, -30.0, 0.0, 10.0]
    finished = np.ones((4, 2), bool)
    lin = np.array([[1.0, 2.0, 3.0], [1.1, 2.1, 3.1]])
    flat = np.array([[1.0, 1.1, 1.0], [1.05, 1.0, 1.1]])
    pq = np.array([lin, flat, flat, flat])  # k = -40 (negative stiffness) drifts: not a certified case
    out = {x.key: x for x in v.exp1_stability(k, finished, pq, pq.copy(), Omega=30.0, period=5.0)}
    assert status(out["exp1.stable"]) == "holds"


def test_stability_separates_bounded_from_drifting():
    finished = np.ones((len(K), 3), bool)
    pq, pqd = _periods(drift_zero=True)
    out = {x.key: x for x in v.exp1_stability(K, finished, pq, pqd, Omega=30.0, period=5.0)}
    assert list(out) == ["exp1.stable"] and status(out["exp1.stable"]) == "holds"  # k = -Omega: judged apart
    # a certified parameterization that drifts, or a run that did not finish, breaks the claim
    pq, pqd = _periods(drift_zero=False, drift_cert=True)
    assert status(v.exp1_stability(K, finished, pq, pqd, Omega=30.0, period=5.0)[0]) == "does not hold"
    pq, pqd = _periods(drift_zero=False)
    stopped = finished.copy()
    stopped[3, 1] = False
    assert status(v.exp1_stability(K, stopped, pq, pqd, Omega=30.0, period=5.0)[0]) == "does not hold"
    stopped = finished.copy()
    stopped[0, 0] = False  # the zero-stiffness run stopped: not a certified case
    assert status(v.exp1_stability(K, stopped, pq, pqd, Omega=30.0, period=5.0)[0]) == "holds"


def test_zero_stiffness_one_reading_on_both_plants():
    rng = np.random.default_rng(0)
    flat = 1.0 + 0.01 * rng.standard_normal((3, 5))
    linear = np.array([[1.0, 2.0, 3.0, 4.0, 5.0]] * 3) + np.arange(3)[:, None]  # each seed its own level
    done = np.ones(3, bool)
    out = {x.key: x for x in v.zero_stiffness("Exp. 1", done, flat, flat, done, linear, linear, 5.0,
                                              scales=(0.0, 0.1, 1.0), drifting=(False, True, True))}
    assert status(out["exp1.zero_stiffness.exact_model"]) == "holds"
    assert status(out["exp1.zero_stiffness.cad_gravity"]) == "does not hold"
    sweep = out["exp1.zero_stiffness.gravity_sweep"]
    assert sweep.status == "finding" and "between 0 and 0.1" in sweep.measured
    # the velocity of a drift is not counted a second time: a bounded position with a drifting
    # velocity holds on the CAD plant, while the exact model needs both bounded
    out = {x.key: x for x in v.zero_stiffness("Exp. 3", done, flat, linear, done, flat, linear, 0.5, "windows")}
    assert status(out["exp3.zero_stiffness.cad_gravity"]) == "holds"
    assert status(out["exp3.zero_stiffness.exact_model"]) == "does not hold"
    assert "exp3.zero_stiffness.gravity_sweep" not in out
    stopped = done.copy()
    stopped[1] = False
    out = {x.key: x for x in v.zero_stiffness("Exp. 1", stopped, flat, flat, done, flat, flat, 5.0)}
    assert status(out["exp1.zero_stiffness.exact_model"]) == "does not hold"
    assert v.rules.drift_onset((0.0, 0.01, 0.1), (False, False, False)) == (0.1, None)
    assert v.rules.drift_onset((0.1, 0.0), (True, True)) == (None, 0.0)
    assert v.rules.drift_onset((1.0, 0.0, 0.1), (True, False, True)) == (0.0, 0.1)
    assert v.rules.drift_onset((0.0, 0.01, 0.1, 1.0), (False, False, True, True)) == (0.01, 0.1)
    assert v.rules.drift_onset((0.0, 0.01, 0.03, 0.1), (False, False, False, True)) == (0.03, 0.1)


def test_findings_are_not_judged():
    d = v.exp1_delay(11.7, 100, 1.13, 1)
    assert d.status == "finding" and not d.paper_claim and "1.130" in d.measured and "rigid plant" in d.measured
    e = v.exp1_delay(0.01, 0, 0.992, 1, plant="elastic")
    assert "lifted multirate loop" in e.measured and "zero-order-hold" not in e.measured
    assert "runs every experiment" in e.note and d.note != e.note


# experiment 2 ----------------------------------------------------------------------------


def test_exp2_fits_after_the_twin_offset_within_the_declared_margin():
    # dyadic numbers, so that "exactly at the margin" is exact in floating point; FIT_MARGIN = 0.1
    assert v.rules.FIT_MARGIN == 0.1
    pred = np.array([2.0**-6, 2.0**-8])
    offset = np.array([[-2.0**-8, -2.0**-9], [-2.0**-10, -2.0**-11]])
    edge = 0.1 * np.abs(pred)[:, None]
    measured = pred[:, None] + offset + edge * np.array([[0.999, -0.999], [0.5, 0.0]])
    res = v.exp2_deflection_paper_way(("SLC", "GTC"), pred, measured, offset)
    assert status(res) == "holds" and "as the paper read it" in res.measured
    worse = pred[:, None] + offset + 1.01 * edge  # every seed past the margin
    assert status(v.exp2_deflection_paper_way(("SLC", "GTC"), pred, worse, offset)) == "does not hold"
    straddle = measured.copy()
    straddle[1, 1] = pred[1] + offset[1, 1] - 1.01 * edge[1, 0]  # one seed past it
    res = v.exp2_deflection_paper_way(("SLC", "GTC"), pred, straddle, offset)
    assert status(res) == "inconclusive" and res.inconclusive
    # exactly at a dyadic margin: inside
    assert v.rules.fits_offset([[1.5]], [1.0], [[0.0]], margin=0.5) is True
    assert v.rules.fits_offset([[1.5 + 2.0**-30]], [1.0], [[0.0]], margin=0.5) is False
    # a large offset (the trajectory's own error several times the deflection) is subtracted, not folded
    big = -3.5 * pred[:, None] * np.ones((1, 2))
    assert status(v.exp2_deflection_paper_way(("SLC", "GTC"), pred, pred[:, None] + big, big)) == "holds"
    assert status(v.exp2_deflection_paper_way(("SLC", "GTC"), pred, pred[:, None] + big * 1.05, big)) == "does not hold"
    # without the offset the paper's reading would be off by the trajectory's own error
    assert status(v.exp2_deflection_paper_way(("SLC", "GTC"), pred, measured, 0 * offset)) == "does not hold"


def test_exp2_superposition_within_the_coriolis_share():
    share = np.array([2.0**-8, 2.0**-10])
    ok = np.array([[1 - 2.0**-8, 1.0], [1 + 2.0**-10, 1.0 - 2.0**-12]])  # on the edge, exactly
    res = v.exp2_superposition(("SLC", "GTC"), ok, share)
    assert status(res) == "holds" and not res.paper_claim
    bad = ok.copy()
    bad[1, 0] = 1 + 2.0**-10 + 2.0**-30
    assert status(v.exp2_superposition(("SLC", "GTC"), bad, share)) == "does not hold"


# experiment 3 ----------------------------------------------------------------------------


K3 = [-30.0, 0.0, 100.0]


def test_exp3_stable():
    fin = np.ones((3, 2), bool)
    drift = np.zeros((3, 2), bool)
    assert status(v.exp3_stable(K3, fin, drift)) == "holds"
    d = drift.copy()
    d[0, 1] = True
    assert status(v.exp3_stable(K3, fin, d)) == "does not hold"
    f = fin.copy()
    f[2, 0] = False
    assert status(v.exp3_stable(K3, f, drift)) == "does not hold"


def test_exp3_remaining_halfway_rule():
    peak = np.full((3, 2), 2.0)
    rem = np.array([[1.0, 1.8], [0.02, 0.0], [1.0 - EPS, 0.2]])  # fractions of the peak: 0.5, 0.9 ...
    assert status(v.exp3_remaining(K3, rem, peak, 30.0)) == "holds"
    r = rem.copy()
    r[0, 0] = 1.0 - EPS  # zero stiffness came more than halfway back
    assert status(v.exp3_remaining(K3, r, peak, 30.0)) == "does not hold"
    r = rem.copy()
    r[2, 0] = 1.0  # the stiff one keeps half
    assert status(v.exp3_remaining(K3, r, peak, 30.0)) == "does not hold"
    r = rem.copy()
    r[1, 1] = 1.4  # SLC keeps most
    assert status(v.exp3_remaining(K3, r, peak, 30.0)) == "does not hold"
    # k below -Omega (negative stiffness) counts with zero stiffness; k in any order
    k4 = [100.0, -40.0, 0.0, -30.0]
    rem4 = np.array([[0.2, 0.2], [1.9, 2.0], [0.0, 0.1], [1.0, 1.2]])
    assert status(v.exp3_remaining(k4, rem4, np.full((4, 2), 2.0), 30.0)) == "holds"
    rem4[1, 0] = 0.5
    assert status(v.exp3_remaining(k4, rem4, np.full((4, 2), 2.0), 30.0)) == "does not hold"


def test_exp3_smaller_and_faster():
    peak = np.array([[0.7, 0.7], [0.046, 0.465], [0.01, 0.11]])
    settle = np.array([[math.inf, math.inf], [0.96, 9.7], [0.18, 1.9]])
    smaller, faster = v.exp3_smaller_faster(K3, peak, settle)
    assert (status(smaller), status(faster)) == ("holds", "holds")
    p, s = peak.copy(), settle.copy()
    p[2, 1] = 0.465  # equals SLC on seed 2
    s[2, 1] = 9.7
    smaller, faster = v.exp3_smaller_faster(K3, p, s)
    assert (status(smaller), status(faster)) == ("does not hold", "does not hold")
    p[2, 1] = 0.465 - EPS
    s[2, 1] = 9.7 - EPS
    smaller, faster = v.exp3_smaller_faster(K3, p, s)
    assert (status(smaller), status(faster)) == ("holds", "holds")
    # k in any order: SLC is k = 0, the stiffest the largest k
    order = [2, 0, 1]
    smaller, faster = v.exp3_smaller_faster(np.array(K3)[order], peak[order], settle[order])
    assert (status(smaller), status(faster)) == ("holds", "holds")


def test_exp3_stiffness_within_its_band():
    k = [0.0, 100.0]
    pred = np.full((2, 2, 3), 0.01)
    band = np.full((2, 2, 3), 0.001)
    defl = pred + band  # on the edge
    res = v.exp3_stiffness("model", k, defl, pred, band, identity=True)
    assert status(res) == "holds" and res.identity and res.kind == "identity" and "implementation check" in res.note
    d = defl.copy()
    d[1, 0, 2] += 1e-9
    assert status(v.exp3_stiffness("model", k, d, pred, band, identity=True)) == "does not hold"
    d = pred - band
    d[0, 1, 0] -= 1e-9
    res = v.exp3_stiffness("mismatched", k, d, pred, band, identity=False)
    assert status(res) == "does not hold" and res.key == "exp3.stiffness.mismatched" and res.kind == "claim"
    assert "exact static equilibrium" in res.rule
    # the perceived stiffness per pushed joint: tau / deflection over K_eff
    tau = np.zeros((2, 2, 3))
    tau[:, :, 0] = 4.0
    tau[:, :, 1] = 0.1  # below a tenth of the largest: not a pushed joint
    K_eff = np.array([[400.0, 400.0, 400.0], [800.0, 800.0, 800.0]])
    res = v.exp3_stiffness("model", k, pred, pred, band, True, tau, K_eff)
    assert "k = 0: J1 1.000" in res.measured and "k = 100: J1 0.500" in res.measured and "J2" not in res.measured


def test_exp3_thresholds_live_in_the_rules():
    r = v.rules
    assert r.NOISE_SIGMAS == 3.0 and r.SETTLED == 0.1 and r.EXP2_READ_PART == 0.5
    # drift after the release: more than 3 sigma between the last two half-seconds
    assert r.grows_after_release(1.0 + 3.0 * 0.25 + 1e-9, 1.0, 0.25)
    assert not r.grows_after_release(1.0 + 3.0 * 0.25, 1.0, 0.25)
    assert not r.grows_after_release(1.0 - 3.0 * 0.25 - 1e-9, 1.0, 0.25)  # a fall is no growth
    assert r.grows_after_release(3.0, 1.0, 0.25) and not r.grows_after_release(3.0, 2.5, 0.25)  # a difference, not a ratio
    # settled: back within 10 % of the peak deviation above the level before the push
    t = np.arange(0.0, 2.0, 0.25)
    e = np.array([0.0, 5.0, 10.0, 3.0, 2.0 + 1e-9, 2.0, 1.0, 1.0])
    assert r.settle_time(t, e, 0.5, base=1.0, peak=11.0) == pytest.approx(0.75)  # e = 2.0 at t = 1.25
    assert r.settle_time(t, e, 0.5, base=0.0, peak=11.0) == pytest.approx(1.0)  # e = 1.0 <= 1.1 at t = 1.5
    assert r.settle_time(t, e, 0.5, base=0.0, peak=1.0) == math.inf
    assert r.settle_time(t, e, 0.25, base=0.0, peak=60.0) == 0.0  # already settled at the release tick itself
    # Exp. 2 reads the last half of its window
    w = r.read_window(np.arange(0.0, 4.0, 0.5), 1.0, 3.0)
    assert np.flatnonzero(w).tolist() == [4, 5]
    assert r.residue(2.0, 1.5) == pytest.approx(math.exp(-3.0))
    band = r.stiffness_band([1e-3, 2e-3], [1e-4, 0.0], [3.0, 4.0], 0.01)
    np.testing.assert_allclose(band, [1e-3 + 3e-4 + 0.05, 2e-3 + 0.05])
    assert r.coriolis_share([0.1, -0.3], [10.0, 10.0]) == pytest.approx(0.03)
    assert r.coriolis_share([], []) == 0.0
    assert r.decided([True, True]) is True and r.decided([False, False]) is False and r.decided([True, False]) is None


def test_exp3_observer_against_its_theory():
    err = np.full((3, 2, 7), 0.05)
    fr = np.full((3, 2, 7), 0.05)
    un = np.full((3, 2, 7), 0.002)
    allowed = np.full((3, 2, 7), 0.002)
    res = v.exp3_observer(K3, err, un, allowed, fr, 25.0)
    assert status(res) == "holds" and not res.paper_claim and "gain 25 1/s" in res.claim
    u = un.copy()
    u[0, 1, 6] += 1e-9  # the zero-stiffness run counts like the others
    assert status(v.exp3_observer(K3, err, u, allowed, fr, 25.0)) == "does not hold"
    below = un.copy()
    below[1, 0, 3] = 0.001  # strictly inside is inside too
    assert status(v.exp3_observer(K3, err, below, allowed, fr, 25.0)) == "holds"


# theory -----------------------------------------------------------------------------------


def test_theory_decay_richardson():
    a = 2.0**-7
    # first-order discretization: r(dt) = 10 - 2a, r(dt/2) = 10 - a extrapolates to 10 exactly
    ok = v.theory_decay(5.0, (1e-4, 5e-5), (10 - 2 * a, 10 - a), (0.0026, 0.0013))
    assert status(ok) == "holds"
    # extrapolation off by more than |r2 - r1|
    bad = v.theory_decay(5.0, (1e-4, 5e-5), (10 - 5 * a, 10 - 4 * a), (0.0026, 0.0013))
    assert status(bad) == "does not hold"
    # off by exactly |r2 - r1| (r1 = 10 - 1.5 a): below and above 2 alpha
    edge = v.theory_decay(5.0, (1e-4, 5e-5), (10 - 1.5 * a, 10 - a), (0.0026, 0.0013))
    assert status(edge) == "holds"
    assert status(v.theory_decay(5.0, (1e-4, 5e-5), (10 - 1.5 * a + 2.0**-30, 10 - a), (0.0026, 0.0013))) == "does not hold"
    assert status(v.theory_decay(5.0, (1e-4, 5e-5), (10 + 1.5 * a, 10 + a), (0.0026, 0.0013))) == "holds"
    below = v.theory_decay(5.0, (1e-4, 5e-5), (10 - 3 * a, 10 - 1.75 * a), (0.0026, 0.0013))  # extrapolated 10 - a/2
    assert status(below) == "holds"
    # a rate that falls with dt far from 2 alpha
    assert status(v.theory_decay(5.0, (1e-4, 5e-5), (10 - 4 * a, 10 - 5 * a), (0.0026, 0.0013))) == "does not hold"
    # the deviation does not shrink with dt, or grows
    assert status(v.theory_decay(5.0, (1e-4, 5e-5), (10 - 2 * a, 10 - a), (0.0013, 0.0013))) == "does not hold"
    assert status(v.theory_decay(5.0, (1e-4, 5e-5), (10 - 2 * a, 10 - a), (0.0013, 0.0026))) == "does not hold"


def test_theory_gamma_vectors_not_norms():
    pred = np.array([[0.0, 2.0**-8, 0.0, 2.0**-9], [0.0, 2.0**-6, 0.0, 2.0**-7]])
    tol = np.full((2, 4), 2.0**-16)
    assert status(v.theory_gamma([-0.5, -0.9], pred + tol, pred, tol)) == "holds"
    # same norm, wrong direction: the components swap
    swapped = pred[:, [0, 3, 2, 1]]
    assert np.allclose(np.linalg.norm(swapped, axis=1), np.linalg.norm(pred, axis=1))
    assert status(v.theory_gamma([-0.5, -0.9], swapped, pred, tol)) == "does not hold"
    d = pred.copy()
    d[1, 3] += 2.0**-16 + 2.0**-40
    assert status(v.theory_gamma([-0.5, -0.9], d, pred, tol)) == "does not hold"


def test_theory_gamma_boundary_halfway_between_bounded_and_linear():
    lin = 3.0  # halfway: 2.0
    assert status(v.theory_gamma_boundary(-1.0, 2.0, lin)) == "holds"
    assert status(v.theory_gamma_boundary(-1.0, 2.0 - EPS, lin)) == "does not hold"
    lin = 2.0
    assert status(v.theory_gamma_boundary(-1.0, 2.1, lin)) == "holds"
    assert status(v.theory_gamma_boundary(-1.0, 1.0, lin)) == "does not hold"


# task space ------------------------------------------------------------------------------


def test_task_rules():
    st = (500.0, 5000.0)
    pred = np.full((2, 2, 3), 0.001)
    band = np.full((2, 2, 3), 0.0005)
    fin = np.ones((2, 2), bool)
    res = v.task_tracks(st, fin, pred + band, pred, band)
    assert status(res) == "holds" and not res.paper_claim
    over = pred + band
    over[1, 1, 2] += 1e-9
    assert status(v.task_tracks(st, fin, over, pred, band)) == "does not hold"
    f = fin.copy()
    f[0, 0] = False
    assert status(v.task_tracks(st, f, pred, pred, band)) == "does not hold"
    rms = np.array([[0.003, 0.0031], [0.0009, 0.001]])
    assert status(v.task_stiffer(st, rms)) == "holds"
    touch = rms.copy()
    touch[1, 1] = 0.0031  # on seed 2 the stiff K_x equals the soft one
    assert status(v.task_stiffer(st, touch)) == "does not hold"
    assert status(v.task_stiffer(st[::-1], rms[::-1])) == "holds"


def test_verdict_records():
    x = v.exp1_delay(11.7, 100, 1.13, 1)
    d = x.to_dict()
    assert d["status"] == "finding" and d["kind"] == "finding" and d["key"] == "exp1.delay" and d["paper_claim"] is False
    assert v.table([x]) == [d]
    kinds = {v.Verdict("a", "", "", "", True, "").kind, v.Verdict("a", "", "", "", False, "", paper_claim=False).kind,
             v.Verdict("a", "", "", "", True, "", identity=True).kind, v.judged("a", "", "", "", None, "").kind}
    assert kinds == {"claim", "check", "identity"}
    i = v.judged("a", "", "", "", None, "")
    assert (i.status, i.to_dict()["status"]) == ("inconclusive", "inconclusive")


# the plants: sampled-data stability and the elastic plant's motor side ------------------------


def test_paper_gains_stable_needs_every_radius_below_one_and_every_run_finished():
    cases = ("Exp. 1 k = 0", "Exp. 1 k = 100", "Exp. 3 k = 0")
    ok = v.stability_paper_gains("elastic", cases, [0.99, 1.0 - EPS, 0.5], [True, True], 1)
    assert status(ok) == "holds" and "1.00000 (Exp. 1 k = 100)" in ok.measured
    assert status(v.stability_paper_gains("elastic", cases, [0.99, 1.0, 0.5], [True, True], 1)) == "does not hold"
    assert status(v.stability_paper_gains("elastic", cases, [0.99, 0.9, 0.5], [True, False], 1)) == "does not hold"
    assert "0 of 1 simulated runs" in v.stability_paper_gains("rigid", cases, [8.7, 8.5, 3.6], [False], 1).measured


def test_motor_side_deflection_within_its_band_and_told_from_the_series_spring():
    # K_eff = 1950, K_J = 15000 Nm/rad, tau = 10 Nm: link 5.13 mrad, motor (1/1950 - 1/15000) tau
    K_eff, K_J, tau = 1950.0, 15000.0, 10.0
    pred = np.full((1, 2, 7), tau / K_eff - tau / K_J)
    series = np.full((1, 2, 7), tau / K_eff + tau / K_J)
    band = np.full((1, 2, 7), 1e-5)
    assert status(v.exp3_motor_side([100.0], pred + 1e-5 - EPS, pred, band, series)) == "holds"
    assert status(v.exp3_motor_side([100.0], pred - 1e-5 - EPS, pred, band, series)) == "does not hold"
    # a plant whose motor deflects like the series spring fails the elastic prediction
    bad = v.exp3_motor_side([100.0], series, pred, band, series)
    assert status(bad) == "does not hold" and "series spring (K_eff^-1 + K_J^-1) tau: 0.0 %" in bad.measured


# the velocity study (gtc.paper.velocity) ---------------------------------------------------------


def test_lower_in_names_the_negative_k_below_slc():
    k = [-30.0, -25.0, -15.0, 0.0]
    x = np.array([[1.0, 1.1], [0.5, 0.6], [0.9, 1.0 + EPS], [1.0, 1.1]])
    assert v.rules.lower_in(k, x, 30.0) == [-25.0]  # -30 is not -Omega < k < 0; -15 touches SLC's interval
    x[2, 1] = 1.0 - EPS
    assert v.rules.lower_in(k, x, 30.0) == [-25.0, -15.0]
    assert v.rules.lower_in([0.0, -15.0], [[1.0, 1.1], [2.0, 2.1]], 30.0) == []  # SLC first, -15 above it


def test_velocity_study_verdict_catches_a_planted_reproduction():
    from gtc.paper.velocity import K_VALUES, velocity_verdict

    labels = ("elastic baseline", "true velocity", "delay 2 ticks")
    # (variants, k = -25, -15, 0, seeds): negative K above SLC everywhere, as simulated
    rq = np.array([[[0.031, 0.032], [0.013, 0.014], [0.008, 0.009]]] * 3)
    rqm = rq * 1.5
    fin = np.ones(rq.shape, bool)
    none = velocity_verdict(labels, K_VALUES, rq, rqm, fin, 30.0)
    assert status(none) == "does not hold" and none.measured.startswith("none of them")
    # planted: the measured velocity error of one variant is lower for every negative K
    planted = rqm.copy()
    planted[2, :2] = [[0.004, 0.005], [0.006, 0.007]]
    caught = velocity_verdict(labels, K_VALUES, rq, planted, fin, 30.0)
    assert status(caught) == "holds" and "delay 2 ticks (measured velocity)" in caught.measured
    # only one negative K lower: named, but the claim (every negative K) is not reproduced
    half = rqm.copy()
    half[1, 1] = [0.004, 0.005]
    partial = velocity_verdict(labels, K_VALUES, rq, half, fin, 30.0)
    assert status(partial) == "does not hold" and "true velocity (measured: k = -15)" in partial.measured
    # a variant with a run that did not finish does not count
    stopped = fin.copy()
    stopped[2, 2, 0] = False
    assert status(velocity_verdict(labels, K_VALUES, rq, planted, stopped, 30.0)) == "does not hold"


def _sweep_rows(values_by_set: dict, diverged=()):
    """Rows as gtc sweep writes them: every parameter of PARAMS (NaN when unused), the
    metrics, diverged/error; values_by_set {(delay_ticks, stiffness_scale): {k: rms_qd}}."""
    from gtc.analysis.sweep import PARAMS

    rows = []
    for (delay, stiff), per_k in values_by_set.items():
        for k, rq in per_k.items():
            r = {p: math.nan for p in PARAMS}
            r.update(k=k, delay_ticks=delay, stiffness_scale=stiff, rms_qd_err=rq,
                     diverged=(delay, stiff, k) in diverged, error="")
            rows.append(r)
    return rows


def test_sweep_claim_groups_by_every_parameter_but_k():
    from gtc.paper.velocity import sweep_claim

    # set (1, 1.0): SLC 0.030, negative k above -> not reproduced; set (2, 0.5): both below -> reproduced;
    # set (0, 2.0): only k = -25 below -> not reproduced (every negative k must be below)
    values = {(1.0, 1.0): {-25.0: 0.045, -15.0: 0.031, 0.0: 0.030},
              (2.0, 0.5): {-25.0: 0.0299, -15.0: 0.0250, 0.0: 0.030},
              (0.0, 2.0): {-25.0: 0.020, -15.0: 0.0301, 0.0: 0.030}}
    res = sweep_claim(_sweep_rows(values))
    assert res.groups == 3 and res.incomplete == 0
    assert res.reproduce == [{"delay_ticks": 2.0, "stiffness_scale": 0.5}]
    assert res.answer.startswith("1 of 3 parameter sets reproduce the claim")
    assert res.ratio_range == pytest.approx((0.020 / 0.030, 0.045 / 0.030))
    # equal is not lower; a set with a diverged run is not judged
    values[(2.0, 0.5)][-25.0] = 0.030
    assert sweep_claim(_sweep_rows(values)).reproduce == []
    values[(2.0, 0.5)][-25.0] = 0.0299
    res = sweep_claim(_sweep_rows(values, diverged={(2.0, 0.5, -15.0)}))
    assert res.reproduce == [] and res.incomplete == 1
    assert res.answer.startswith("none of the 3 parameter sets reproduces the claim") and "1 sets with a run" in res.answer
    # k = -30 = -Omega is not one of the paper's negative parameterizations; no SLC, no group
    values = {(1.0, 1.0): {-30.0: 0.01, -15.0: 0.02, 0.0: 0.03}, (2.0, 1.0): {-15.0: 0.01, -25.0: 0.02}}
    res = sweep_claim(_sweep_rows(values))
    assert res.groups == 1 and res.reproduce == [{"delay_ticks": 1.0, "stiffness_scale": 1.0}]



def test_lower_in_compares_with_slc_wherever_it_stands():
    # SLC (k = 0) after the negative k and after a positive one: only -25 lies below it
    k = [10.0, -25.0, -15.0, 0.0]
    x = [[0.5], [1.0], [3.0], [2.0]]
    assert v.rules.lower_in(k, x, 30.0) == [-25.0]


def test_stable_sampled_needs_every_radius_below_one():
    assert v.rules.stable_sampled([0.99, 0.5], [True, True])
    assert not v.rules.stable_sampled([0.99, 1.2], [True, True])  # above 1: growing
    assert not v.rules.stable_sampled([0.99, 1.0], [True])  # on the boundary: not decaying
    assert not v.rules.stable_sampled([0.5], [True, False])  # a run diverged
