"""The `gtc` command line: a thin layer over the library."""

from __future__ import annotations

import argparse
import json
import re
import sys
import time

import numpy as np


def _load_robot(args, robot_option: str = "robot"):
    """The robot of `gtc info ROBOT` / `gtc gains --robot`; a ValueError names the
    option (robot_option for a model that does not load: a missing file, bad URDF)."""
    from .simulation.scenario_file import resolve_robot

    armature = None if args.armature is None else _numbers("--armature", args.armature)
    try:
        return resolve_robot(args.robot, inertia=args.inertia, locked_joints=args.lock or (),
                             ee_frame=args.ee_frame, armature=armature, physical=args.physical)
    except ValueError as e:  # name the command-line option
        msg = str(e)
        for key, option in (("robot:", robot_option), ("inertia:", "--inertia"), ("locked_joints:", "--lock"),
                            ("frame:", "--ee-frame"), ("armature", "--armature"), ("physical:", "--physical")):
            if msg.startswith(key):
                raise ValueError(f"{option}{msg[len(key):]}" if key == "armature" else f"{option}:{msg[len(key):]}") from None
        raise ValueError(f"{robot_option}: {msg}") from None
    except FileNotFoundError as e:
        raise ValueError(f"{robot_option}: {e}") from None


def _numbers(option: str, text: str) -> list:
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"{option}: expected comma-separated numbers, got {text!r}") from None


def _time_call(f, repetitions: int) -> float:
    """Median time of one call [us] over `repetitions` batches of 20 calls."""
    samples = []
    for _ in range(repetitions):
        t0 = time.perf_counter()
        for _ in range(20):
            f()
        samples.append((time.perf_counter() - t0) / 20)
    return float(np.median(samples)) * 1e6


# the most timing repetitions `gtc info` takes (each is about 15 ms of calls on a laptop)
REPETITIONS_LIMIT = 1000


def _info(args) -> int:
    try:
        return _info_of(args)
    except ValueError as e:
        raise _as_option(e) from None


def _info_of(args) -> int:
    from . import _core
    from .control.joint import GTC

    # the timings' cost grows with --repetitions: refused before the model loads
    if not 1 <= args.repetitions <= REPETITIONS_LIMIT:
        raise ValueError(f"--repetitions: expected a whole number from 1 to {REPETITIONS_LIMIT} (timing batches; about "
                         f"15 ms each), got {args.repetitions}")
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
        "physical_violations": [{"link": v.link, "condition": v.condition} for v in robot.physical_violations],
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
    if robot.physical_violations:
        print()
        print(f"  links that are not physically consistent (loaded with physical='{robot.physical}'):")
        for v in robot.physical_violations:
            print(f"    {v.link}: fails {v.condition}")
    print()
    print("  dynamics call timing (median; random state; one core)")
    print(f"  {'call':<26}{'C++ [us]':>10}{'Python [us]':>13}")
    cpp_keys = ["mass_matrix", "coriolis_matrix", "gravity", "rnea", "passivity_torque", "gtc_torque"]
    for (label, py), key in zip(python_us.items(), cpp_keys):
        print(f"  {label:<26}{cpp_ns[key] / 1000:>10.2f}{py:>13.2f}")
    print(f"  passivity_torque / rnea in C++: {cpp_ns['passivity_torque'] / cpp_ns['rnea']:.2f}")
    print(f"  GTC torque / rnea in C++:       {cpp_ns['gtc_torque'] / cpp_ns['rnea']:.2f}")
    return 0


def _parse_gain(name: str, text: str, n: int, H=None) -> np.ndarray:
    """'1,2,3', '30' or, for K, '100H' / '-30H' (a multiple of H)."""
    t = text.strip()
    try:
        if t.upper().endswith("H"):
            if H is None or np.ndim(H) != 1:
                raise ValueError
            vals = [float(t[:-1] or 1.0)]
        else:
            vals = [float(x) for x in t.split(",")]
    except ValueError:
        raise ValueError(f"--{name}: expected a number, {n} comma-separated numbers{' or a multiple of H like 100H' if name == 'K' else ''}, got {text!r}") from None
    # a value that is not finite is refused here, named as given (not as what it makes of K = 100H)
    bad = [v for v in vals if not np.isfinite(v)]
    if bad:
        raise ValueError(f"--{name}: expected finite numbers, got {text!r}")
    if t.upper().endswith("H"):
        with np.errstate(over="ignore"):
            K = vals[0] * H
        if not np.all(np.isfinite(K)):
            raise ValueError(f"--{name}: {text!r} overflows (not finite) with --H up to {np.max(np.abs(H)):.3g}")
        return K
    if len(vals) == 1:
        return np.full(n, vals[0])
    if len(vals) != n:
        raise ValueError(f"--{name}: expected 1 or {n} values, got {len(vals)}")
    return np.array(vals)


# the library's argument names as the options of `gtc gains`
_GAINS_OPTIONS = {"dt": "--dt", "delay_ticks": "--delay-ticks", "velocity_cutoff": "--velocity-cutoff", "alpha": "--alpha",
                  "K": "--K", "H": "--H", "Omega": "--Omega", "K_eff": "--K-eff", "q": "--q", "qd": "--qd",
                  "armature": "--armature"}


def _as_option(e: ValueError) -> ValueError:
    """e with its leading library argument names (dt: ..., K[2]: ..., H, Omega, K: ...) as
    the options of `gtc gains` / `gtc info`; other names (elastic.torque_rate) kept."""
    head, sep, rest = str(e).partition(":")
    names = [re.fullmatch(r"([A-Za-z_.]+)(\[\d+\])?", x.strip()) for x in head.split(",")]
    if not sep or not all(names) or not any(m.group(1) in _GAINS_OPTIONS for m in names):
        return e
    return ValueError(", ".join(_GAINS_OPTIONS.get(m.group(1), m.group(1)) + (m.group(2) or "") for m in names) + sep + rest)


def _decay_text(rate: float) -> str:
    """exp(-c t) for a decay rate c > 0; never a double sign."""
    if not rate > 0:
        raise ValueError(f"rate: expected a decay rate > 0 [1/s], got {rate:.4g}")
    return f"exp(-{rate:.4g} t)"


def _gains(args) -> int:
    try:
        return _gains_of(args)
    except ValueError as e:
        raise _as_option(e) from None


def _gains_of(args) -> int:
    from .analysis import tuning
    from .control.joint import GTC, InertiaScaled

    # the options that are numbers, before any work
    for option, value in (("--dt", args.dt), ("--alpha", args.alpha), ("--velocity-cutoff", args.velocity_cutoff)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise ValueError(f"{option}: expected a finite value > 0{' [Hz]' if option == '--velocity-cutoff' else ''}, got {value}")
    if args.delay_ticks < 0:
        raise ValueError(f"--delay-ticks: expected a whole number >= 0, got {args.delay_ticks}")
    if args.velocity_cutoff is not None and args.plant != "elastic":
        raise ValueError("--velocity-cutoff: applies to --plant elastic only")
    if args.plant == "elastic":
        from .simulation.plant import ElasticJoints

        rate = ElasticJoints.lwr4plus().torque_rate
        inner = rate * args.dt
        if round(inner) < 1 or abs(inner - round(inner)) > 1e-9 * max(1.0, inner):
            raise ValueError(f"--dt: expected a control period that the elastic plant's {rate:g} Hz torque loop divides "
                             f"(torque_rate * dt a whole number), got {args.dt:g} s (torque_rate * dt = {inner:.4g})")
    robot = _load_robot(args, "--robot")
    n = robot.nv
    if args.alpha is not None:
        H = InertiaScaled(args.alpha)
        Omega = np.full(n, args.alpha) if args.Omega is None else _parse_gain("Omega", args.Omega, n)
    else:
        if args.H is None or args.Omega is None:
            raise ValueError("--H and --Omega: both required (or --alpha for H = alpha M, Omega = alpha)")
        H = _parse_gain("H", args.H, n)
        Omega = _parse_gain("Omega", args.Omega, n)
    design = None
    if args.K_eff is not None:
        if args.K is not None:
            raise ValueError("--K and --K-eff: give one of them")
        design = tuning.design_stiffness(_parse_gain("K-eff", args.K_eff, n), H, Omega)
        K = design.K
    else:
        if args.K is None:
            raise ValueError("--K (or --K-eff): required")
        K = _parse_gain("K", args.K, n, None if isinstance(H, InertiaScaled) else H)
    q = np.zeros(n) if args.q is None else _parse_gain("q", args.q, n)
    qd = np.zeros(n) if args.qd is None else _parse_gain("qd", args.qd, n)
    ctrl = GTC(robot, K=K, Omega=Omega, H=H)  # refuses gains without a certificate
    import warnings as _w

    # the sampled-data check first: its work grows with --delay-ticks and is refused before the rest runs
    with _w.catch_warnings():
        _w.simplefilter("ignore")
        if args.plant == "elastic":
            from .simulation.plant import ElasticJoints, _is_lwr4plus

            if not _is_lwr4plus(robot):
                raise ValueError(f"--plant elastic: the built-in elastic joints are the LWR IV+'s (--robot lwr4plus), got {robot.name!r}")
            velocity = "true" if args.velocity_cutoff is None else "filtered_difference"
            sampled = tuning.sampled_data_margin(
                robot, H, Omega, args.dt, K=K, warn=False, plant="elastic", elastic=ElasticJoints.lwr4plus(),
                delay_ticks=args.delay_ticks, velocity=velocity,
                velocity_cutoff=100.0 if args.velocity_cutoff is None else args.velocity_cutoff)
        else:
            sampled = tuning.sampled_data_margin(robot, H, Omega, args.dt, K=K, warn=False, delay_ticks=args.delay_ticks)
    eff = tuning.effective_gains(robot, ctrl, q, qd)
    Keff = tuning.inertia_stiffness(robot, H.alpha, K, q) if isinstance(H, InertiaScaled) else tuning.contact_stiffness(K, H, Omega)
    rate = tuning.convergence_rate(robot, K, Omega, H) if np.all(K > 0) else None
    margin, radius = sampled.ratio, sampled.radius
    h_diag = np.diag(tuning._H_matrix(robot, H, q))
    gamma = K / (h_diag * Omega)
    meaning = {
        "proposition_1": "K > 0: V_GTC of (15) decays (Prop. 1)",
        "sliding_variable": "K >= 0: s decays with V = s^T M s / 2, q_err follows through (14) (Remark 2)",
        "gamma": "H constant diagonal, K = gamma H Omega with gamma > -1: V*_GTC of (23) decays (eq. 26)",
        "pd_plus": "Omega = 0, K > 0: PD+ (eq. 3)",
    }
    info = {
        "robot": robot.name, "source": robot.source, "joints": robot.joint_names,
        "K": K.tolist(), "Omega": Omega.tolist(),
        "H": h_diag.tolist() if not isinstance(H, InertiaScaled) else f"{H.alpha} M(q)",
        "gamma": gamma.tolist(), "K_eff": Keff.tolist(), "certificate": ctrl.certificate,
        "certificate_meaning": meaning[ctrl.certificate],
        "q": q.tolist(), "qd": qd.tolist(), "effective_P": eff.P.tolist(), "effective_D": eff.D.tolist(),
        "deflection_per_Nm": np.diag(np.linalg.inv(Keff)).tolist() if np.all(np.linalg.eigvalsh((Keff + Keff.T) / 2) > 0) else None,
        "sampled_data_ratio": margin.tolist(), "sampled_data_radius": radius.tolist(), "dt": args.dt,
        "plant": args.plant, "delay_ticks": args.delay_ticks,
    }
    if args.plant == "elastic":
        info["sampled_data_rate"] = sampled.rate.tolist()
        info["sampled_data_frequency"] = sampled.frequency.tolist()
    if rate is not None:
        info["convergence"] = {
            "rate": rate.rate, "rate_s": rate.rate_s, "rate_q": rate.rate_q,
            "M_min": rate.M_min.value, "M_min_q": rate.M_min.q.tolist(),
            "M_max": rate.M_max.value, "M_max_q": rate.M_max.q.tolist(), "H_min": rate.H_min, "method": rate.method,
        }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"{robot.name}  ({robot.source})")
    print(f"  certificate: {ctrl.certificate}: {meaning[ctrl.certificate]}")
    if design is not None:
        print("  K designed from K_eff by eq. (22): K = K_eff - H Omega")
    print()
    print(f"  {'joint':<14}{'K':>10}{'Omega':>8}{'H':>10}{'gamma':>9}{'K_eff':>10}{'defl.':>10}{'dt ratio':>10}{'ZOH radius':>12}")
    print(f"  {'':<14}{'[Nm/rad]':>10}{'[1/s]':>8}{'[Nms/rad]':>10}{'':>9}{'[Nm/rad]':>10}{'[mrad/Nm]':>10}{'(< 2)':>10}{'(< 1)':>12}")
    defl = info["deflection_per_Nm"]
    for j, name in enumerate(robot.joint_names):
        d = f"{1e3 * defl[j]:10.3f}" if defl is not None else f"{'inf':>10}"
        print(f"  {name:<14}{K[j]:10.1f}{Omega[j]:8.1f}{h_diag[j]:10.3f}{gamma[j]:9.2f}{Keff[j, j]:10.1f}{d}{margin[j]:10.2f}{radius[j]:12.4f}")
    print()
    print(f"  effective gains at q = {np.array2string(q, precision=3)} rad, qd = {np.array2string(qd, precision=3)} rad/s (Table 1, {eff.law}):")
    print("    diag P [Nm/rad]  " + " ".join(f"{x:9.1f}" for x in np.diag(eff.P)))
    print("    diag D [Nms/rad] " + " ".join(f"{x:9.2f}" for x in np.diag(eff.D)))
    if rate is not None:
        print()
        print(f"  convergence (17)-(21): V_GTC(t) <= V(0) {_decay_text(rate.rate)}   [1/s]")
        print(f"    from 2 inf lambda_min(H) / sup lambda_max(M) = {rate.rate_s:.4g} and 2 lambda_min(K Omega) / lambda_max(K) = {rate.rate_q:.4g}")
        print(f"    inf lambda_min(M) = {rate.M_min.value:.4g} kg m^2 at q = {np.array2string(rate.M_min.q, precision=2)}")
        print(f"    sup lambda_max(M) = {rate.M_max.value:.4g} kg m^2 at q = {np.array2string(rate.M_max.q, precision=2)}")
        print(f"    ({rate.method})")
    else:
        print()
        print("  convergence (17)-(21): no rate (needs K > 0)")
    if args.plant == "elastic":
        print()
        print(f"  elastic plant (gtc.ElasticJoints.lwr4plus(), torque loop at 3 kHz), {args.delay_ticks} tick(s) of delay:"
              " the lifted loop's slowest mode per joint")
        print("    rate [1/s]       " + " ".join(f"{x:9.2f}" for x in sampled.rate))
        print("    frequency [Hz]   " + " ".join(f"{x:9.1f}" for x in sampled.frequency))
        print(f"    {'stable' if sampled.stable else 'NOT stable'}: every radius {'below' if sampled.stable else 'not below'} 1"
              " (the dt ratio uses the link plus shaped motor inertia)")
    worst = int(np.argmax(np.maximum(margin / 2, radius)))
    if margin[worst] >= 1.5 or radius[worst] >= 1.0:
        print(f"\n  WARNING: on joint {robot.joint_names[worst]} dt (H + M Omega) / M = {margin[worst]:.2f} and the zero-order-hold"
              f" radius is {radius[worst]:.3f} at dt = {args.dt} s: the sampled loop is at or past its limit"
              " (lower the gains there, or model the rotor inertia)")
    return 0


def _simulate(args) -> int:
    from pathlib import Path

    from ._results_dir import check_writable
    from .simulation.scenario_file import load_scenario
    from .simulation.scenario import SimulationError, check_memory, simulate

    from .control.task import TaskGTC
    from .control.trajectory import check_limits

    scenario = load_scenario(args.scenario, duration=args.duration)
    if args.log_every is not None:
        import dataclasses

        scenario = dataclasses.replace(scenario, log_every=args.log_every)
    # refuse a target folder or a run size that cannot work before computing anything
    check_writable(args.out, "--out", "result")
    check_memory(scenario)
    if args.replay:  # the page's size, before the run
        from .viz.replay import check_page

        check_page(scenario.duration, scenario.robot.nv, args.fps, "--fps")
    print(f"gtc simulate: {scenario.name}, {scenario.duration:g} s at {1 / scenario.dt:g} Hz", flush=True)
    if not isinstance(scenario.controller, TaskGTC):
        # the limits at the control ticks (at most 10^5 of them, evenly spread, on a long run)
        ticks = int(round(scenario.duration / scenario.dt))
        stride = max(1, -(-ticks // 100_000))
        t = np.arange(0, ticks, stride) * scenario.dt
        for v in check_limits(scenario.robot, scenario.trajectory, t):
            print(f"  warning: the trajectory breaks a limit: {v}", flush=True)
    failed = None
    try:
        result = simulate(scenario)
    except SimulationError as e:
        failed, result = e, e.result
    out = Path(args.out)
    # all files in one swap (gtc._results_dir), the replay page too
    result.save(out, plot=True, replay={"fps": args.fps} if args.replay else None)
    print(result.summary())
    files = ["results.npz", "results.csv", "metrics.json"] + (["result.png"] if result.t.size else []) + \
        (["robot.urdf", "replay.json"] if result.replay_info is not None else []) + \
        (["replay.html"] if args.replay and result.t.size else [])
    print(f"  wrote {out}/" + ", ".join(files))
    if failed is not None:
        print(f"gtc: error: {failed}", file=sys.stderr)
        return 1
    return 0


def _replay(args) -> int:
    from pathlib import Path

    from ._results_dir import ResultsDirError, check_file_writable, read_manifest
    from .simulation.scenario import Result
    from .viz.replay import write_replay

    folder = Path(args.result_dir)
    if not (folder / "results.npz").is_file():
        raise ValueError(f"RESULT_DIR: expected a folder written by Result.save (with results.npz), got {args.result_dir}")
    # every target checked before anything is loaded or drawn
    inside = args.o is None
    if inside:  # into the results folder: only a gtc one, which then lists the page
        if read_manifest(folder) is None:
            raise ResultsDirError(f"RESULT_DIR: '{folder}' is not a gtc results folder (no gtc-manifest.json): the page "
                                  "is not written into it; give -o FILE")
        out, name = folder / "replay.html", "RESULT_DIR"
    else:
        out, name = Path(args.o), "-o"
    check_file_writable(out, "replay", name)
    result = Result.load(folder)
    if not (np.isfinite(args.fps) and args.fps > 0):
        raise ValueError(f"--fps: expected a finite value > 0 [1/s], got {args.fps}")
    from .viz.replay import check_page_size

    check_page_size([result], args.fps, name="--fps")
    try:
        page = write_replay(result, out, title=args.title, fps=args.fps, name=name)
    except ImportError as e:
        raise SystemExit(f"gtc: error: {e}") from None
    print(f"gtc replay: {result.name}, {result.t.size} ticks -> {page} ({page.stat().st_size / 1e6:.1f} MB)")
    return 0


def _run(args) -> int:
    from pathlib import Path

    from ._results_dir import check_writable
    from .hardware import franka
    from .simulation.scenario_file import load_scenario

    scenario = load_scenario(args.scenario, duration=args.duration)
    spec = scenario.hardware or franka.FrankaSpec()
    changes = {k: v for k, v in (("realtime", args.realtime), ("model_check", args.model_check)) if v is not None}
    if args.recover:
        changes["recover"] = True
    if changes:
        import dataclasses

        spec = dataclasses.replace(spec, **changes)
    ip = args.robot_ip or spec.robot_ip
    if ip is None:
        raise ValueError("--robot-ip: expected the robot's address (or robot_ip in the file's [hardware] table), got none")
    check_writable(args.out, "--out")  # before anything moves
    print(f"gtc run: {scenario.name} on the robot at {ip}, {scenario.duration:g} s at 1 kHz "
          f"({type(scenario.controller).__name__})", flush=True)
    try:
        result = franka.run(scenario, robot_ip=ip, hardware=spec, progress=lambda s: print(s, flush=True),
                            raise_on_failure=False)
    except franka.RobotRunError as e:
        print(f"gtc: error: {e}", file=sys.stderr)
        return 1
    out = Path(args.out)
    result.save(out, plot=True)
    print(result.summary())
    h = result.hardware
    lt = h["loop_time"]
    print(f"  loop (read -> law -> write): p50 {lt['p50_us']:.0f} us, p99 {lt['p99_us']:.0f} us, max {lt['max_us']:.0f} us; "
          f"success rate >= {h['success_rate_min']:.3f}; lost ticks {h['lost_ticks']}")
    print(f"  command filter: rate-limited on {h['rate_limited_ticks']} ticks, saturated on {h['saturated_ticks']}"
          + (f"; BROKEN: {'; '.join(h['filter_check'])}" if h["filter_check"] else ""))
    print(f"  wrote {out}/ (results.npz, results.csv, metrics.json, hardware.json, hardware.npz"
          + (", result.png" if result.t.size else "") + ")")
    if not result.success:
        print(f"gtc: error: {result.message}", file=sys.stderr)
        return 130 if result.message.startswith("interrupted") else 1
    return 0


def _compare(args) -> int:
    from pathlib import Path

    from ._results_dir import check_writable
    from .simulation.scenario import Result
    from .viz.compare import comparison_text, compare_results, write_comparison

    if len(args.result_dirs) < 2:
        raise ValueError(f"RESULT_DIR: expected at least two result folders to compare, got {len(args.result_dirs)}")
    labels = args.labels.split(",") if args.labels else [Path(d).name for d in args.result_dirs]
    if len(labels) != len(args.result_dirs) or len(set(labels)) != len(labels):
        raise ValueError(f"--labels: expected {len(args.result_dirs)} distinct comma-separated labels, got {args.labels!r}")
    check_writable(args.out, "--out")
    results = {label: Result.load(d) for label, d in zip(labels, args.result_dirs)}
    numbers = compare_results(results)
    write_comparison(results, args.out, title=args.title, notes=args.note or ())
    print(comparison_text(numbers))
    print(f"  wrote {Path(args.out)}/compare.html, compare.png, compare.json")
    return 0


def _identify(args) -> int:
    from pathlib import Path

    from .identification import IdentificationError, identify, load_run, prior_robot, validate, validation_text
    from .models.robot import Robot

    from .identification.output import check_writable

    check_writable(args.o, "-o")  # before any run is read or any work done
    if args.plots is not None:
        from ._results_dir import check_file_writable
        from .identification.plots import PLOT_KIND

        if not args.validate:
            raise ValueError(f"--plots: expected --validate RUN_DIR too (the figure is of the held-out run), got --plots "
                             f"{args.plots!r} alone")
        if not args.plots.endswith(".png"):
            raise ValueError(f"--plots: expected a file name ending in .png, got {args.plots!r}")
        check_file_writable(args.plots, PLOT_KIND, "--plots")
    options = dict(cutoff=args.cutoff, derivatives=args.derivatives)
    runs = [load_run(d, **options) for d in args.run_dirs]
    held_out = load_run(args.validate, **options) if args.validate else None
    prior = Robot.from_urdf(args.urdf, physical="ignore") if args.urdf else prior_robot(args.run_dirs[0])
    try:
        ident = identify(runs, prior, coulomb_velocity=args.coulomb_velocity, allow_unexcited=args.allow_unexcited,
                         lambdas=_numbers("--lambdas", args.lambdas) if args.lambdas else None)
    except (ImportError, IdentificationError) as e:  # a missing extra, a solver failure: one line
        raise ValueError(str(e)) from None
    ols = ident.ols
    print(f"{prior.name}: {sum(r.q.shape[0] for r in runs)} samples from {len(runs)} run(s); "
          f"{ident.base.rank} base parameters of {len(ident.base.names)}, cond(Y_base) {ols.condition:.3g}, "
          f"residual sigma {ols.sigma:.4g} Nm")
    if ols.unexcited:
        print(f"  {len(ols.unexcited)} direction(s) not excited by the data (left to the prior): "
              + "; ".join(ols.unexcited[:6]) + ("; ..." if len(ols.unexcited) > 6 else ""))
    if args.verbose:
        print(ols.table())
    lows = ident.min_eigenvalues(ident.theta_ols)
    bad = [f"body {b} ({v:.3g})" for b, v in enumerate(lows) if v <= 0]
    print("  OLS: " + ("physically consistent" if not bad else "NOT physically consistent: min eigenvalue of P <= 0 for "
                       + ", ".join(bad)))
    print(f"  consistent estimate: lambda {ident.lam:.3g} (held-out torque RMS "
          + ", ".join(f"{k:.0e}: {v:.4g}" for k, v in ident.lambda_scores.items()) + " Nm)")
    e = ident.extras(ident.theta)
    print(f"  {'joint':<16}{'armature':>12}{'viscous':>12}{'Coulomb':>12}")
    print(f"  {'':<16}{'[kg m^2]':>12}{'[Nm s/rad]':>12}{'[Nm]':>12}")
    for j, name in enumerate(prior.joint_names):
        print(f"  {name:<16}{e['armature'][j]:>12.4g}{e['viscous'][j]:>12.4g}{e['coulomb'][j]:>12.4g}")
    urdf, side = ident.write(args.o)
    print(f"  wrote {urdf} and {side}")
    if held_out is not None:
        v = validate(ident, held_out)
        print(validation_text(v))
        if args.plots is not None:
            from .identification.plots import plot_validation

            print(f"  wrote {plot_validation(v, args.plots, '--plots')} (measured and predicted torque per joint)")
    return 0


def _excite(args) -> int:
    from pathlib import Path

    from ._results_dir import check_file_writable, file_marker, write_file
    from .identification.excitation import excite, scenario_text
    from .simulation.scenario_file import load_scenario

    if not args.o.endswith(".toml"):
        raise ValueError(f"-o: expected a file name ending in .toml, got {args.o!r}")
    check_file_writable(args.o, "scenario", "-o")  # before the optimization
    sc = load_scenario(args.scenario)
    q0 = sc.trajectory.sample(0.0)[0][0] if sc.q0 is None else sc.q0
    ex = excite(sc.robot, q0, period=args.period, harmonics=args.harmonics, samples=args.samples, margin=args.margin,
                velocity_scale=args.velocity_scale, max_acceleration=args.max_acceleration,
                torque_scale=args.torque_scale, iterations=args.iterations, seed=args.seed)
    text = f"# {file_marker('scenario')}\n" + scenario_text(Path(args.scenario).read_text(), ex, args.periods)
    write_file(Path(args.o), text, "scenario", "-o")
    print(f"{sc.robot.name}: {args.harmonics} harmonics of a {args.period:g} s period around the scenario's start; "
          f"cond(Y_base) {ex.initial_condition:.4g} -> {ex.condition:.4g}")
    print(f"  wrote {args.o} ({args.periods} period(s), {args.periods * args.period:g} s; the input's robot, controller, "
          "plant and [hardware] kept); self-collision is not checked")
    return 0


_OUT_HELP = ("created, or replaced whole if gtc wrote it (it lists its files in gtc-manifest.json); "
             "a folder holding any other file is refused, and nothing is deleted")


def _connect(address: str):
    """A Dask client of the scheduler at `address`, or a clear error within
    SCHEDULER_TIMEOUT seconds."""
    from dask.distributed import Client

    try:
        return Client(address, timeout=SCHEDULER_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ValueError(f"--scheduler: cannot reach a Dask scheduler at {address!r}: {reason}") from None


def _reproduce(args) -> int:
    from ._results_dir import check_writable
    from .paper.report import PARTS, PLANTS, reproduce, verdict_columns_text, verdict_table_text

    only = PARTS if args.only is None else tuple(x.strip() for x in args.only.split(",") if x.strip())
    plants = tuple(x.strip() for x in args.plants.split(",") if x.strip())
    bad = [p for p in plants if p not in PLANTS]
    if bad or not plants:
        raise ValueError(f"--plants: expected some of {', '.join(PLANTS)}, got {args.plants!r}")
    check_writable(args.out, "--out", "report")  # before the experiments run
    print(f"gtc reproduce: the paper's Sec. 4 on a simulated KUKA LWR IV+ ({', '.join(only)}; "
          f"{' and '.join(plants)} plant)", flush=True)
    res = reproduce(args.out, only=only, quick=args.quick, progress=lambda s: print("  " + s, flush=True), plants=plants)
    for plant, verdicts in res["columns"].items():
        print(f"\n{plant} plant:")
        print(verdict_table_text(verdicts))
    if len(res["columns"]) > 1:
        print("\nthe verdict table:")
        print(verdict_columns_text(res["columns"]))
    times = "" if res["elapsed_elastic"] is None else f"; elastic plant {res['elapsed_elastic']:.1f} s of it"
    print(f"\n  report: {res['out'] / 'report.html'}  ({res['elapsed']:.1f} s{times})")
    if res.get("adaptation_elapsed") is not None:
        print(f"  of which the adaptation section: {res['adaptation_elapsed']:.1f} s")
    return 0


SCHEDULER_TIMEOUT = 8.0  # [s] to reach a --scheduler


def _sweep(args) -> int:
    import shlex
    from pathlib import Path

    from ._results_dir import write_into
    from .analysis.sweep import SweepInterrupted, best_table, check_out, load_sweep, plots, run_sweep

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers: expected a whole number >= 1 (LocalCluster worker processes), got {args.workers}")
    if args.workers is not None and (args.scheduler or args.serial):
        raise ValueError(f"--workers: sets the LocalCluster's size; not with {'--scheduler' if args.scheduler else '--serial'}")
    if args.scheduler and args.serial:
        raise ValueError("--serial: runs in this process; not with --scheduler")
    # the folder first (before the points are checked), then again with the sweep's identity
    check_out(args.out, resume=args.resume, name="--out")
    spec = load_sweep(args.sweep)
    check_out(args.out, spec, resume=args.resume, name="--out")
    print(f"gtc sweep: {spec.name}, {len(spec.points)} points in batches of {spec.batch}", flush=True)
    client = None
    if args.scheduler:
        client = _connect(args.scheduler)
    try:
        res = run_sweep(spec, args.out, client=client, workers=args.workers, resume=args.resume, serial=args.serial,
                        _name="--out")
    except SweepInterrupted as e:
        again = ["gtc", "sweep", args.sweep, "--out", args.out, "--resume"]
        again += ["--scheduler", args.scheduler] if args.scheduler else []
        again += ["--workers", str(args.workers)] if args.workers is not None else []
        again += ["--serial"] if args.serial else []
        print(f"gtc: interrupted: {e.saved} of {e.total} points saved in {e.results}; "
              f"to continue: {shlex.join(again)}", file=sys.stderr)
        return 130
    finally:
        if client is not None:
            client.close()
    rows = res["rows"]
    out = Path(args.out)
    bad = [r for r in rows if r["diverged"] or r["error"]]
    if any(r["error"] and not r["diverged"] for r in rows):
        first = next(r for r in rows if r["error"] and not r["diverged"])
        print(f"  an invalid point, e.g.: {first['error']}")
    print(f"  {res['computed']} rollouts in {res['elapsed']:.1f} s ({res['computed'] / max(res['elapsed'], 1e-9):.1f}/s); "
          f"{len(rows)} points in {out / 'results'}; {len(bad)} diverged or invalid")
    lines, table = best_table(spec, rows)
    for line in lines:
        print("  " + line)
    # gtc's own files in its sweep folder: atomic, listed in its manifest
    write_into(out, "best.csv", table.encode(), name="--out")
    for f in plots(rows, out, name="--out"):
        print(f"  wrote {out / f}")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse that reads a value starting with '-' and a digit ('-30H', '-0.5,0.2',
    '-1e-3') as a value: argparse's own test takes only plain negative numbers, and
    no option of gtc starts with a single dash and a digit. Subparsers inherit it."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?\d")


def main(argv=None) -> int:
    parser = _Parser(
        prog="gtc",
        description="Passivity-based trajectory tracking (GTC, PD+, Slotine-Li) for torque-controlled arms.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"gtc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("info", help="summary of a robot model: joints, limits, mass, dynamics timing")
    p.add_argument("robot", help="'lwr4plus', an example-robot-data arm (panda, ur5, kinova, ...) or a URDF path")
    p.add_argument("--inertia", choices=["identified", "cad"], help="LWR inertial set (lwr4plus only; default identified)")
    p.add_argument("--physical", choices=["check", "warn", "ignore"],
                   help="links that are not physically consistent: refuse the model (check, the default for a URDF), "
                        "load it with a warning, or load it silently (the default for the identified LWR)")
    p.add_argument("--lock", nargs="*", metavar="JOINT", help="joints to lock at 0 (for a built-in arm, besides its own)")
    p.add_argument("--ee-frame", help="end-effector frame (default: the arm's own, or the link of the last joint)")
    p.add_argument("--armature", help="reflected rotor inertia per joint [kg m^2], comma-separated or one value")
    p.add_argument("--repetitions", type=int, default=31, help=f"timing repetitions, 1 to {REPETITIONS_LIMIT} (default 31)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_info)

    p = sub.add_parser("gains", help="effective gains, contact stiffness, certificate and convergence rate of GTC gains")
    p.add_argument("--robot", dest="robot", default="lwr4plus", help="'lwr4plus' (default), an example-robot-data arm or a URDF path")
    p.add_argument("--inertia", choices=["identified", "cad"], help="LWR inertial set (lwr4plus only; default identified)")
    p.add_argument("--physical", choices=["check", "warn", "ignore"],
                   help="links that are not physically consistent: refuse the model (check, the default for a URDF), "
                        "load it with a warning, or load it silently (the default for the identified LWR)")
    p.add_argument("--armature", help="reflected rotor inertia per joint [kg m^2]")
    p.add_argument("--lock", nargs="*", metavar="JOINT", help=argparse.SUPPRESS)
    p.add_argument("--ee-frame", help=argparse.SUPPRESS)
    p.add_argument("--K", help="stiffness [Nm/rad]: values, one value, or a multiple of H (100H, -30H)")
    p.add_argument("--K-eff", dest="K_eff", help="desired contact stiffness [Nm/rad]: K = K_eff - H Omega (eq. 22)")
    p.add_argument("--Omega", help="[1/s], values or one value")
    p.add_argument("--H", help="[Nms/rad], values or one value (diagonal)")
    p.add_argument("--alpha", type=float, help="H = alpha M(q), Omega = alpha (eqs. 27-28) instead of --H")
    p.add_argument("--q", help="configuration for the effective gains [rad] (default 0)")
    p.add_argument("--qd", help="velocity for the effective gains [rad/s] (default 0)")
    p.add_argument("--dt", type=float, default=1e-3, help="control period for the sampled-data check [s]")
    p.add_argument("--plant", default="rigid", choices=["rigid", "elastic"],
                   help="sampled-data check on the rigid arm or on elastic joints behind the torque loop (LWR IV+)")
    p.add_argument("--delay-ticks", dest="delay_ticks", type=int, default=0,
                   help="measurement delay [control ticks]; the check's work grows with it (tuning.SAMPLED_DATA_WORK_LIMIT)")
    p.add_argument("--velocity-cutoff", dest="velocity_cutoff", type=float,
                   help="elastic: velocity from a filtered difference at this cutoff [Hz] (default: the true velocity)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_gains)

    p = sub.add_parser("reproduce", help="the paper's Section 4 in simulation: figures, tables, verdicts, report")
    p.add_argument("--out", default="gtc-report", help="output folder (default: gtc-report); " + _OUT_HELP)
    p.add_argument("--only", help="comma-separated parts: exp1, exp2, exp3, theory, task, adaptation (default: all)")
    p.add_argument("--quick", action="store_true", help="short runs (same gains): a check, not the reproduction")
    p.add_argument("--plants", default="rigid,elastic",
                   help="comma-separated plants of the verdict table: rigid, elastic (default: both)")
    p.set_defaults(func=_reproduce)

    p = sub.add_parser("sweep", help="a grid / random sweep of rollouts on Dask (LocalCluster or --scheduler)")
    p.add_argument("sweep", help="sweep file (TOML; see gtc.analysis.sweep)")
    p.add_argument("--out", default="sweep-out",
                   help="output folder (default: sweep-out): a new or empty folder, given a gtc-manifest.json; a folder "
                        "holding any other file, the working directory, or a sweep folder without --resume is refused")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--resume", action="store_true",
                   help="continue the gtc sweep folder --out (same base scenario and duration): skip its finished points")
    p.add_argument("--serial", action="store_true", help="no Dask: run in this process (for comparison)")
    p.set_defaults(func=_sweep)

    p = sub.add_parser("simulate", help="run a scenario file (TOML): results, a plot and a summary")
    p.add_argument("scenario", help="scenario file (TOML; its keys: the docs' scenario-file page, from gtc.simulation.scenario_file.KEYS)")
    p.add_argument("--out", default="out", help="output folder (default: out); " + _OUT_HELP)
    p.add_argument("--duration", type=float, help="override the file's duration [s]")
    p.add_argument("--replay", action="store_true", help="also write a 3D replay, replay.html (needs meshcat)")
    p.add_argument("--fps", type=float, default=30.0, help="replay frames per second of simulated time (default 30)")
    p.add_argument("--log-every", dest="log_every", type=int, metavar="N",
                   help="keep every N-th control tick in the results (and the last one), for long runs")
    p.set_defaults(func=_simulate)

    p = sub.add_parser("run", help="run a scenario file on a Franka FR3 (pylibfranka): a results folder like simulate's")
    p.add_argument("scenario", help="scenario file (TOML) with an optional [hardware] table")
    p.add_argument("--robot-ip", dest="robot_ip", help="the robot's address (overrides the file's robot_ip)")
    p.add_argument("--out", default="out", help="output folder (default: out); " + _OUT_HELP)
    p.add_argument("--duration", type=float, help="override the file's duration [s]")
    p.add_argument("--realtime", choices=["auto", "enforce", "ignore"],
                   help="libfranka's real-time mode (default: the file's, else auto: ignore on loopback only)")
    p.add_argument("--model-check", dest="model_check", choices=["refuse", "warn", "off"],
                   help="the start-up model comparison (default: the file's, else refuse)")
    p.add_argument("--recover", action="store_true", help="automatic_error_recovery() before the motion")
    p.set_defaults(func=_run)

    p = sub.add_parser("compare", help="result folders side by side (prediction against measurement): a page and numbers")
    p.add_argument("result_dirs", nargs="+", metavar="RESULT_DIR", help="folders of gtc simulate / gtc run (two or more)")
    p.add_argument("--out", default="compare", help="output folder (default: compare); " + _OUT_HELP)
    p.add_argument("--labels", help="comma-separated labels, one per folder (default: the folder names)")
    p.add_argument("--title", help="the page's title")
    p.add_argument("--note", action="append", help="a reason for a difference, shown on the page (repeatable)")
    p.set_defaults(func=_compare)

    p = sub.add_parser("excite", help="an excitation trajectory for identification (Fourier series, min cond(Y_base))")
    p.add_argument("scenario", metavar="SCENARIO.toml", help="the scenario whose robot, controller, plant and [hardware] to keep")
    p.add_argument("-o", metavar="EXCITE.toml", required=True, help="the scenario file written")
    p.add_argument("--period", type=float, default=10.0, help="the base period P [s] (default 10)")
    p.add_argument("--harmonics", type=int, default=5, help="harmonics per joint, periods P, P/2, ... (default 5)")
    p.add_argument("--periods", type=int, default=3, help="repetitions in the file's duration (default 3)")
    p.add_argument("--samples", type=int, default=200, help="samples per period for cond and the limits (default 200)")
    p.add_argument("--margin", type=float, default=0.1, help="distance kept from the position limits [rad] (default 0.1)")
    p.add_argument("--velocity-scale", dest="velocity_scale", type=float, default=0.5,
                   help="fraction of the velocity limits (default 0.5)")
    p.add_argument("--max-acceleration", dest="max_acceleration", type=float, default=5.0,
                   help="[rad/s^2] (default 5)")
    p.add_argument("--torque-scale", dest="torque_scale", type=float, default=0.5,
                   help="fraction of the torque limits, rigid-body model (default 0.5)")
    p.add_argument("--iterations", type=int, default=50, help="SLSQP iterations (default 50)")
    p.add_argument("--seed", type=int, default=0, help="the random start's seed")
    p.set_defaults(func=_excite)

    p = sub.add_parser("identify", help="identify a model from run folders: base parameters, a physically consistent URDF")
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="folders of gtc simulate / gtc run")
    p.add_argument("--urdf", metavar="PRIOR", help="the prior model (default: robot.urdf of the first RUN_DIR)")
    p.add_argument("-o", metavar="FILE", required=True,
                   help="the identified URDF (e.g. identified.urdf); armature and friction go next to it in <stem>.gtc.json")
    p.add_argument("--validate", metavar="RUN_DIR", help="a held-out run: torque prediction per joint, prior / OLS / consistent")
    p.add_argument("--plots", metavar="FILE.png",
                   help="with --validate: a figure of the measured and predicted torque per joint over time (default: none)")
    p.add_argument("--cutoff", type=float, default=20.0, help="low-pass cutoff for q and tau [Hz] (default 20: well above the motion, its tracking transients included)")
    p.add_argument("--derivatives", choices=["filtered", "logged"], default="filtered",
                   help="filtered: qd, qdd from q (default); logged: the logged qd (noise-free simulations)")
    p.add_argument("--coulomb-velocity", dest="coulomb_velocity", type=float, default=0.01,
                   help="the Coulomb column's tanh(qd / v) velocity [rad/s] (default 0.01)")
    p.add_argument("--lambdas", metavar="L1,L2,...",
                   help="the grid for the log-det regularization weight, chosen on held-out blocks of the data "
                        "(default 1e-7, 1e-6, ..., 100)")
    p.add_argument("--allow-unexcited", dest="allow_unexcited", action="store_true",
                   help="continue when some base parameters are not excited (they are left to the prior)")
    p.add_argument("-v", "--verbose", action="store_true", help="print the base parameters with their standard errors")
    p.set_defaults(func=_identify)

    p = sub.add_parser("replay", help="a self-contained 3D replay (HTML) of a saved result folder")
    p.add_argument("result_dir", metavar="RESULT_DIR", help="a folder written by gtc simulate / Result.save")
    p.add_argument("-o", metavar="FILE", help="output page (default: RESULT_DIR/replay.html, listed in its manifest); "
                                              "created, or replaced if gtc wrote it; any other file is refused")
    p.add_argument("--title", help="title shown on the page (default: the run's name)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second of simulated time (default 30)")
    p.set_defaults(func=_replay)

    args = parser.parse_args(argv)
    import warnings

    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        try:
            return args.func(args)
        except (ValueError, FileNotFoundError) as e:
            print(f"gtc: error: {e}", file=sys.stderr)
            return 2
        except BrokenPipeError:  # e.g. piped into head
            sys.stderr.close()
            return 0


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """A warning on the command line: one line, no source location."""
    print(f"gtc: warning: {message}", file=sys.stderr if file is None else file, flush=True)


if __name__ == "__main__":
    sys.exit(main())
