"""The cost of identification for a 7-DoF arm (the FR3) from 60 s of data at 1 kHz, part by part.

    python benchmarks/identify.py [--seconds S] [--rounds R]

Parts, each timed on the same data (T = 1000 S samples; median over R rounds):
  - stack: gtc.identification.stacked_regressor, one C++ call for T samples
    (armature and friction columns, (7 T, 91));
  - pinocchio: T calls of pinocchio.computeJointTorqueRegressor from Python (its
    (7, 70) regressor per sample; the Python per-call overhead is included, so this is
    a ceiling on pinocchio's own cost, not the C++-to-C++ comparison of the issue);
  - filter: differentiate (q) and filter_signal (tau) of the samples;
  - base: base_parameters (QR of 200 random samples); ols: least_squares on the data;
  - one solve: the consistent estimate for one lambda (Gram, factor, Clarabel);
  - choose lambda: the default grid over 4 held-out blocks.
Prints one JSON object per line (part, seconds, and for stack/pinocchio the time per
sample). Nothing is asserted. Not in make bench's FOREIGN list (benchmarks/run.py is
shared): run it by hand.

Measured on the shared 2-core VM (loaded): stack 0.46 s for 60 s of data (7.6 us per
sample), of which about 0.3 s is the kernel's first touch of the fresh 306 MB output
(numpy's np.empty + fill of the same size takes 0.31 s; warm, the stacking runs at
3.9 us per sample against 4.7 us per pinocchio call from Python).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import gtc
from gtc.identification import base_parameters, differentiate, filter_signal, least_squares, stacked_regressor
from gtc.identification import consistent


def _median(f, rounds):
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        value = f()
        out.append(time.perf_counter() - t0)
    return float(np.median(out)), value


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--skip-solve", action="store_true", help="time the regressor and OLS only")
    args = ap.parse_args(argv)
    import pinocchio as pin

    robot = gtc.Robot.fr3()
    n, dt = robot.nv, 1e-3
    T = int(round(args.seconds / dt))
    t = np.arange(T)[:, None] * dt
    rng = np.random.default_rng(0)
    q0 = 0.5 * (robot.position_lower + robot.position_upper)
    w = 2 * np.pi * 0.1 * np.arange(1, 6)
    a = rng.uniform(-0.1, 0.1, (5, n))
    q = q0 + np.sin(t * w) @ a
    tau = rng.standard_normal((T, n))

    rows = []
    ts, (qf, qd, qdd) = _median(lambda: differentiate(q, dt, 10.0), args.rounds)
    tt, _ = _median(lambda: filter_signal(tau, dt, 10.0), args.rounds)
    rows.append(dict(part="filter (q and tau)", seconds=ts + tt))
    ts, Y = _median(lambda: stacked_regressor(robot, qf, qd, qdd), args.rounds)
    rows.append(dict(part="stack", seconds=ts, per_sample_us=1e6 * ts / T, shape=list(Y.shape)))
    model = pin.buildModelFromXML(robot.urdf)
    data = model.createData()

    def pinocchio_calls():
        for k in range(T):
            pin.computeJointTorqueRegressor(model, data, qf[k], qd[k], qdd[k])

    tp, _ = _median(pinocchio_calls, args.rounds)
    rows.append(dict(part="pinocchio computeJointTorqueRegressor x T (from Python)", seconds=tp, per_sample_us=1e6 * tp / T,
                     stack_over_pinocchio=ts / tp))
    tb, base = _median(lambda: base_parameters(robot), args.rounds)
    rows.append(dict(part="base parameters", seconds=tb, rank=base.rank))
    tau_fit = Y @ robot.inertial_parameters(armature=True, friction=True) + 0.1 * rng.standard_normal(Y.shape[0])
    to, ols = _median(lambda: least_squares(Y, tau_fit, base), args.rounds)
    rows.append(dict(part="ols", seconds=to, condition=ols.condition))
    if not args.skip_solve:
        prior = consistent.physical_prior(robot.inertial_parameters(armature=True, friction=True), n, 1e-6)
        weights = 1.0 / np.maximum(ols.residual_rms_per_joint, 1e-9)
        tg, g = _median(lambda: consistent.gram(Y, tau_fit, weights), 1)
        rows.append(dict(part="gram", seconds=tg))
        program = consistent.Program(prior, N=n, nv=n, armature=True, friction=True)
        t1, _ = _median(lambda: program.solve(g, 1e-3), args.rounds)
        rows.append(dict(part="one solve (lambda = 1e-3)", seconds=t1))
        tl, (lam, scores, _) = _median(lambda: consistent.choose_lambda(program, Y, tau_fit, weights, n), 1)
        rows.append(dict(part="choose lambda (grid x 4 folds)", seconds=tl, lam=lam))
    for r in rows:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
