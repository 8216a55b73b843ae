"""The cost of identification on the FR3: the regressor stacking against pinocchio's regressor, paired; the other parts.

    python benchmarks/identify.py [--quick] [--rounds R] [--samples T] [--summary]

The pair (issue 24: the stacking within 1.5x of as many calls of
computeJointTorqueRegressor), both sides on the same T samples (default 2000, so
that a round is short), alternated round by round in this process
(benchmarks/paired.py), per sample in us:
  - A: gtc.identification.stacked_regressor of T samples into a preallocated out=
    (one C++ call, the identification's columns: (7 T, 91) with armature and
    viscous + Coulomb friction);
  - B: T calls of pinocchio.computeJointTorqueRegressor from a Python loop (its
    (7, 70) regressor, written into its own preallocated data.jointTorqueRegressor).
    Pinocchio has no call that stacks samples, so B carries Python's cost per call
    (the loop, the argument conversion; about 1 us): it is an upper bound on
    pinocchio's C++ time and the pair's name says so.
A second pair, without a target, shows what a fresh (7 T, 91) output costs the
stacking (the kernel's first touch of new pages: at 60 s of data, 306 MB).

--summary prints, instead of the pair lines, one JSON object with the time of every
part for 60 s of data at 1 kHz (--seconds), each run once after a warm-up of the
filter: filter (differentiate q, filter tau), stack (a fresh output), base
parameters, OLS (with standard errors), the Gram matrix, one Clarabel solve of the
consistent estimate (lambda = 1e-3), as benchmarks/fr3_loop.py does. Nothing is asserted.

OPENBLAS_NUM_THREADS=1 is set here, before numpy is imported, for this program only
(never in the library or the tests): on the shared 2-core machine OpenBLAS's threads
spin against each other and against the other sessions' work. The helper that wrote
the first version saw the OLS and Gram products about 50x slower with them; on
2026-12-18 (10 s of data, --summary) two threads made OLS 7.6x slower (2.13 s
against 0.28 s) and the Gram matrix 3.2x (0.113 s against 0.035 s): how much
depends on the load.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before numpy is imported: threads lose on a shared 2-core machine (docstring)

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paired import alternate  # noqa: E402

import gtc  # noqa: E402
from gtc.identification import base_parameters, differentiate, filter_signal, least_squares, stacked_regressor  # noqa: E402
from gtc.models import fr3  # noqa: E402

DT = 1e-3  # [s]: 1 kHz


def excitation(robot, T: int, seed: int = 0):
    """q, qd, qdd (T, nv) of five harmonics per joint around the middle of the limits."""
    n = robot.nv
    t = np.arange(T)[:, None] * DT
    rng = np.random.default_rng(seed)
    q0 = 0.5 * (robot.position_lower + robot.position_upper)
    w = 2 * np.pi * 0.1 * np.arange(1, 6)
    a = rng.uniform(-0.1, 0.1, (5, n))
    q = q0 + np.sin(t * w) @ a
    qd = (np.cos(t * w) * w) @ a
    qdd = (-np.sin(t * w) * w ** 2) @ a
    return q, qd, qdd


def pinocchio_model():
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(fr3.urdf_path()))
    return pin, model, model.createData()


def measure(rounds: int, T: int) -> dict:
    """The pairs' per-round times per sample [us] and the agreement of the two regressors."""
    robot = gtc.Robot.fr3()
    pin, model, data = pinocchio_model()
    if model.nv != robot.nv:
        raise SystemExit(f"pinocchio's FR3 has {model.nv} joints, gtc's {robot.nv}")
    q, qd, qdd = excitation(robot, T)
    n = robot.nv
    Y = stacked_regressor(robot, q, qd, qdd)
    out = np.empty_like(Y)
    regressor = pin.computeJointTorqueRegressor

    def stack():
        stacked_regressor(robot, q, qd, qdd, out=out)

    def stack_fresh():
        stacked_regressor(robot, q, qd, qdd)

    def pinocchio_calls():
        for k in range(T):
            regressor(model, data, q[k], qd[k], qdd[k])

    # the two compute the same thing: gtc's rigid-body columns against pinocchio's, on a few samples
    Y70 = stacked_regressor(robot, q[:50], qd[:50], qdd[:50], armature=False, friction=False)
    worst = 0.0
    for k in range(50):
        Yp = regressor(model, data, q[k], qd[k], qdd[k])
        worst = max(worst, float(np.abs(Y70[k * n:(k + 1) * n] - Yp).max() / max(1.0, np.abs(Yp).max())))
    check = "" if worst <= 1e-10 else f"gtc's regressor differs from pinocchio's by {worst:.2e} (relative)"
    a, b = alternate(stack, T, pinocchio_calls, T, rounds)
    fresh, b2 = alternate(stack_fresh, T, pinocchio_calls, T, max(2, rounds // 2))
    us = lambda xs: [x * 1e-3 for x in xs]  # ns -> us
    return {"stack_us": us(a), "pinocchio_us": us(b), "fresh_us": us(fresh), "pinocchio2_us": us(b2), "check": check,
            "shape": list(Y.shape)}


def parts(seconds: float) -> dict:
    """The time [s] of each part of an identification of `seconds` of data at 1 kHz (one run each)."""
    from gtc.identification import consistent

    robot = gtc.Robot.fr3()
    n, T = robot.nv, int(round(seconds / DT))
    q, _, _ = excitation(robot, T)
    rng = np.random.default_rng(1)
    tau = rng.standard_normal((T, n))
    out = {"seconds_of_data": seconds, "samples": T}

    def timed(key, f):
        t0 = time.perf_counter()
        value = f()
        out[key] = time.perf_counter() - t0
        return value

    differentiate(q[:1000], DT, 20.0), filter_signal(tau[:1000], DT, 20.0)  # warm up (scipy's first import)
    qf, qd, qdd = timed("filter_q_s", lambda: differentiate(q, DT, 20.0))
    timed("filter_tau_s", lambda: filter_signal(tau, DT, 20.0))
    Y = timed("stack_fresh_output_s", lambda: stacked_regressor(robot, qf, qd, qdd))
    base = timed("base_parameters_s", lambda: base_parameters(robot))
    theta = robot.inertial_parameters(armature=True, friction=True)
    tau_fit = Y @ theta + 0.1 * rng.standard_normal(Y.shape[0])
    ols = timed("ols_s", lambda: least_squares(Y, tau_fit, base))
    prior = consistent.physical_prior(theta, n, 1e-6)
    weights = 1.0 / np.maximum(ols.residual_rms_per_joint, 1e-9)
    g = timed("gram_s", lambda: consistent.gram(Y, tau_fit, weights))
    program = consistent.Program(prior, N=n, nv=n, armature=True, friction=True)
    timed("one_clarabel_solve_s", lambda: program.solve(g, 1e-3))
    out["rank"], out["condition"], out["shape"] = base.rank, float(ols.condition), list(Y.shape)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=30)
    parser.add_argument("--samples", type=int, default=2000, help="samples per round (default 2000)")
    parser.add_argument("--quick", action="store_true", help="6 rounds of 500 samples (make bench --quick)")
    parser.add_argument("--summary", action="store_true", help="the time of every part instead of pair lines")
    parser.add_argument("--seconds", type=float, default=60.0, help="with --summary: seconds of data at 1 kHz")
    args = parser.parse_args(argv)
    if args.summary:
        print(json.dumps(parts(args.seconds), indent=2))
        return 0
    rounds, T = (6, 500) if args.quick else (args.rounds, args.samples)
    m = measure(rounds, T)
    a = "stacked_regressor of FR3 samples (one C++ call, out=, 91 columns), per sample"
    b = "pinocchio computeJointTorqueRegressor per sample (called from Python: includes its per-call cost)"
    print(json.dumps({"kind": "pair", "a": a, "b": b, "a_samples": m["stack_us"], "b_samples": m["pinocchio_us"],
                      "unit": "us", "robot": "fr3", "check": m["check"], "target": ["<=", 1.5]}), flush=True)
    print(json.dumps({"kind": "pair", "a": "stacked_regressor of FR3 samples, a fresh output each call", "b": b,
                      "a_samples": m["fresh_us"], "b_samples": m["pinocchio2_us"], "unit": "us", "robot": "fr3",
                      "check": m["check"]}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
