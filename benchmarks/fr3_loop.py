"""The FR3 loop's own cost per tick (read, law, write), against one GTC tick from Python, paired.

    python benchmarks/fr3_loop.py [--quick] [--rounds R] [--summary]

Side A is gtc.hardware.franka.run's loop on gtc.hardware.standin (a robot that
holds still, in-process: no network wait), on examples/fr3_tracking.toml (GTC,
the observer, the command filter, the full log): the loop's own `loop_time` per
tick (readOnce returns -> writeOnce returns), the median of one short run per
round. Side "law" is the law's share of it (`law_time`: the law, g(q), the
observer, the filter). Side B is GTC.torque from Python with out= (one call of
the same controller). The sides alternate round by round in this process. The
"paced" side runs the same loop with the stand-in robot waiting 1 ms between
states, as a robot does: its caches and branch predictors cool between ticks,
and its tick costs about 3x the back-to-back one (measured against franky-sim
too, whose runs log the same loop_time). Prints
run.py's pair lines (FOREIGN); --summary prints the percentiles over every tick of
every round against the ~300 us that FCI leaves a client. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
import warnings
from pathlib import Path

import numpy as np

import gtc
from gtc.hardware import standin
from gtc.simulation.scenario_file import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FCI_BUDGET_US = 300.0  # what FCI leaves a client per 1 ms tick (Franka's FCI documentation)


def measure(rounds: int, seconds: float = 0.3, calls: int = 300) -> dict:
    sc = load_scenario(ROOT / "examples" / "fr3_tracking.toml", duration=seconds)
    hw = dataclasses.replace(sc.hardware, ramp_down=0.05)
    ctrl = sc.controller
    q = sc.trajectory.q0.copy()
    qd, out = np.zeros(7), np.zeros(7)

    def loop_run(period=0.0):
        client, _ = standin.client(sc.robot, sc.trajectory.q0, period=period)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = gtc.run(sc, robot_ip="127.0.0.2", hardware=hw, client=client)
        log = res.hardware_log
        return log["loop_time"][1:], log["law_time"][1:]  # the first tick sends zero by rule

    def gtc_call():
        t0 = time.perf_counter()
        for _ in range(calls):
            ctrl.torque(q, qd, q, qd, qd, out=out)
        return (time.perf_counter() - t0) / calls

    loop_run(), gtc_call()  # warm up
    a, law, paced, b, every_loop, every_law, every_paced = [], [], [], [], [], [], []
    for k in range(rounds):
        if k % 2:
            b.append(gtc_call())
        lt, wt = loop_run()
        a.append(float(np.median(lt)))
        law.append(float(np.median(wt)))
        every_loop.append(lt)
        every_law.append(wt)
        if k % 4 == 0:  # paced at 1 kHz (a quarter of the rounds: each takes real time)
            pt, _ = loop_run(period=1e-3)
            paced.append(float(np.median(pt)))
            every_paced.append(pt)
        if not k % 2:
            b.append(gtc_call())
    every_loop, every_law, every_paced = (np.concatenate(x) for x in (every_loop, every_law, every_paced))
    pct = lambda x: {p: float(np.percentile(x, p) * 1e6) for p in (50, 99)} | {"max": float(x.max() * 1e6)}
    return {"loop_us": [x * 1e6 for x in a], "law_us": [x * 1e6 for x in law], "gtc_us": [x * 1e6 for x in b],
            "paced_us": [x * 1e6 for x in paced], "loop_percentiles_us": pct(every_loop),
            "law_percentiles_us": pct(every_law), "paced_percentiles_us": pct(every_paced),
            "ticks": int(every_loop.size), "budget_us": FCI_BUDGET_US}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=40)
    parser.add_argument("--quick", action="store_true", help="8 rounds (make bench --quick)")
    parser.add_argument("--summary", action="store_true", help="percentiles over every tick instead of pair lines")
    args = parser.parse_args(argv)
    m = measure(8 if args.quick else args.rounds)
    if args.summary:
        lp = m["loop_percentiles_us"]
        pp = m["paced_percentiles_us"]
        print(json.dumps({"ticks": m["ticks"], "loop_us": lp, "law_us": m["law_percentiles_us"],
                          "loop_paced_at_1kHz_us": pp, "loop_p99_share_of_fci_budget": lp[99] / m["budget_us"],
                          "paced_loop_p99_share_of_fci_budget": pp[99] / m["budget_us"]}, indent=2))
        return 0
    name = "FR3 loop tick (read, GTC law, g, observer, filter, log, write; stand-in robot)"
    print(json.dumps({"kind": "pair", "a": name, "b": "GTC.torque (Python, out=)", "a_samples": m["loop_us"],
                      "b_samples": m["gtc_us"], "unit": "us", "robot": "fr3", "check": ""}), flush=True)
    paced = "FR3 loop tick paced at 1 kHz (sleeping between ticks as on a robot; stand-in robot)"
    n = len(m["paced_us"])
    print(json.dumps({"kind": "pair", "a": paced, "b": name, "a_samples": m["paced_us"], "b_samples": m["loop_us"][:n],
                      "unit": "us", "robot": "fr3", "check": ""}), flush=True)
    print(json.dumps({"kind": "pair", "a": "the law's share (law, g, observer, filter)", "b": name, "contains": True,
                      "a_samples": m["law_us"], "b_samples": m["loop_us"], "unit": "us", "robot": "fr3",
                      "check": ""}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
