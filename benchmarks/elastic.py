"""The elastic LWR closed loop's speed and its floor (benchmarks/bench_elastic.cpp)
with the parameters of gtc.models.lwr4plus_elastic; prints a Markdown table and,
for make bench (a FOREIGN program of benchmarks/run.py), one JSON pair line per
integrator: the rollout against its floor, measured alternately per repetition,
in us per 1 ms control period.

    python benchmarks/elastic.py [--quick] [--inertia cad|identified]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "build" / "py" / "bench_elastic"


def rows(inertia: str = "cad", seconds: float = 2.0, repetitions: int = 11, max_step_omega: float = 1.0) -> list:
    from gtc.models import lwr4plus, lwr4plus_elastic as p

    def values(name):
        return ",".join(repr(float(x)) for x in p.value(name))

    with tempfile.TemporaryDirectory() as d:
        urdf = Path(d) / "lwr.urdf"
        urdf.write_text(lwr4plus.urdf(inertia))
        args = [str(BENCH), str(urdf), f"lwr4plus ({inertia})", "--H", "50,50,50,20,10,5,5", "--k", "10",
                "--seconds", str(seconds), "--repetitions", str(repetitions), "--max-step-omega", str(max_step_omega)]
        for name in ("stiffness", "motor_inertia", "damping", "shaped_inertia", "torque_damping", "motor_viscous",
                     "motor_coulomb"):
            args += ["--" + name.replace("_", "-"), values(name)]
        res = subprocess.run(args, capture_output=True, text=True, check=True)
    return [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]


def table(rs: list) -> str:
    lines = ["| plant | integrator | substeps per ms | real time | floor (same substeps, forward dynamics alone) | ratio to floor |",
             "|---|---|---|---|---|---|"]
    for r in rs:
        if r["kind"] == "elastic_rollout":
            lines.append(f"| elastic {r['robot']} | {r['integrator']} | {r['inner_steps']} x {r['substeps']} | "
                         f"{r['real_time_factor']:.1f}x (p25 {r['rt_p25']:.1f}, p75 {r['rt_p75']:.1f}) | "
                         f"{r['floor_real_time_factor']:.1f}x | {r['ratio_to_floor']:.2f} "
                         f"(p25 {r['ratio_p25']:.2f}, p75 {r['ratio_p75']:.2f}) |")
        elif r["kind"] == "rigid_rollout":
            lines.append(f"| rigid {r['robot']} (reference) | RK4 | 1 | {r['real_time_factor']:.1f}x | | |")
    tick = next((r for r in rs if r["kind"] == "call"), None)
    if tick:
        lines.append(f"\nGTC tick {tick['median_ns'] / 1000:.2f} us. 1 kHz outer loop, 3 kHz torque loop, the paper's "
                     "Exp. 1 gains (K = 10 H), one tick of delay, noise on q and on the torque sensor.")
    return "\n".join(lines)


def pair_lines(rs: list) -> list:
    """run.py's pair protocol: the elastic rollout contains its floor (the substeps' forward-dynamics calls)."""
    out = []
    for r in rs:
        if r["kind"] == "elastic_rollout":
            out.append(json.dumps({
                "kind": "pair", "a": f"elastic rollout ({r['integrator']}, {r['inner_steps']} x {r['substeps']} substeps)",
                "b": "floor: its substeps' forward-dynamics calls", "a_samples": r["us_per_period_samples"],
                "b_samples": r["floor_us_per_period_samples"], "unit": "us", "robot": r["robot"], "contains": True,
                "check": "" if r["failure"] == "none" else f"the rollout failed: {r['failure']}"}))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a short run (a check, not a measurement)")
    ap.add_argument("--inertia", default="cad", choices=["cad", "identified"])
    args = ap.parse_args(argv)
    if not BENCH.exists():
        print(f"{BENCH} not built: run make install", file=sys.stderr)
        return 2
    rs = rows(args.inertia, 0.2 if args.quick else 2.0, 3 if args.quick else 11)
    print(table(rs))
    for line in pair_lines(rs):
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
