"""The bookkeeping of make bench: paired samples in, ratios, spreads, self-checks and tables out.

Pure Python (standard library only, no timing here), so that a test can feed it
synthetic timings (tests/test_bench_bookkeeping.py) and RESULTS.md and the
"Measured cost" block of the docs site (docs/performance.rst) can be rebuilt from
benchmarks/results.json.

A pair (A, B) is measured by one process as rounds A B, B A, A B, ...; round k
gives the times a_k and b_k (per call or per control step) and the ratio
r_k = a_k / b_k. A row reports the median of the r_k with its spread (25-75 %
and min-max), the median time of each side (this machine's, absolute) and the
median of a_k - b_k.

Self-checks: a row is "inconsistent" (and its ratio not printed as a result) when
  - it `contains` B (B is a part of A, or its floor) and the median ratio is below
    1 / 1.05: a part slower than its whole, a floor beaten by more than 5 %;
  - it is meant to show a `difference` and its 25-75 % spread is wider than the
    effect |median - 1|;
  - a side reported a problem (a rollout that stopped, MuJoCo on another arm),
    or the samples are too few or not positive.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from typing import Iterable, Optional, Sequence

TOLERANCE = 1.05  # how much slower than its whole a part may look before the row is flagged
MIN_ROUNDS = 3
OWN_SOURCES = ("cpp", "python", "dask")  # any other source is a program of run.FOREIGN
# the "Measured cost" block of the docs site, between two reStructuredText comments
COST_PAGE = "docs/performance.rst"
COST_BEGIN = ".. measured-cost:begin (written by benchmarks/run.py from benchmarks/results.json)"
COST_END = ".. measured-cost:end"


@dataclass(frozen=True)
class Pair:
    """One paired row: the time of side A over the time of side B.

    source:     the process that measures both sides ("cpp": bench_core, "python": run.py,
                "dask": sweep_throughput.py, or the name of a program of run.FOREIGN)
    contains:   A does all of B's work and more (B is a part, or the floor, of A)
    difference: the row is meant to show that A and B differ (a speed-up)
    target:     an optional goal on the ratio, e.g. ("<=", 1.0)
    """

    section: str
    a: str
    b: str
    source: str = "cpp"
    contains: bool = False
    difference: bool = False
    target: Optional[tuple] = None
    label: str = ""

    @property
    def title(self) -> str:
        return self.label or f"{self.a} / {self.b}"


@dataclass(frozen=True)
class Spread:
    median: float
    p25: float
    p75: float
    lo: float
    hi: float

    @property
    def width(self) -> float:
        return self.p75 - self.p25


def percentile(values: Sequence[float], p: float) -> float:
    """The p-th percentile (0..100) with linear interpolation between order statistics."""
    v = sorted(values)
    if not v:
        return math.nan
    x = (len(v) - 1) * p / 100.0
    i = int(math.floor(x))
    j = min(i + 1, len(v) - 1)
    return v[i] + (v[j] - v[i]) * (x - i)


def spread(values: Sequence[float]) -> Spread:
    return Spread(percentile(values, 50), percentile(values, 25), percentile(values, 75),
                  min(values) if values else math.nan, max(values) if values else math.nan)


def summarize(a_samples: Sequence[float], b_samples: Sequence[float]) -> dict:
    """Per-round ratios and differences of paired samples, as spreads."""
    if len(a_samples) != len(b_samples):
        raise ValueError(f"samples: expected as many rounds of A as of B, got {len(a_samples)} and {len(b_samples)}")
    ok = all(math.isfinite(x) and x > 0 for x in list(a_samples) + list(b_samples))
    ratios = [a / b for a, b in zip(a_samples, b_samples)] if ok else []
    return {
        "rounds": len(a_samples),
        "positive": ok,
        "ratio": spread(ratios),
        "a": spread(list(a_samples)),
        "b": spread(list(b_samples)),
        "difference": spread([a - b for a, b in zip(a_samples, b_samples)]),
    }


def checks(pair: Pair, summary: dict, side_check: str = "") -> list:
    """The reasons a row is inconsistent (empty: consistent)."""
    reasons = []
    if side_check:
        reasons.append(side_check)
    if summary["rounds"] < MIN_ROUNDS:
        reasons.append(f"{summary['rounds']} rounds, expected at least {MIN_ROUNDS}")
        return reasons
    if not summary["positive"]:
        reasons.append("a time that is not finite and positive")
        return reasons
    r = summary["ratio"]
    if pair.contains and r.median < 1.0 / TOLERANCE:
        reasons.append(f"B is part of A but took {1.0 / r.median:.2f}x A's time (a part slower than its whole)")
    if pair.difference and r.width > abs(r.median - 1.0):
        reasons.append(f"spread 25-75 % {r.p25:.2f}-{r.p75:.2f} wider than the effect |{r.median:.2f} - 1|")
    return reasons


def target_verdict(pair: Pair, r: Spread) -> str:
    """'met' / 'not met' when the whole 25-75 % spread is on one side of the target, else 'undecided'."""
    if not pair.target:
        return ""
    op, value = pair.target
    if op == "<=":
        met, missed = r.p75 <= value, r.p25 > value
    elif op == ">=":
        met, missed = r.p25 >= value, r.p75 < value
    else:
        raise ValueError(f"target: expected ('<=', x) or ('>=', x), got {pair.target!r}")
    verdict = "met" if met else "not met" if missed else "undecided"
    return f"{op} {value:g}: {verdict}"


def row(pair: Pair, robot: str, a_samples: Sequence[float], b_samples: Sequence[float], *,
        unit: str = "ns", side_check: str = "") -> dict:
    """A result row (JSON-serialisable): the pair, its samples (as stored: rounded to
    0.01 of their unit), the spreads and the checks computed from them."""
    a_samples = [round(float(x), 2) for x in a_samples]
    b_samples = [round(float(x), 2) for x in b_samples]
    s = summarize(a_samples, b_samples)
    reasons = checks(pair, s, side_check)
    p = asdict(pair)
    p["target"] = list(pair.target) if pair.target else None  # as JSON stores it
    return {
        "pair": p,
        "robot": robot,
        "unit": unit,
        "side_check": side_check,
        "a_samples": a_samples,
        "b_samples": b_samples,
        "rounds": s["rounds"],
        "ratio": asdict(s["ratio"]),
        "a": asdict(s["a"]),
        "b": asdict(s["b"]),
        "difference": asdict(s["difference"]),
        "inconsistent": reasons,
        "target": "" if reasons or not s["positive"] else target_verdict(pair, s["ratio"]),
    }


def pair_of(r: dict) -> Pair:
    p = dict(r["pair"])
    if p.get("target") is not None:
        p["target"] = tuple(p["target"])
    return Pair(**p)


def key(r: dict) -> tuple:
    p = r["pair"]
    return (p["source"], r["robot"], p["a"], p["b"])


def find(rows: Iterable[dict], robot: str, a: str, b: str) -> Optional[dict]:
    return next((r for r in rows if r["robot"] == robot and r["pair"]["a"] == a and r["pair"]["b"] == b), None)


def agree(r1: dict, r2: dict) -> bool:
    """Two runs of a row agree when their 25-75 % spreads of the ratio overlap."""
    a, b = r1["ratio"], r2["ratio"]
    return a["p25"] <= b["p75"] and b["p25"] <= a["p75"]


def compare_runs(rows1: Sequence[dict], rows2: Sequence[dict]) -> list:
    """(row of run 1, row of run 2, agree) for every row present in both runs."""
    second = {key(r): r for r in rows2}
    out = []
    for r in rows1:
        other = second.get(key(r))
        if other is not None:
            out.append((r, other, agree(r, other) and not r["inconsistent"] and not other["inconsistent"]))
    return out


def dumps(results: dict) -> str:
    """results.json's text: one line per key and per row (short diffs, every sample kept)."""
    parts = []
    for k, v in results.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            parts.append(f"{json.dumps(k)}: [\n  " + ",\n  ".join(json.dumps(x) for x in v) + "\n]")
        else:
            parts.append(f"{json.dumps(k)}: {json.dumps(v)}")
    return "{\n" + ",\n".join(parts) + "\n}\n"


# --- text -----------------------------------------------------------------------------------------

def time_text(ns: float) -> str:
    """A time with a unit that suits it: ns, us, ms or s."""
    if not math.isfinite(ns):
        return "-"
    for unit, scale in (("s", 1e9), ("ms", 1e6), ("us", 1e3)):
        if abs(ns) >= scale:
            return f"{ns / scale:.3g} {unit}"
    return f"{ns:.3g} ns"


def ratio_text(r: dict) -> str:
    """'1.09x' for a consistent row, '**inconsistent**' otherwise."""
    return "**inconsistent**" if r["inconsistent"] else f"{r['ratio']['median']:.2f}x"


def section_table(rows: Sequence[dict], section: str, robot: str) -> list:
    """Markdown lines of one section for one robot."""
    rs = [r for r in rows if r["pair"]["section"] == section and r["robot"] == robot]
    if not rs:
        return []
    lines = [
        f"\n### {section}{'' if robot == '-' else ', ' + robot}\n",
        "| A / B | ratio (median) | 25-75 % | min-max | A, this machine | B, this machine | A - B | rounds | note |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rs:
        p, q = pair_of(r), r["ratio"]
        if r["inconsistent"]:
            cells = ["**inconsistent**", "", ""]
            note = "; ".join(r["inconsistent"])
        else:
            cells = [f"{q['median']:.2f}x", f"{q['p25']:.2f}-{q['p75']:.2f}", f"{q['lo']:.2f}-{q['hi']:.2f}"]
            note = f"target {r['target']}" if r["target"] else ""
        lines.append(
            f"| {p.title} | " + " | ".join(cells) +
            f" | {time_text(r['a']['median'])} | {time_text(r['b']['median'])} | {time_text(r['difference']['median'])}"
            f" | {r['rounds']} | {note} |"
        )
    return lines


def latency_table(latency: Sequence[dict]) -> list:
    if not latency:
        return []
    lines = [
        "\n### Latency of the C++ GTC tick (this machine)\n",
        "| robot | calls | p50 | p99 | p99.9 | max | heap allocations |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in latency:
        lines.append(
            f"| {r['robot']} | {r['calls']} | {time_text(r['p50_ns'])} | {time_text(r['p99_ns'])} | "
            f"{time_text(r['p999_ns'])} | {time_text(r['max_ns'])} | {r['allocations']} |"
        )
    return lines


def machine_lines(m: dict) -> list:
    """The machine context of a run: CPU, governor, load before and after, a warning when it was high."""
    lines = [
        f"Machine: {m['cpu']}, {m['cores']} cores, frequency governor: {m['governor']}. "
        f"Load average (1, 5, 15 min) before: {m['load_before']}, after: {m['load_after']}.",
        f"Versions: {m['versions']}.",
    ]
    peak = max(float(m["load_before"].split(",")[0]), float(m["load_after"].split(",")[0]))
    if peak >= m["cores"]:
        lines.append(
            f"**Warning: the load was high ({peak:.1f} on {m['cores']} cores): other processes shared the CPU, "
            "so absolute times are slower and noisier than on an idle machine; the paired ratios are the figures to read.**"
        )
    return lines


def _ratio(r: Optional[dict]) -> str:
    if r is None:
        return "(not measured)"
    if r["inconsistent"]:
        return "(inconsistent)"
    q = r["ratio"]
    return f"{q['median']:.2f}x ({q['p25']:.2f}-{q['p75']:.2f})"


def _time(r: Optional[dict], side: str) -> str:
    return "-" if r is None or r["inconsistent"] else time_text(r[side]["median"])


def headline_lines(rows: Sequence[dict]) -> list:
    """The closed loop against MuJoCo's bare step per arm, and where its time goes, from the rows."""
    lines = []
    for robot in dict.fromkeys(r["robot"] for r in rows if r["pair"]["source"] == "cpp"):
        head = find(rows, robot, "gtc rollout (Euler)", "mj_step (Euler)")
        if head is None:
            continue
        floor = find(rows, robot, "gtc rollout (Euler)", "floor: GTC tick + 1 FD")
        tick = find(rows, robot, "GTC tick", "pinocchio::rnea")
        fd = find(rows, robot, "gtc::forwardDynamicsCholesky", "gtc::forwardDynamics (aba)")
        mjf = find(rows, robot, "gtc::forwardDynamicsCholesky", "mj_forward")
        mjt = find(rows, robot, "gtc rollout (Euler)", "mj_step (Euler) + GTC tick")
        verdict = head["target"] or "not judged"
        lines.append(
            f"- **{robot}**: the full closed loop (semi-implicit Euler, GTC, log) takes {_ratio(head)} the time of a raw "
            f"`mj_step` (Euler, no controller); target {verdict}. Where its time goes (this machine's medians): the GTC "
            f"tick {_time(tick, 'a')}, the plant's forward dynamics {_time(fd, 'a')} (CRBA + LDL^T + RNEA; ABA "
            f"{_time(fd, 'b')}), the rest of the loop {_time(floor, 'difference')} above that floor; MuJoCo's whole "
            f"step {_time(head, 'b')}, its forward dynamics alone (`mj_forward`) {_time(mjf, 'b')}, so gtc's forward "
            f"dynamics takes {_ratio(mjf)} MuJoCo's. With gtc's tick in MuJoCo's loop the loop takes "
            f"{_time(mjt, 'b')} per step, and gtc's own loop {_ratio(mjt)} of that."
        )
    return lines


def results_markdown(results: dict) -> str:
    """RESULTS.md from the results of one run (benchmarks/results.json)."""
    rows = results["rows"]
    bad = [r for r in rows if r["inconsistent"]]
    parts = [
        "# Benchmark results",
        "",
        f"Made by `make bench` (benchmarks/run.py{' --quick' if results['quick'] else ''}) on {results['date']}; "
        "rebuilt from benchmarks/results.json by benchmarks/bookkeeping.py.",
        *machine_lines(results["machine"]),
        "",
        "Every ratio is the time of A over the time of B, both measured alternately in one process "
        "(A B, B A, ... over many short rounds): the median of the per-round ratios, its 25-75 % and min-max spread. "
        "Absolute times (medians over the rounds) are this machine's, under the load above. "
        "A row is **inconsistent** when a part took longer than its whole (more than 5 %), when its spread is wider "
        "than the difference it is meant to show, or when a side reported a problem.",
        f"Inconsistent rows in this run: {len(bad)} of {len(rows)}.",
        results.get("setup", ""),
        "",
        "### The closed loop against MuJoCo's bare step",
        "",
        *headline_lines(rows),
    ]
    for section in dict.fromkeys(r["pair"]["section"] for r in rows):
        for robot in dict.fromkeys(r["robot"] for r in rows if r["pair"]["section"] == section):
            parts += section_table(rows, section, robot)
    parts += latency_table(results.get("latency", []))
    for note in results.get("notes", []):
        parts += ["", note]
    return "\n".join(parts) + "\n"


# the site's "Measured cost" table: (label, A, B), a column per robot
COST_ROWS = (
    ("GTC tick in C++ / `pinocchio::rnea` (the floor)", "GTC tick", "pinocchio::rnea"),
    ("naive C++ GTC (CRBA + Coriolis + gravity) / GTC tick", "naive GTC tick (crba + coriolis + gravity)", "GTC tick"),
    ("task-space tick (34) / GTC tick", "task-space tick (34)", "GTC tick"),
    ("forward dynamics: CRBA + LDL^T + RNEA / ABA", "gtc::forwardDynamicsCholesky", "gtc::forwardDynamics (aba)"),
    ("closed loop 1 kHz (semi-implicit Euler, GTC, log) / raw `mj_step` (Euler)", "gtc rollout (Euler)", "mj_step (Euler)"),
    ("closed loop 1 kHz (RK4) / raw `mj_step` (RK4)", "gtc rollout (RK4)", "mj_step (RK4)"),
    ("closed loop (Euler) / its floor (tick + forward dynamics)", "gtc rollout (Euler)", "floor: GTC tick + 1 FD"),
    ("`gtc.simulate` (RK4) / Python loop (naive GTC + RK4 `pin.aba`)", "gtc.simulate (RK4)", "Python loop: naive GTC + RK4 with pin.aba"),
    ("naive numpy GTC with `pin` / `GTC.torque` from Python", "naive GTC in numpy with pin", "GTC.torque (Python)"),
    ("sweep on Dask: 2 workers / 1 worker (time per rollout)", "sweep, 2 workers", "sweep, 1 worker"),
    ("the machine (no arm), at the time of the sweeps: 2 CPU-bound processes / 1", "2 CPU-bound processes at once", "1 CPU-bound process"),
)


def column_of(robot: str, robots: Sequence[str]) -> Optional[str]:
    """The table column of a row's robot: the column of that name, or of the arm it is
    a variant of ("lwr4plus (cad)" is in the lwr4plus column); None for no arm ("-")."""
    for name in robots:
        if robot == name or robot.startswith(name + " ("):
            return name
    return None


def _cell(r: Optional[dict], column: Optional[str] = None) -> str:
    if r is None:
        return ""
    if r["inconsistent"]:
        return "inconsistent (see RESULTS.md)"
    q = r["ratio"]
    text = f"{q['median']:.2f}x ({q['p25']:.2f}-{q['p75']:.2f}), A = {time_text(r['a']['median'])}"
    if r["target"]:
        text += f"; target {r['target']}"
    if column is not None and r["robot"] != column:  # a variant of the column's arm
        text += f" (on {r['robot']})"
    return text


def cost_table(results: dict) -> tuple:
    """(robots, lines): the columns and, per line, (label, one cell per robot). Every row
    sits in its own robot's column; a row measured on no arm sits in the first. A pair
    measured by another program (run.FOREIGN) is one line, with a cell per arm it ran on."""
    rows = results["rows"]
    robots = list(dict.fromkeys(r["robot"] for r in rows if r["pair"]["source"] == "cpp"))

    def cells(matching) -> list:
        out = [""] * len(robots)
        for r in matching:
            col = column_of(r["robot"], robots)
            k = robots.index(col) if col is not None else 0
            if out[k]:
                raise ValueError(f"two rows of {r['pair']['a']!r} / {r['pair']['b']!r} for the {robots[k]} column")
            out[k] = _cell(r, col)
        return out

    lines = []
    for label, a, b in COST_ROWS:
        matching = [r for r in rows if r["pair"]["a"] == a and r["pair"]["b"] == b]
        if matching:
            lines.append((label, cells(matching)))
    foreign = [r for r in rows if r["pair"]["source"] not in OWN_SOURCES]
    for key in dict.fromkeys((r["pair"]["a"], r["pair"]["b"], r["pair"]["source"]) for r in foreign):
        matching = [r for r in foreign if (r["pair"]["a"], r["pair"]["b"], r["pair"]["source"]) == key]
        lines.append((f"{pair_of(matching[0]).title} ({key[2]})", cells(matching)))
    return robots, lines


def _rst(text: str) -> str:
    """Markdown's `code` as reStructuredText's ``code``."""
    import re

    return re.sub(r"(?<!`)`([^`]+)`(?!`)", r"``\1``", text)


def cost_block(results: dict) -> str:
    """The site's 'Measured cost' block (between COST_BEGIN and COST_END), reStructuredText."""
    robots, table = cost_table(results)
    m = results["machine"]
    lines = [
        COST_BEGIN,
        "",
        f"From ``make bench`` on {results['date']} ({m['cpu']}, {m['cores']} cores, load average "
        f"{m['load_before'].split(',')[0]} before and {m['load_after'].split(',')[0]} after: shared with other work). "
        "Each figure is the median of per-round ratios of two sides timed alternately in one process, with its "
        "25-75 % spread; A is side A's median time on this machine. benchmarks/RESULTS.md has every row.",
        "",
        ".. list-table::",
        "   :header-rows: 1",
        "",
        "   * - ratio of times",
        *[f"     - {robot}" for robot in robots],
    ]
    for label, cells in table:
        lines.append(f"   * - {_rst(label)}")
        lines += [f"     - {_rst(c)}".rstrip() for c in cells]
    lines += ["", *[_rst(x) for x in headline_lines(results["rows"])]]
    for note in results.get("readme_notes", []):  # (the key's name in results.json: the notes of this block)
        lines += ["", _rst(note)]
    lat = results.get("latency", [])
    if lat:
        lines += ["", "C++ tick latency over " + f"{lat[0]['calls']:,}" + " calls, p50 / p99 / p99.9, heap allocations: " + "; ".join(
            f"{r['robot']} {time_text(r['p50_ns'])} / {time_text(r['p99_ns'])} / {time_text(r['p999_ns'])}, {r['allocations']}"
            for r in lat) + "."]
    lines += ["", COST_END]
    return "\n".join(lines)


def replace_block(text: str, block: str) -> str:
    """text with the part from COST_BEGIN to COST_END replaced by block."""
    i, j = text.find(COST_BEGIN), text.find(COST_END)
    if i < 0 or j < i:
        raise ValueError(f"{COST_PAGE}: expected the markers {COST_BEGIN!r} ... {COST_END!r}")
    return text[:i] + block + text[j + len(COST_END):]


def cost_section(text: str) -> str:
    """The block between the markers, markers included."""
    i, j = text.find(COST_BEGIN), text.find(COST_END)
    if i < 0 or j < i:
        raise ValueError(f"{COST_PAGE}: expected the markers {COST_BEGIN!r} ... {COST_END!r}")
    return text[i : j + len(COST_END)]
