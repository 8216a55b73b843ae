"""The benchmark's bookkeeping on synthetic timings: each self-check fires on the
contradictions it exists for and stays quiet on consistent data; the site's
"Measured cost" block and RESULTS.md are the ones the committed results.json gives."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import bookkeeping as bk  # noqa: E402
from paired import alternate  # noqa: E402


def samples(rng, median_ns, rel_noise, rounds=101):
    """Per-round times around a median with multiplicative noise."""
    return list(median_ns * np.exp(rel_noise * rng.standard_normal(rounds)))


def paired(rng, b_ns, ratio, ratio_noise, rounds=101, drift=0.3):
    """A and B of one process: a common machine drift per round (tens of percent, as on a
    shared machine), the ratio a/b around `ratio` with its own small noise."""
    common = np.exp(drift * rng.standard_normal(rounds))
    b = b_ns * common
    a = b * ratio * np.exp(ratio_noise * rng.standard_normal(rounds))
    return list(a), list(b)


CONTAINS = bk.Pair("One call", "GTC tick", "gtc::passivityTorque", contains=True)
DIFFERENCE = bk.Pair("Closed loop", "gtc rollout (Euler)", "mj_step (Euler)", difference=True, target=("<=", 1.0))


def test_percentiles_match_numpy():
    rng = np.random.default_rng(3)
    x = list(rng.uniform(0, 10, 37))
    for p in (0, 10, 25, 50, 75, 90, 100):
        assert bk.percentile(x, p) == pytest.approx(np.percentile(x, p), rel=1e-12)


def test_ratio_is_the_median_of_per_round_ratios_not_of_medians():
    # A is 1.1x B in every round, while the machine's speed halves half-way through
    b = [100.0] * 10 + [200.0] * 11
    a = [1.1 * x for x in b]
    r = bk.row(CONTAINS, "panda", a, b)
    assert r["ratio"]["median"] == pytest.approx(1.1)
    assert r["ratio"]["p75"] - r["ratio"]["p25"] == pytest.approx(0.0, abs=1e-12)
    assert r["difference"]["median"] == pytest.approx(0.1 * 200)
    assert not r["inconsistent"]


def test_consistent_data_raises_no_flag_despite_machine_drift():
    rng = np.random.default_rng(1)
    a, b = paired(rng, 870.0, 1.07, 0.01)  # the tick 7 % above its passivity pass
    assert bk.row(CONTAINS, "panda", a, b)["inconsistent"] == []
    a, b = paired(rng, 1100.0, 2.4, 0.03)  # a clear difference, narrow spread
    r = bk.row(DIFFERENCE, "panda", a, b)
    assert r["inconsistent"] == []
    assert r["target"] == "<= 1: not met"


def test_a_part_slower_than_its_whole_is_inconsistent():
    # the Panda run A: the tick 0.928 us below its own passivity pass 1.564 us
    rng = np.random.default_rng(2)
    a, b = samples(rng, 928.0, 0.01), samples(rng, 1564.0, 0.01)
    r = bk.row(CONTAINS, "panda", a, b)
    assert len(r["inconsistent"]) == 1 and "part slower than its whole" in r["inconsistent"][0]
    assert r["target"] == ""


def test_a_beaten_floor_is_inconsistent_beyond_five_percent_only():
    floor = bk.Pair("Where the time goes", "gtc rollout (RK4)", "floor: GTC tick + 4 FD", contains=True)
    rng = np.random.default_rng(4)
    # the LWR run B: a rollout 1.32x faster than the floor that bounds it
    a, b = paired(rng, 9000.0, 1 / 1.32, 0.01)
    assert bk.row(floor, "lwr4plus", a, b)["inconsistent"]
    # either side of the 5 % tolerance, without noise
    b = [1000.0] * 11
    assert not bk.row(floor, "lwr4plus", [1000.0 / 1.04] * 11, b)["inconsistent"]
    assert bk.row(floor, "lwr4plus", [1000.0 / 1.06] * 11, b)["inconsistent"]


def test_a_spread_wider_than_the_effect_is_inconsistent():
    rng = np.random.default_rng(5)
    # the headline that flipped between runs: a 5 % effect in a 25-75 % spread of about 20 %
    a, b = paired(rng, 2500.0, 1.05, 0.3)
    r = bk.row(DIFFERENCE, "lwr4plus", a, b)
    assert len(r["inconsistent"]) == 1 and "wider than the effect" in r["inconsistent"][0]
    # the same spread on a row that claims no difference is a measurement, not a contradiction
    plain = bk.Pair("One call", "GTC tick", "pinocchio::rnea")
    assert bk.row(plain, "lwr4plus", a, b)["inconsistent"] == []


def test_a_problem_reported_by_a_side_too_few_rounds_or_bad_times_are_inconsistent():
    rng = np.random.default_rng(6)
    a, b = paired(rng, 3000.0, 2.0, 0.01)
    r = bk.row(DIFFERENCE, "panda", a, b, side_check="the gtc rollout stopped: runaway error")
    assert r["inconsistent"] == ["the gtc rollout stopped: runaway error"]
    assert "rounds" in bk.row(DIFFERENCE, "panda", a[:2], b[:2])["inconsistent"][0]
    bad = list(a)
    bad[3] = 0.0
    assert "not finite and positive" in bk.row(DIFFERENCE, "panda", bad, b)["inconsistent"][0]
    with pytest.raises(ValueError, match="samples: expected as many rounds of A as of B, got 101 and 100"):
        bk.row(DIFFERENCE, "panda", a, b[:-1])


def test_an_inconsistent_row_does_not_print_its_ratio_as_a_result():
    rng = np.random.default_rng(7)
    a, b = samples(rng, 928.0, 0.01), samples(rng, 1564.0, 0.01)
    r = bk.row(CONTAINS, "panda", a, b)
    line = next(x for x in bk.section_table([r], "One call", "panda") if x.startswith("| GTC tick"))
    cells = [c.strip() for c in line.split("|")]
    assert cells[2] == "**inconsistent**" and cells[3] == "" and cells[4] == ""
    assert f"{r['ratio']['median']:.2f}x" not in line


def test_target_verdicts():
    p = bk.Pair("x", "a", "b", target=("<=", 1.0))
    assert bk.target_verdict(p, bk.spread([0.8, 0.85, 0.9, 0.95])) == "<= 1: met"
    assert bk.target_verdict(p, bk.spread([1.1, 1.2, 1.3])) == "<= 1: not met"
    assert bk.target_verdict(p, bk.spread([0.9, 1.0, 1.1, 1.2])) == "<= 1: undecided"
    with pytest.raises(ValueError, match="target: expected"):
        bk.target_verdict(bk.Pair("x", "a", "b", target=("<", 1.0)), bk.spread([1.0]))


def test_two_runs_agree_when_their_spreads_overlap():
    rng = np.random.default_rng(8)
    r1 = bk.row(DIFFERENCE, "panda", *paired(rng, 1000.0, 2.0, 0.02))
    r2 = bk.row(DIFFERENCE, "panda", *paired(rng, 1000.0, 2.01, 0.02))
    r3 = bk.row(DIFFERENCE, "panda", *paired(rng, 1000.0, 2.5, 0.02))
    assert bk.agree(r1, r2) and not bk.agree(r1, r3)
    assert [ok for _, _, ok in bk.compare_runs([r1], [r3])] == [False]


def test_machine_context_warns_when_the_load_was_high():
    m = {"cpu": "x", "cores": 2, "governor": "not visible", "versions": "v", "load_before": "0.30, 0.2, 0.1"}
    assert not any("Warning" in x for x in bk.machine_lines({**m, "load_after": "0.50, 0.4, 0.3"}))
    high = bk.machine_lines({**m, "load_after": "7.80, 6.0, 5.0"})
    assert any("Warning: the load was high (7.8 on 2 cores)" in x for x in high)


def test_alternate_flips_the_order_every_round_and_divides_by_units():
    calls = []
    ticks = iter(range(0, 10**6, 10))

    def clock():
        return next(ticks)

    a, b = alternate(lambda: calls.append("A"), 2, lambda: calls.append("B"), 5, 4, clock=clock)
    assert calls == ["A", "B", "A", "B", "B", "A", "A", "B", "B", "A"]  # warm-up, then AB BA AB BA
    assert a == [5.0] * 4 and b == [2.0] * 4  # 10 clock units per batch


def test_site_measured_cost_and_results_md_come_from_results_json():
    results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    page = (ROOT / bk.COST_PAGE).read_text()
    assert bk.cost_section(page) == bk.cost_block(results)
    assert (ROOT / "benchmarks" / "RESULTS.md").read_text() == bk.results_markdown(results)
    # and every figure in them is recomputed from the stored samples, not copied
    for r in results["rows"]:
        assert bk.row(bk.pair_of(r), r["robot"], r["a_samples"], r["b_samples"], unit=r["unit"],
                      side_check=r["side_check"]) == r


def test_cost_table_has_one_line_per_pair_and_each_figure_in_its_arms_column():
    """A pair measured on both arms by another program (python_overhead) is one line, not
    one per arm; a row of one arm (the elastic LWR, "lwr4plus (cad)") is in that arm's column."""
    results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    robots, lines = bk.cost_table(results)
    assert robots == ["panda", "lwr4plus"]
    labels = [label for label, _ in lines]
    assert len(labels) == len(set(labels))
    pair_of_label = {label: (a, b) for label, a, b in bk.COST_ROWS}
    for r in results["rows"]:
        if r["pair"]["source"] not in bk.OWN_SOURCES:
            pair_of_label[f"{bk.pair_of(r).title} ({r['pair']['source']})"] = (r["pair"]["a"], r["pair"]["b"])
    for label, cells in lines:
        rows = [r for r in results["rows"] if (r["pair"]["a"], r["pair"]["b"]) == pair_of_label[label]]
        filled = set()
        for r in rows:  # each row's figure in its arm's column, and nothing else in the line
            col = bk.column_of(r["robot"], robots)
            k = robots.index(col) if col is not None else 0
            # an inconsistent row shows no figure on the page (RESULTS.md says why)
            want = "inconsistent (see RESULTS.md)" if r["inconsistent"] else f"{r['ratio']['median']:.2f}x"
            assert cells[k].startswith(want), (label, r["robot"], cells)
            filled.add(k)
        assert {k for k, c in enumerate(cells) if c} == filled, (label, cells)
    overhead = [cells for label, cells in lines if "(python_overhead)" in label]
    assert len(overhead) == 1 and all(overhead[0])
    elastic = [cells for label, cells in lines if "(elastic)" in label]
    assert elastic and all(c[0] == "" and c[1].endswith("(on lwr4plus (cad))") for c in elastic)
    assert bk.column_of("lwr4plus (cad)", robots) == "lwr4plus" and bk.column_of("-", robots) is None


def test_replace_block_needs_the_markers():
    with pytest.raises(ValueError, match="docs/performance.rst: expected the markers"):
        bk.replace_block("no markers here", "x")
    text = f"head\n{bk.COST_BEGIN}\nold\n{bk.COST_END}\ntail"
    assert bk.replace_block(text, "NEW") == "head\nNEW\ntail"


def test_pairs_printed_by_another_program_become_rows(tmp_path):
    """run.py's reading of python_overhead.py-style output: units, flags, a missing or failing program."""
    import run

    script = tmp_path / "fake_overhead.py"
    script.write_text(
        "import json, sys\n"
        "quick = '--quick' in sys.argv\n"
        "print('warming up')\n"
        "print(json.dumps({'kind': 'pair', 'a': 'GTC.torque', 'b': 'pin.rnea', 'unit': 'us', 'difference': True,\n"
        "                  'target': ['<=', 2.0], 'a_samples': [2.0, 2.1, 1.9, 2.0] * (1 if quick else 3),\n"
        "                  'b_samples': [1.0, 1.0, 1.0, 1.0] * (1 if quick else 3)}))\n"
    )
    rows, note = run.foreign_rows(str(script), "Python overhead", quick=True)
    assert note == "" and len(rows) == 1
    r = rows[0]
    assert r["pair"]["source"] == "fake_overhead" and r["rounds"] == 4
    assert r["a"]["median"] == pytest.approx(2000.0)  # us -> ns
    assert r["ratio"]["median"] == pytest.approx(2.0) and r["inconsistent"] == []
    assert r["target"] == "<= 2: undecided"
    rows, note = run.foreign_rows(str(tmp_path / "absent.py"), "Python overhead", quick=False)
    assert rows == [] and "is not on this branch" in note
    bad = tmp_path / "bad.py"
    bad.write_text("import sys\nsys.exit('no such option: --quick')\n")
    rows, note = run.foreign_rows(str(bad), "Python overhead", quick=True)
    assert rows == [] and "failed (exit 1)" in note and "no such option" in note
