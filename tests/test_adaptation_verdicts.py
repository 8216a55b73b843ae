"""The decision rules of the report's "Adaptation" section (gtc.paper.rules, the
adaptation block; the verdicts of gtc.paper.adaptation) on planted data just
either side of each threshold: one side holds, the other does not. `make
mutation` runs these tests with tests/test_verdicts.py against mutants of the
rules."""

from __future__ import annotations

import dataclasses

import math

import numpy as np
import pytest

from gtc.paper import rules

EPS = 1e-9


# (i) the sag -----------------------------------------------------------------------------------


def test_sag_removed_is_nearer_the_no_mismatch_hold_seed_by_seed():
    # binary fractions: halfway is exact
    unadapted, exact = np.array([0.5, 0.625]), np.array([0.0, 0.125])
    halfway = np.array([0.25, 0.375])
    assert rules.sag_removed([[0.005, 0.006], [0.004, 0.005]], unadapted, exact)
    assert rules.sag_removed([halfway, halfway - EPS], unadapted, exact)  # at halfway: nearer neither, counts as removed
    assert not rules.sag_removed([halfway + [EPS, 0.0], [0.0, 0.0]], unadapted, exact)  # one seed of one law past halfway
    assert not rules.sag_removed([[0.0, 0.0], halfway + [0.0, EPS]], unadapted, exact)  # the other law
    # paired by seed: seed 2's sag is allowed more than seed 1's halfway
    assert rules.sag_removed([[0.25, 0.375]], unadapted, exact)
    assert not rules.sag_removed([[0.375, 0.25]], unadapted, exact)
    # a single law as (seeds,)
    assert rules.sag_removed([0.1, 0.1], unadapted, exact)


def test_sag_removed_needs_a_sag_to_remove():
    # the mismatched hold no worse than the exact one: nothing to remove
    assert not rules.sag_removed([[0.0, 0.0]], [0.01, 0.02], [0.01, 0.02])
    assert not rules.sag_removed([[0.0, 0.0]], [0.01, 0.03], [0.01 + EPS, 0.02])
    assert rules.sag_removed([[0.0, 0.0]], [0.01 + EPS, 0.03], [0.01, 0.02])


# (ii) the payload ------------------------------------------------------------------------------


def test_below_every_seed_needs_disjoint_intervals_for_every_law():
    gtc = np.array([15.0, 15.2])
    assert rules.below_every_seed([[3.3, 3.4], [4.5, 4.6]], gtc)
    assert not rules.below_every_seed([[3.3, 15.0], [4.5, 4.6]], gtc)  # touching the GTC's lowest seed
    assert rules.below_every_seed([[3.3, 15.0 - EPS], [4.5, 4.6]], gtc)
    assert not rules.below_every_seed([[3.3, 3.4], [4.5, 16.0]], gtc)  # the second law
    assert not rules.below_every_seed([[20.0, 21.0], [4.5, 4.6]], gtc)  # the first law above
    assert rules.below_every_seed([3.0, 4.0], gtc)  # one law as (seeds,)


def test_estimate_nearer_truth_within_half_the_initial_error():
    true, start = 2.6, 0.6  # half the initial error: 1.0
    assert rules.estimate_nearer_truth([[2.7, 2.8], [2.9, 3.0]], start, true)
    assert rules.estimate_nearer_truth([[true + 1.0 - EPS, true - 1.0 + EPS]], start, true)
    assert not rules.estimate_nearer_truth([[true + 1.0 + EPS, 2.6]], start, true)  # overshoot past half
    assert not rules.estimate_nearer_truth([[2.6, true - 1.0 - EPS]], start, true)  # not learnt far enough
    assert not rules.estimate_nearer_truth([[2.6, 2.6], [0.6, 2.6]], start, true)  # one law did not learn
    # exactly half the initial error (binary fractions): learnt
    assert rules.estimate_nearer_truth([[3.5, 1.5]], 0.5, 2.5)
    # nothing to learn when the start is the truth
    assert not rules.estimate_nearer_truth([[2.6]], 2.6, 2.6)
    # a small initial error counts as much as a large one (no absolute floor on the gap)
    assert rules.estimate_nearer_truth([[2.1]], 1.5, 2.0)


# (iii) the K sweep ------------------------------------------------------------------------------


K = [-30.0, 0.0, 10.0, 100.0]
FALLING = np.array([[5.0, 5.1], [3.0, 3.1], [2.0, 2.1], [1.0, 1.1]])


def test_every_law_falls():
    assert rules.every_law_falls(K, [FALLING, FALLING * 0.7])
    second = FALLING.copy()
    second[2] = [3.1, 3.2]  # k = 10 not below k = 0 for the second law
    assert not rules.every_law_falls(K, [FALLING, second])
    touching = FALLING.copy()
    touching[3, 1] = 2.1  # on seed 2 k = 100 equals k = 10 (seed by seed: rules.paired_above)
    assert not rules.every_law_falls(K, [touching, FALLING])
    touching[3, 1] = 2.1 - 1e-9
    assert rules.every_law_falls(K, [touching, FALLING])
    # the order of k does not matter
    assert rules.every_law_falls(K[::-1], [FALLING[::-1]])


def test_every_law_unchanged_next_to_the_position_change():
    # the position falls by e^2 on every seed: the margin is a factor e^0.2 for every law
    q = np.array([[1.0, 2.0], [0.5, 1.0], [math.exp(-2.0), 2 * math.exp(-2.0)]])
    m = math.exp(rules.EQUIVALENCE_SHARE * 2.0)
    flat = np.array([[1.0, 1.0], [1.0, 1.0], [m * (1 - 1e-9), m * (1 - 1e-9)]])
    changed = flat.copy()
    changed[2] = m * (1 + 1e-9)
    straddle = flat.copy()
    straddle[2, 1] = m * (1 + 1e-9)
    assert rules.every_law_unchanged_next_to([flat, flat], [q, q]) is True
    assert rules.every_law_unchanged_next_to([flat, changed], [q, q]) is False
    assert rules.every_law_unchanged_next_to([flat, straddle], [q, q]) is None
    assert rules.every_law_unchanged_next_to([straddle, changed], [q, q]) is False  # one law changed decides
    assert rules.every_law_unchanged_next_to([straddle, straddle], [q, q]) is None


def test_lower_at_every_certified_k_skips_zero_stiffness_only():
    Omega = 30.0
    gtc = np.array([[600.0, 601.0], [5.0, 5.1], [3.9, 4.0], [1.2, 1.3]])
    adaptive = np.array([[[2000.0, 3000.0], [3.7, 3.8], [2.8, 2.9], [0.9, 1.0]],
                         [[10.0, 20.0], [4.0, 4.1], [3.0, 3.1], [1.0, 1.1]]])
    assert rules.lower_at_every_certified_k(K, adaptive, gtc, Omega)  # k = -30 = -Omega is not judged
    bad = adaptive.copy()
    bad[1, 3] = [1.0, 1.2]  # k = 100: the natural law touches the GTC's lowest seed
    assert not rules.lower_at_every_certified_k(K, bad, gtc, Omega)
    bad = adaptive.copy()
    bad[0, 1] = [3.7, 5.0]  # k = 0, first law
    assert not rules.lower_at_every_certified_k(K, bad, gtc, Omega)
    # a k just above -Omega is judged
    assert not rules.lower_at_every_certified_k([-30.0 + EPS, 0.0, 10.0, 100.0], adaptive, gtc, Omega)
    # nothing certified: nothing shown
    assert not rules.lower_at_every_certified_k([-30.0, -40.0], adaptive[:, :2], gtc[:2], Omega)


def test_every_law_certified_stable():
    Omega = 30.0
    k = [-30.0, 0.0, 100.0]
    bounded = np.array([[1.0, 1.1, 1.0], [1.05, 1.0, 1.1]])  # (seeds, periods)
    drifting = np.array([[1.0, 2.0, 3.0], [1.1, 2.1, 3.1]])
    finished = np.ones((2, 3, 2), bool)
    pq = np.array([[bounded] * 3] * 2)
    assert rules.every_law_certified_stable(k, finished, pq, pq, Omega)
    # k = -Omega may drift or stop: it has no certificate
    f = finished.copy()
    f[1, 0, 0] = False
    p = pq.copy()
    p[0, 0] = drifting
    assert rules.every_law_certified_stable(k, f, p, p, Omega)
    # a certified run that stopped, for either law
    f = finished.copy()
    f[1, 2, 1] = False
    assert not rules.every_law_certified_stable(k, f, pq, pq, Omega)
    # a drift of the velocity error alone, second law
    p = pq.copy()
    p[1, 1] = drifting
    assert not rules.every_law_certified_stable(k, finished, pq, p, Omega)
    assert not rules.every_law_certified_stable(k, finished, p, pq, Omega)


# the verdicts: the rules applied to the section's numbers, and the text from them ---------------


def _planted(**changes):
    """An Adaptation record with planted numbers (2 seeds, 2 windows, k = -30, 0, 100)."""
    from gtc.paper.adaptation import PAYLOAD, Adaptation

    S, W = 2, 2
    k = (-30.0, 0.0, 100.0)
    fields = dict(
        seeds=(1, 2), sag_unadapted=np.array([0.48, 0.48]), sag_adaptive=np.array([[0.006, 0.006], [0.005, 0.005]]),
        sag_exact=np.array([1e-4, 1e-4]), sag_nonphysical=np.array([[1.0, 1.0], [0.0, 0.0]]), sag_results=(),
        gravity_mismatch=0.102, payload=PAYLOAD, payload_k=10.0, windows=((0.0, 5.0), (5.0, 10.0)),
        payload_rms_q=np.array([[[15.0, 15.2]] * S, [[9.0, 3.4]] * S, [[5.5, 4.5]] * S]) * 1e-3,
        payload_rms_qd=np.array([[[33.0, 23.5]] * S, [[33.0, 30.0]] * S, [[36.0, 22.5]] * S]) * 1e-3,
        payload_finished=np.ones((3, S), bool), mass_true=2.609, mass_initial=0.65,
        mass_estimate=np.array([[[2.0, 2.7]] * S, [[2.5, 2.9]] * S]), com_true=np.array([0.0, 0.0, 0.05]),
        payload_nonphysical=np.array([[0.9, 0.9], [0.0, 0.0]]), payload_results=(), payload_offset=60, k_values=k,
        sweep_rms_q=np.array([[[2.6, 2.8], [3.9, 4.0], [1.0, 1.01]], [[0.7, 1.8], [3.7, 3.72], [0.95, 0.96]]]),
        sweep_rms_qd=np.array([[[9.0, 9.5], [35.0, 35.1], [45.0, 45.5]], [[5.0, 5.1], [28.4, 28.5], [36.9, 37.0]]]),
        sweep_finished=np.ones((2, 3, S), bool), sweep_per_period_q=np.ones((2, 3, S, 3)) + np.arange(3) * [[0.01], [0.0]],
        sweep_per_period_qd=np.ones((2, 3, S, 3)), gtc_rms_q=np.array([[0.43, 0.44], [5.17, 5.18], [1.2, 1.21]]),
        gtc_rms_qd=np.array([[4.0, 4.1], [28.4, 28.5], [36.8, 37.0]]), Omega=30.0, period=5.0, elapsed=1.0)
    fields.update(changes)
    assert set(fields) == {f.name for f in dataclasses.fields(Adaptation)}
    return Adaptation(**fields)


def _statuses(a):
    from gtc.paper.adaptation import verdicts

    return {v.key: v for v in verdicts(a)}


def test_the_section_verdicts_follow_the_planted_numbers():
    v = _statuses(_planted())
    assert {k: x.status for k, x in v.items()} == {
        "adapt.sag": "holds", "adapt.payload_position": "holds", "adapt.payload_velocity": "does not hold",
        "adapt.payload_mass": "holds", "adapt.sweep_stable": "holds", "adapt.sweep_position_falls": "does not hold",
        "adapt.sweep_velocity_unchanged": "does not hold", "adapt.sweep_position_lower": "holds",
        "adapt.sweep_velocity_lower": "does not hold"}
    assert all(not x.paper_claim and x.rule and x.measured for x in v.values())
    # the numbers in the text are the planted ones
    assert "0.480 rad without adaptation" in v["adapt.sag"].measured and "10.2 %" in v["adapt.sag"].measured
    assert "error +0.091" in v["adapt.payload_mass"].measured and "start 0.650 kg" in v["adapt.payload_mass"].measured
    assert "100: 0.79" in v["adapt.sweep_position_lower"].measured


def test_the_section_verdicts_turn_with_the_data():
    base = _planted()
    # (i): the gradient law's sag past halfway on one seed
    v = _statuses(dataclasses.replace(base, sag_adaptive=np.array([[0.006, 0.25], [0.005, 0.005]])))
    assert v["adapt.sag"].status == "does not hold"
    # (ii): the natural law's last-window velocity below the GTC's, the gradient's too
    qd = base.payload_rms_qd.copy()
    qd[1, :, -1] = 0.020
    assert _statuses(dataclasses.replace(base, payload_rms_qd=qd))["adapt.payload_velocity"].status == "holds"
    # (ii): the last-window position of one law touches the GTC's
    q = base.payload_rms_q.copy()
    q[2, 1, -1] = q[0, :, -1].min()
    assert _statuses(dataclasses.replace(base, payload_rms_q=q))["adapt.payload_position"].status == "does not hold"
    # (ii): an estimate that stayed near its start; the verdict reads the last window
    m = base.mass_estimate.copy()
    m[0, 0, -1] = 1.0
    assert _statuses(dataclasses.replace(base, mass_estimate=m))["adapt.payload_mass"].status == "does not hold"
    m = base.mass_estimate.copy()
    m[:, :, 0] = 0.65
    assert _statuses(dataclasses.replace(base, mass_estimate=m))["adapt.payload_mass"].status == "holds"
    # (iii): a certified run that stopped
    f = base.sweep_finished.copy()
    f[0, 2, 0] = False
    assert _statuses(dataclasses.replace(base, sweep_finished=f))["adapt.sweep_stable"].status == "does not hold"
    # (iii): falling for both laws once the natural law's k = -30 is above k = 0
    sq = base.sweep_rms_q.copy()
    sq[:, 0] = [4.5, 4.6]
    assert _statuses(dataclasses.replace(base, sweep_rms_q=sq))["adapt.sweep_position_falls"].status == "holds"
    # (iii): the velocity unchanged when every k >= 0 shares a value, for both laws
    sqd = base.sweep_rms_qd.copy()
    sqd[:, 1:] = [[30.0, 31.0], [30.5, 32.0]]
    v = _statuses(dataclasses.replace(base, sweep_rms_qd=sqd))
    assert v["adapt.sweep_velocity_unchanged"].status == "holds"
    # (iii): the position no longer lower at k = 100 for the gradient law
    sq = base.sweep_rms_q.copy()
    sq[0, 2] = [1.2, 1.3]
    assert _statuses(dataclasses.replace(base, sweep_rms_q=sq))["adapt.sweep_position_lower"].status == "does not hold"
    # (iii): velocity lower at every certified k once both laws are below the GTC there
    sqd = base.sweep_rms_qd.copy()
    sqd[:, 1:] = base.gtc_rms_qd[1:].min(axis=1)[:, None] - 1.0
    assert _statuses(dataclasses.replace(base, sweep_rms_qd=sqd))["adapt.sweep_velocity_lower"].status == "holds"


def test_lower_at_every_certified_k_judges_every_law_whatever_the_seed_count():
    # one seed, two laws: the second law alone is not lower at k = 10 (the laws are the first
    # axis; neither the seed nor the k count decides how many are judged)
    gtc = np.array([[5.0], [4.0], [3.0]])
    adaptive = np.array([[[3.0], [2.0], [1.0]], [[3.0], [4.5], [1.0]]])
    assert not rules.lower_at_every_certified_k([0.0, 10.0, 30.0], adaptive, gtc, 30.0)
    assert rules.lower_at_every_certified_k([0.0, 10.0, 30.0], adaptive[:1], gtc, 30.0)
