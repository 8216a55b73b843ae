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


def test_common_value_of_intervals():
    assert v.common_value([[1.0, 2.0], [2.0, 3.0]])  # they share 2.0
    assert not v.common_value([[1.0, 2.0], [2.0 + EPS, 3.0]])
    assert v.common_value([[1.0, 3.0], [1.5, 2.0], [1.9, 5.0]])
    assert not v.common_value([[1.0, 3.0], [1.5, 2.0], [2.1, 5.0]])


def test_grows_every_period_and_its_false_alarm_rate():
    up = np.array([[1.0, 2.0, 3.0], [1.1, 2.1, 3.1]])
    assert v.grows_every_period(up)
    flat_step = up.copy()
    flat_step[0, 2] = 2.1  # the last period touches the one before: not above
    assert not v.grows_every_period(flat_step)
    assert not v.grows_every_period([[1.0]])  # one period: nothing to compare
    assert v.grows_every_period([[1.0, 2.0], [1.1, 2.1]])  # two periods: one step
    assert not v.grows_every_period([[1.0], [2.0]])  # one period, two seeds
    assert v.false_alarm_rate(3, 5) == pytest.approx(20.0 ** -4)
    assert v.false_alarm_rate(2, 4) == pytest.approx(6.0 ** -3)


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


def test_position_falls_strictly_beyond_the_spread():
    rq = np.array([[0.5, 0.6], [0.03, 0.031], [0.005, 0.0051], [0.004, 0.0041], [0.001, 0.0011]])
    assert status(v.exp1_position_falls(K, rq)) == "holds"
    touching = rq.copy()
    touching[3, 1] = rq[2, 0]  # the k = 10 interval reaches the k = 0 one
    assert status(v.exp1_position_falls(K, touching)) == "does not hold"
    # order of k given does not matter
    assert status(v.exp1_position_falls(K[::-1], rq[::-1])) == "holds"
    rising = rq.copy()
    rising[-1] = [0.01, 0.011]
    assert status(v.exp1_position_falls(K, rising)) == "does not hold"


def test_velocity_unchanged_means_a_common_value():
    k = [0.0, 10.0, 100.0]
    free = np.array([0.009, 0.007, 0.003])
    part = np.full((3, 2), 0.02)
    share = np.array([[0.028, 0.029], [0.029, 0.030], [0.029, 0.031]])  # all contain 0.029
    res = v.exp1_velocity_unchanged(k, share, free, part)
    assert status(res) == "holds"
    assert "falls 0.33x" in res.measured  # the noise-free trend is reported
    apart = share.copy()
    apart[2] = [0.029 + EPS, 0.031]
    assert status(v.exp1_velocity_unchanged(k, apart, free, part)) == "does not hold"
    rising = np.array([[0.028, 0.0285], [0.029, 0.030], [0.036, 0.037]])
    res = v.exp1_velocity_unchanged(k, rising, free, part)
    assert status(res) == "does not hold" and "rises" in res.measured


def test_negative_k_rules_compare_with_slc_beyond_the_spread():
    k = np.array(K)
    rq = np.array([[0.5, 0.5], [0.03, 0.031], [0.005, 0.006], [0.004, 0.004], [0.001, 0.001]])
    rqd = np.array([[0.1, 0.1], [0.02, 0.021], [0.03, 0.031], [0.03, 0.03], [0.03, 0.03]])
    pos, vel = v.exp1_negative_k(k, rq, rqd, Omega=30.0)
    assert (status(pos), status(vel)) == ("holds", "holds")
    assert "-30" not in pos.measured  # the zero-stiffness boundary is judged apart
    rq2, rqd2 = rq.copy(), rqd.copy()
    rq2[1, 0] = rq[2, 1]  # negative k touches SLC
    rqd2[1, 1] = rqd[2, 0]
    pos, vel = v.exp1_negative_k(k, rq2, rqd2, Omega=30.0)
    assert (status(pos), status(vel)) == ("does not hold", "does not hold")
    rq3, rqd3 = rq.copy(), rqd.copy()
    rq3[1, 0] = rq[2, 1] + EPS
    rqd3[1, 1] = rqd[2, 0] - EPS
    pos, vel = v.exp1_negative_k(k, rq3, rqd3, Omega=30.0)
    assert (status(pos), status(vel)) == ("holds", "holds")
    # k in any order; k below -Omega (negative stiffness) is not part of the comparison
    # (the k = 100 values are planted so that only SLC can be the reference)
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
    assert status(out["exp1.stable"]) == "holds"
    assert status(out["exp1.zero_stiffness_position"]) == "does not hold"
    assert status(out["exp1.zero_stiffness_velocity"]) == "holds"
    # a certified parameterization that drifts, or a run that did not finish, breaks the claim
    pq, pqd = _periods(drift_zero=False, drift_cert=True)
    out = {x.key: x for x in v.exp1_stability(K, finished, pq, pqd, Omega=30.0, period=5.0)}
    assert status(out["exp1.stable"]) == "does not hold"
    assert status(out["exp1.zero_stiffness_position"]) == "holds"
    pq, pqd = _periods(drift_zero=False)
    stopped = finished.copy()
    stopped[3, 1] = False
    out = {x.key: x for x in v.exp1_stability(K, stopped, pq, pqd, Omega=30.0, period=5.0)}
    assert status(out["exp1.stable"]) == "does not hold"
    stopped = finished.copy()
    stopped[0, 0] = False  # the zero-stiffness run stopped
    out = {x.key: x for x in v.exp1_stability(K, stopped, pq, pqd, Omega=30.0, period=5.0)}
    assert status(out["exp1.stable"]) == "holds"
    assert status(out["exp1.zero_stiffness_position"]) == "does not hold"
    assert status(out["exp1.zero_stiffness_velocity"]) == "does not hold"
    pq, pqd = _periods(drift_zero=False)
    pqd[0] = np.array([[1.0, 2.0, 3.0, 4.0]] * 3) + 0.001 * np.arange(3)[:, None]
    out = {x.key: x for x in v.exp1_stability(K, finished, pq, pqd, Omega=30.0, period=5.0)}
    assert status(out["exp1.zero_stiffness_velocity"]) == "does not hold"
    assert status(out["exp1.zero_stiffness_position"]) == "holds"


def test_findings_are_not_judged():
    lin = np.array([[1.0, 2.0, 3.0], [1.1, 2.1, 3.1]])
    f = v.exp1_zero_stiffness_exact_model(lin, 5.0)
    assert f.status == "finding" and not f.paper_claim and "; drifts" in f.measured
    f = v.exp1_zero_stiffness_exact_model(np.ones((2, 3)), 5.0)
    assert f.status == "finding" and "no drift" in f.measured
    d = v.exp1_delay(11.7, 100, 1.13, 1)
    assert d.status == "finding" and not d.paper_claim and "1.130" in d.measured
    s = v.exp3_sag(0.48, 0.102)
    assert s.status == "finding" and "10.2 %" in s.measured and "0.48 rad" in s.measured


# experiment 2 ----------------------------------------------------------------------------


def test_exp2_paper_way_within_the_ordinary_tracking_error():
    # dyadic numbers, so that "exactly at the threshold" is exact in floating point
    pred = np.array([2.0**-6, 2.0**-8])
    ordinary = np.array([[2.0**-8, 2.0**-9], [2.0**-10, 2.0**-10]])
    measured = pred[:, None] - np.array([[2.0**-8, 2.0**-10], [2.0**-10, 0.0]])  # deviations up to the ordinary error
    assert status(v.exp2_deflection_paper_way(("SLC", "GTC"), pred, measured, ordinary)) == "holds"
    worse = measured.copy()
    worse[0, 1] -= 2.0**-10 + 2.0**-30  # each seed against its own ordinary error
    assert status(v.exp2_deflection_paper_way(("SLC", "GTC"), pred, worse, ordinary)) == "does not hold"
    above = pred[:, None] + np.array([[2.0**-8 + 2.0**-30, 0.0], [0.0, 0.0]])  # too large on the other side
    assert status(v.exp2_deflection_paper_way(("SLC", "GTC"), pred, above, ordinary)) == "does not hold"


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
    peak = np.array([[0.7, 0.7], [0.046, 0.0465], [0.01, 0.011]])
    settle = np.array([[math.inf, math.inf], [0.96, 0.97], [0.18, 0.19]])
    smaller, faster = v.exp3_smaller_faster(K3, peak, settle)
    assert (status(smaller), status(faster)) == ("holds", "holds")
    p, s = peak.copy(), settle.copy()
    p[2, 1] = 0.046  # touches SLC
    s[2, 1] = 0.96
    smaller, faster = v.exp3_smaller_faster(K3, p, s)
    assert (status(smaller), status(faster)) == ("does not hold", "does not hold")
    p[2, 1] = 0.046 - EPS
    s[2, 1] = 0.96 - EPS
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
    assert status(res) == "holds" and "identity" in res.note
    d = defl.copy()
    d[1, 0, 2] += 1e-9
    assert status(v.exp3_stiffness("model", k, d, pred, band, identity=True)) == "does not hold"
    d = pred - band
    d[0, 1, 0] -= 1e-9
    res = v.exp3_stiffness("mismatched", k, d, pred, band, identity=False)
    assert status(res) == "does not hold" and res.key == "exp3.stiffness.mismatched" and "mismatched" in res.claim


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
    touch[1, 1] = 0.003
    assert status(v.task_stiffer(st, touch)) == "does not hold"
    assert status(v.task_stiffer(st[::-1], rms[::-1])) == "holds"


def test_verdict_records():
    x = v.exp3_sag(0.4, 0.1)
    d = x.to_dict()
    assert d["status"] == "finding" and d["key"] == "exp3.sag" and d["paper_claim"] is False
    assert v.table([x]) == [d]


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
