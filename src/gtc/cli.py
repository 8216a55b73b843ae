"""The `gtc` command line: a thin layer over the library."""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def _load_robot(args):
    from .robot import Robot
    from .robots import examples

    armature = None if args.armature is None else [float(x) for x in args.armature.split(",")]
    if args.robot == "lwr4plus":
        return Robot.lwr4plus(args.inertia, armature=armature)
    if args.inertia != "identified":
        raise SystemExit("gtc: --inertia applies to the built-in lwr4plus only")
    if args.robot in examples.NAMES:
        return Robot.example(args.robot, armature=armature)
    return Robot.from_urdf(
        args.robot,
        locked_joints=args.lock or (),
        ee_frame=args.ee_frame,
        armature=armature,
    )


def _time_call(f, repetitions: int) -> float:
    """Median time of one call [us] over `repetitions` batches of 20 calls."""
    samples = []
    for _ in range(repetitions):
        t0 = time.perf_counter()
        for _ in range(20):
            f()
        samples.append((time.perf_counter() - t0) / 20)
    return float(np.median(samples)) * 1e6


def _info(args) -> int:
    from . import _core
    from .control import GTC

    robot = _load_robot(args)
    ctrl = GTC(robot, K=100.0, Omega=30.0, H=10.0)
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    qd = rng.uniform(-1, 1, robot.nv)
    a = rng.uniform(-1, 1, robot.nv)
    calls = {
        "mass_matrix (CRBA)": lambda: robot.mass_matrix(q),
        "coriolis_matrix": lambda: robot.coriolis_matrix(q, qd),
        "gravity": lambda: robot.gravity(q),
        "inverse_dynamics (RNEA)": lambda: robot.inverse_dynamics(q, qd, a),
        "passivity_torque": lambda: robot.passivity_torque(q, qd, qd, a),
        "GTC torque (12)": lambda: ctrl.torque(q, qd, q + 0.01 * qd, qd, a),
    }
    python_us = {k: _time_call(f, args.repetitions) for k, f in calls.items()}
    cpp_ns = _core.time_dynamics(robot._core, 2000, args.repetitions)

    info = {
        "name": robot.name,
        "source": robot.source,
        "nv": robot.nv,
        "total_mass_kg": robot.total_mass,
        "ee_frame": robot.ee_frame,
        "joints": [
            {
                "name": n,
                "kind": k,
                "position_lower": float(lo),
                "position_upper": float(hi),
                "velocity_limit": float(v),
                "torque_limit": float(t),
                "armature": float(ar),
            }
            for n, k, lo, hi, v, t, ar in zip(
                robot.joint_names,
                robot.joint_kinds,
                robot.position_lower,
                robot.position_upper,
                robot.velocity_limit,
                robot.torque_limit,
                robot.armature,
            )
        ],
        "timing_python_us": python_us,
        "timing_cpp_ns": cpp_ns,
    }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0

    print(f"{robot.name}  ({robot.source})")
    print(f"  {robot.nv} joints, total mass {robot.total_mass:.3f} kg, end effector '{robot.ee_frame}'")
    print()
    header = f"  {'joint':<22}{'kind':<12}{'q_min':>10}{'q_max':>10}{'qd_max':>10}{'tau_max':>10}{'armature':>10}"
    print(header)
    print(f"  {'':<22}{'':<12}{'[deg]':>10}{'[deg]':>10}{'[deg/s]':>10}{'[Nm]':>10}{'[kgm2]':>10}")
    for j in info["joints"]:
        deg = j["kind"] != "prismatic"
        s = np.degrees if deg else (lambda x: x)
        print(
            f"  {j['name']:<22}{j['kind']:<12}{s(j['position_lower']):>10.1f}{s(j['position_upper']):>10.1f}"
            f"{s(j['velocity_limit']):>10.1f}{j['torque_limit']:>10.1f}{j['armature']:>10.4g}"
        )
    print()
    print("  dynamics call timing (median; random state; one core)")
    print(f"  {'call':<26}{'C++ [us]':>10}{'Python [us]':>13}")
    cpp_keys = ["mass_matrix", "coriolis_matrix", "gravity", "rnea", "passivity_torque", "gtc_torque"]
    for (label, py), key in zip(python_us.items(), cpp_keys):
        print(f"  {label:<26}{cpp_ns[key] / 1000:>10.2f}{py:>13.2f}")
    print(f"  passivity_torque / rnea in C++: {cpp_ns['passivity_torque'] / cpp_ns['rnea']:.2f}")
    print(f"  GTC torque / rnea in C++:       {cpp_ns['gtc_torque'] / cpp_ns['rnea']:.2f}")
    return 0


def _simulate(args) -> int:
    from pathlib import Path

    from .scenario_file import load_scenario
    from .simulation import SimulationError, simulate

    scenario = load_scenario(args.scenario, duration=args.duration)
    print(f"gtc simulate: {scenario.name}, {scenario.duration:g} s at {1 / scenario.dt:g} Hz", flush=True)
    failed = None
    try:
        result = simulate(scenario)
    except SimulationError as e:
        failed, result = e, e.result
    out = Path(args.out)
    result.save(out)
    if result.t.size:
        result.plot(out / "result.png")
    print(result.summary())
    print(f"  wrote {out}/results.npz, results.csv, metrics.json, result.png")
    if failed is not None:
        print(f"gtc: error: {failed}", file=sys.stderr)
        return 1
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="gtc",
        description="Passivity-based trajectory tracking (GTC, PD+, Slotine-Li) for torque-controlled arms.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"gtc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("info", help="summary of a robot model: joints, limits, mass, dynamics timing")
    p.add_argument("robot", help="'lwr4plus', an example-robot-data arm (panda, ur5, kinova, ...) or a URDF path")
    p.add_argument("--inertia", default="identified", choices=["identified", "cad"], help="LWR inertial set")
    p.add_argument("--lock", nargs="*", metavar="JOINT", help="joints to lock at 0 (URDF path only)")
    p.add_argument("--ee-frame", help="end-effector frame (URDF path only)")
    p.add_argument("--armature", help="reflected rotor inertia per joint [kg m^2], comma-separated or one value")
    p.add_argument("--repetitions", type=int, default=31, help="timing repetitions (default 31)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_info)

    p = sub.add_parser("simulate", help="run a scenario file (TOML): results, a plot and a summary")
    p.add_argument("scenario", help="scenario file (see gtc.scenario_file for the keys)")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--duration", type=float, help="override the file's duration [s]")
    p.set_defaults(func=_simulate)

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as e:
        print(f"gtc: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
