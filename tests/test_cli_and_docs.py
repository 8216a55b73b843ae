"""The command line and the README's snippets run."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import gtc
import gtc.cli

ROOT = Path(__file__).resolve().parents[1]


def test_gtc_info_lwr4plus(capsys):
    assert gtc.cli.main(["info", "lwr4plus", "--repetitions", "3"]) == 0
    out = capsys.readouterr().out
    assert "kuka_lwr4plus" in out and "7 joints" in out
    for name in ["a1", "a2", "e1", "a3", "a4", "a5", "a6"]:
        assert re.search(rf"^\s+{name}\s+revolute", out, re.M), name
    assert "passivity_torque / rnea in C++" in out


def test_gtc_info_json_for_a_urdf_path():
    """gtc info of a URDF path against pin's own model of the same file."""
    import numpy as np
    import pinocchio as pin

    from gtc.models import examples

    path = str(examples.spec("ur5").path())
    res = subprocess.run(
        [sys.executable, "-m", "gtc", "info", path, "--json", "--repetitions", "3"], capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr
    info = json.loads(res.stdout)
    model = pin.buildModelFromUrdf(path)
    assert info["nv"] == model.nv == 6
    assert [j["name"] for j in info["joints"]] == list(model.names[1:])
    np.testing.assert_allclose([j["torque_limit"] for j in info["joints"]], model.effortLimit, rtol=1e-12)
    np.testing.assert_allclose([j["velocity_limit"] for j in info["joints"]], model.velocityLimit, rtol=1e-12)
    np.testing.assert_allclose([j["position_upper"] for j in info["joints"]], model.upperPositionLimit, rtol=1e-12)
    assert info["total_mass_kg"] == pytest.approx(sum(inertia.mass for inertia in model.inertias), rel=1e-12)
    # every dynamics call is timed, in C++ and from Python (their values are machine facts, not checked)
    assert set(info["timing_cpp_ns"]) >= {"mass_matrix", "coriolis_matrix", "gravity", "rnea", "passivity_torque", "gtc_torque"}
    assert len(info["timing_python_us"]) == 6


def test_gtc_info_reports_a_bad_path():
    res = subprocess.run([sys.executable, "-m", "gtc", "info", "/no/arm.urdf"], capture_output=True, text=True)
    assert res.returncode == 2
    assert "URDF file not found or not readable: '/no/arm.urdf'" in res.stderr


def test_readme_python_snippets_run():
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_python_example_loop_runs_and_converges():
    res = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "tracking_loop.py"), "--seconds", "0.5", "--no-sleep"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert "certificate proposition_1" in res.stdout
    # it converges: the arm starts 0.05 rad off; by the last tenth of the run the error is
    # below the K_eff^-1 deflection the loop's own discretization leaves (and far below the start)
    first, last = (float(x) for x in re.search(r"first 10% ([\d.e+-]+), last 10% ([\d.e+-]+)", res.stdout).groups())
    assert first > 0.02 and last < 1e-3 and last < first / 50, res.stdout


def test_benchmark_smoke_run(tmp_path):
    """make bench keeps working: a few repetitions, every table present (no timing asserted)."""
    out = tmp_path / "RESULTS.md"
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--out", str(out)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    text = out.read_text()
    for heading in ["One call, panda", "One call, lwr4plus", "Latency of the C++ GTC tick", "Closed loop at 1 kHz, lwr4plus"]:
        assert heading in text
    # zero heap allocations in the latency loop, for every robot of the table
    table = text[text.index("Latency of the C++ GTC tick"):].split("\n\n")[1].splitlines()
    rows = [r.strip("|").split("|") for r in table[2:] if r.startswith("|")]
    assert sorted(r[0].strip() for r in rows) == ["lwr4plus", "panda"], table
    assert all(r[-1].strip() == "0" for r in rows), table


# command-line arguments ------------------------------------------------------------

H3 = [15, 15, 15, 6, 3, 1.5, 1.5]


def test_negative_values_of_numeric_options_are_values(capsys):
    H = ",".join(map(str, H3))
    assert gtc.cli.main(["gains", "--K", "-20H", "--Omega", "30", "--H", H, "--q", "-0.1,0.2,0,-1.5,0,0.5,0", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["K"] == [-20.0 * h for h in H3]
    assert info["q"] == [-0.1, 0.2, 0.0, -1.5, 0.0, 0.5, 0.0]
    assert info["gamma"] == [-20.0 / 30.0] * 7 and info["certificate"] == "gamma"
    # a list of K values with a leading minus, and one of Omega
    assert gtc.cli.main(["gains", "--K", "-100,-100,-100,-40,-20,-10,-10", "--Omega", "30", "--H", H, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["K"] == [-100.0, -100.0, -100.0, -40.0, -20.0, -10.0, -10.0]
    # a value the library refuses still gets the library's message, not argparse's
    assert gtc.cli.main(["gains", "--K", "-40H", "--Omega", "30", "--H", H]) == 2
    assert "gamma" in capsys.readouterr().err


def test_lock_and_ee_frame_apply_to_built_in_names(capsys):
    import pinocchio as pin

    from gtc.models import examples, lwr4plus

    assert gtc.cli.main(["info", "panda", "--lock", "panda_joint7", "--json", "--repetitions", "1"]) == 0
    info = json.loads(capsys.readouterr().out)
    model = pin.buildModelFromUrdf(str(examples.spec("panda").path()))
    locked = [model.getJointId(j) for j in ("panda_finger_joint1", "panda_finger_joint2", "panda_joint7")]
    reduced = pin.buildReducedModel(model, locked, pin.neutral(model))
    assert info["nv"] == reduced.nv == 6
    assert [j["name"] for j in info["joints"]] == [n for n in reduced.names[1:]]
    assert gtc.cli.main(["info", "lwr4plus", "--lock", "e1", "--ee-frame", "lwr_link_5", "--json", "--repetitions", "1"]) == 0
    info = json.loads(capsys.readouterr().out)
    reduced = pin.buildReducedModel(*(lambda m: (m, [m.getJointId("e1")], pin.neutral(m)))(pin.buildModelFromXML(lwr4plus.urdf("identified"))))
    assert [j["name"] for j in info["joints"]] == list(reduced.names[1:]) and "e1" not in reduced.names
    assert info["ee_frame"] == "lwr_link_5"
    # an unknown joint is refused, naming the option and the joint
    assert gtc.cli.main(["info", "panda", "--lock", "x", "--repetitions", "1"]) == 2
    assert capsys.readouterr().err.startswith("gtc: error: --lock: no movable joint named 'x'; movable joints are 'panda_joint1'")
    assert gtc.cli.main(["info", "panda", "--inertia", "cad", "--repetitions", "1"]) == 2
    assert capsys.readouterr().err.strip() == "gtc: error: --inertia: applies to the built-in 'lwr4plus' only, got inertia = 'cad' for 'panda'"


def test_an_unknown_robot_name_lists_the_built_in_ones(tmp_path, capsys):
    from gtc.models import examples

    names = ", ".join(repr(n) for n in ("lwr4plus", "fr3", "fr3_arm") + examples.NAMES)
    # named as given: the option --robot of gtc gains, the argument robot of gtc info
    for argv, option in ((["gains", "--robot", "nosuch", "--K", "1", "--Omega", "1", "--H", "1"], "--robot"), (["info", "nosuch"], "robot")):
        assert gtc.cli.main(argv) == 2
        assert capsys.readouterr().err.strip() == f"gtc: error: {option}: expected a built-in name ({names}) or a URDF file path, got 'nosuch'"
    # the scenario files use the same names
    f = tmp_path / "s.toml"
    f.write_text((ROOT / "examples" / "lwr_tracking.toml").read_text().replace('model = "lwr4plus"\ninertia = "identified"', 'model = "nosuch"'))
    assert gtc.cli.main(["simulate", str(f), "--out", str(tmp_path / "o")]) == 2
    assert f"robot.model: expected one of {names}, got 'nosuch'" in capsys.readouterr().err


def test_a_seed_out_of_range_is_one_line(tmp_path, capsys):
    import numpy as np

    base = (ROOT / "examples" / "lwr_tracking.toml").read_text()
    for seed in ("-1", str(2**70)):
        f = tmp_path / "s.toml"
        f.write_text(base.replace("seed = 1", f"seed = {seed}"))
        assert gtc.cli.main(["simulate", str(f), "--out", str(tmp_path / "o"), "--duration", "0.01"]) == 2
        err = capsys.readouterr().err
        assert err.strip() == f"gtc: error: {f}: seed: expected a whole number in [0, 2**64), got {seed}"
    robot = gtc.Robot.lwr4plus()
    ctrl = gtc.SlotineLi(robot, Omega=30.0, H=np.array(H3))
    for seed in (-1, 2**64, 2**70, 1.5, True, None):
        with pytest.raises(ValueError, match=r"seed: expected a whole number in \[0, 2\*\*64\)"):
            gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold(np.zeros(7)), duration=0.01, seed=seed)
    # the ends of the range run
    for seed in (0, 2**64 - 1, np.uint64(2**64 - 1)):
        arm = gtc.Robot.lwr4plus(armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
        sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold(np.zeros(7)), duration=0.01, seed=seed,
                          plant=gtc.PlantSpec(robot=arm, measurement=gtc.Measurement(q_noise_std=1e-4)))
        assert gtc.simulate(sc).success


# the README's traps ------------------------------------------------------------------


def test_simulate_warns_before_running_gains_the_plant_cannot_sample():
    """The gains page's example (the paper's Exp. 1 gains on the default plant, no rotor
    inertia, docs/concepts.rst): simulate warns before running; the run indeed runs away on a6."""
    import warnings

    import numpy as np

    from gtc.simulation.scenario import SampledDataWarning

    robot = gtc.Robot.lwr4plus()
    H = np.array([50, 50, 50, 20, 10, 5, 5.0])
    ctrl = gtc.GTC(robot, K=100 * H, Omega=30.0, H=H)
    assert ctrl.certificate == "proposition_1"
    # (started 1 urad off the hold: on an exact model an unperturbed start stays exactly on it)
    q_hold = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0])
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=gtc.Hold(q_hold), duration=0.2, q0=q_hold + 1e-6)
    with pytest.warns(SampledDataWarning, match=r"on joint a6 dt \(H \+ M Omega\) / M = 4\d\.\d .* at dt = 0.001 s, delay 0 ticks"):
        res = gtc.simulate(sc, raise_on_failure=False)
    assert not res.success and "on joint a6" in res.message and res.t[-1] < 0.05
    # with the rotor inertia of the examples the same gains are predicted stable: no warning, and stable
    arm = gtc.Robot.lwr4plus(armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
    ok = gtc.Scenario(robot=robot, controller=ctrl, trajectory=sc.trajectory, duration=0.2, plant=gtc.PlantSpec(robot=arm))
    with warnings.catch_warnings():
        warnings.simplefilter("error", SampledDataWarning)
        assert gtc.simulate(ok).success
    # zero stiffness (K = -H Omega) is the certificate's business: no sampled-data warning for it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        zero = gtc.GTC(robot, K=-30.0 * H, Omega=30.0, H=H, allow_uncertified=True)
        warnings.simplefilter("error", SampledDataWarning)
        gtc.simulate(gtc.Scenario(robot=robot, controller=zero, trajectory=sc.trajectory, duration=0.2,
                                  plant=gtc.PlantSpec(robot=arm)), raise_on_failure=False)
    # one tick of measurement delay with the paper's wrist gains (a finding of the report): predicted
    d = gtc.Scenario(robot=robot, controller=gtc.SlotineLi(robot, Omega=30.0, H=H), trajectory=sc.trajectory, duration=0.2,
                     plant=gtc.PlantSpec(robot=arm, measurement=gtc.Measurement(delay_ticks=1)))
    with pytest.warns(SampledDataWarning, match="delay 1 ticks"):
        gtc.simulate(d, raise_on_failure=False)
    page = (ROOT / "docs" / "concepts.rst").read_text()
    # the page's runaway time is the one this run measures
    ms = round(float(re.search(r"runaway error at t = ([0-9.]+) s", res.message).group(1)) * 1e3)
    assert "SampledDataWarning" in page and f"runs away on a6 within {ms} ms" in " ".join(page.split())
    quoted = re.search(r"print\(check.stable, check.ratio.round\(1\)\)\s+False \[(.*?)\]", page).group(1)
    check = gtc.tuning.sampled_data_margin(robot, H, 30.0, dt=1e-3, K=100 * H, warn=False)
    assert not check.stable and np.array2string(check.ratio.round(1))[1:-1].split() == quoted.split()


def test_the_observer_tutorial_states_what_its_mismatched_run_prints():
    """The observer tutorial explains the numbers of its run on a mismatched plant; they
    are what the snippet gives, and the explanation holds: the observer reads
    tau_ext - (g_plant - g_model)."""
    import contextlib
    import io
    import textwrap

    import numpy as np

    text = (ROOT / "docs" / "tutorials" / "observer.rst").read_text()
    blocks = [textwrap.dedent(b) for b in re.findall(r"\.\. code-block:: python\n\n((?:    .*\n|\n)+)", text)]
    block = next(b for b in blocks if "observer_gain=25.0" in b and "arm.gravity" in b)
    text = " ".join(text.split())
    ns, out = {}, io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, "README.md", "exec"), ns)
    res, arm, sc = ns["result"], ns["arm"], ns["scenario"]
    q = sc.trajectory.q
    g_err = arm.gravity(q)[1] - sc.robot.gravity(q)[1]
    # the values the README quotes, from the run
    assert f"{res.metrics['max_q_err'] * 1e3:.1f} mrad" == "5.9 mrad" and "``max_q_err``, 5.9 mrad" in text
    assert f"{res.tau_ext_hat[-1, 1]:.2f}" == "1.86" and "The observer estimates 1.86 Nm" in text
    assert f"{g_err:.2f}" == "3.08" and "3.08 Nm short of the plant's" in text
    # the explanation: settled, the estimate is tau_ext - (g_plant - g_model) (independent static balance)
    long = gtc.simulate(__import__("dataclasses").replace(sc, duration=3.0))
    q_end = long.q[-1]
    expected = 5.0 - (arm.gravity(q_end)[1] - sc.robot.gravity(q_end)[1])
    assert abs(long.tau_ext_hat[-1, 1] - expected) < 0.01 and f"{expected:.2f}" == "1.91" and "1.91 Nm once it has settled" in text
    K_eff = 10 * 15 + 15 * 30.0
    assert abs(long.q_err[-1, 1] - expected / K_eff) < 0.1e-3 and f"{expected / K_eff * 1e3:.1f}" == "3.2"
    assert "1.91 / K_eff = 3.2 mrad" in text


GAINS = ["gains", "--H", "15,15,15,6,3,1.5,1.5", "--Omega", "30", "--K", "10H"]


@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf"])
def test_gains_velocity_cutoff_must_be_a_positive_frequency(value, capsys):
    """--velocity-cutoff 0 meant 100 Hz (`or 100.0`), a negative one was analysed and
    NaN ended in numpy's "Array must not contain infs or NaNs"."""
    assert gtc.cli.main(GAINS + ["--plant", "elastic", "--velocity-cutoff", value]) == 2
    err = capsys.readouterr().err.strip()
    assert re.fullmatch(rf"gtc: error: --velocity-cutoff: expected a finite value > 0 \[Hz\], got {float(value)}", err), err


def test_gains_non_finite_H_is_blamed_on_H_not_on_K_made_of_it(capsys):
    assert gtc.cli.main(["gains", "--H", "nan", "--Omega", "30", "--K", "100H"]) == 2
    assert capsys.readouterr().err.strip() == "gtc: error: --H: expected finite numbers, got 'nan'"
    assert gtc.cli.main(["gains", "--H", "1e300", "--Omega", "30", "--K", "1e10H"]) == 2
    assert capsys.readouterr().err.strip() == "gtc: error: --K: '1e10H' overflows (not finite) with --H up to 1e+300"
    # the library's names become the options': dt, H[i]
    assert gtc.cli.main(GAINS + ["--dt", "nan"]) == 2
    assert capsys.readouterr().err.strip() == "gtc: error: --dt: expected a finite value > 0, got nan"
    assert gtc.cli.main(["gains", "--H", "15,15,15,6,3,1.5,-1.5", "--Omega", "30", "--K", "0"]) == 2
    assert capsys.readouterr().err.strip().startswith("gtc: error: --H[6]: expected")


@pytest.mark.parametrize("delay", ["3000", "1000000"])
def test_gains_delay_ticks_beyond_what_can_be_checked_are_refused_up_front(delay, capsys, monkeypatch):
    """--delay-ticks 3000 ran for minutes at 0.9 GB, 1e6 asked numpy for 29 TiB: the
    check's work is estimated first and refused with the number it needs and the limit,
    before the convergence rate (or anything else) runs."""
    import gtc.analysis.tuning as tuning

    monkeypatch.setattr(tuning, "convergence_rate", lambda *a, **k: pytest.fail("ran before the refusal"))
    assert gtc.cli.main(GAINS + ["--delay-ticks", delay]) == 2
    err = capsys.readouterr().err.strip()
    assert re.fullmatch(rf"gtc: error: --delay-ticks: the sampled-data check of 200 configurations of 7 joints with {delay} "
                        r"ticks of delay needs about \S+ operations, above the limit of 3e\+09 "
                        r"\(tuning.SAMPLED_DATA_WORK_LIMIT\): at most 57 ticks can be checked here", err), err


@pytest.mark.parametrize("value", ["0", "-1", "1000000000"])
def test_info_repetitions_are_bounded_before_any_timing(value, capsys, monkeypatch):
    """--repetitions 0 was reported as `samples` after the timings ran; 1e9 had no bound."""
    monkeypatch.setattr(gtc.cli, "_time_call", lambda *a: pytest.fail("timed before the refusal"))
    assert gtc.cli.main(["info", "lwr4plus", "--repetitions", value]) == 2
    assert capsys.readouterr().err.strip() == ("gtc: error: --repetitions: expected a whole number from 1 to 1000 "
                                               f"(timing batches; about 15 ms each), got {value}")


def test_gains_and_info_errors_name_the_option_not_the_librarys_argument(capsys):
    """A message of the library (dt, H, armature[0], a URDF that does not load) as the
    option the user gave; an overflow of alpha^2 M was an OverflowError traceback."""
    cases = [
        (GAINS + ["--dt", "1e300"], r"--H, --Omega, --K, --dt: the loop gains .* overflows \(not finite\) with .* dt up to 1e\+300"),
        (["gains", "--alpha", "1e300", "--Omega", "30", "--K", "10"], r"--alpha, --K: alpha\^2 M\(q\) \+ K overflows"),
        (GAINS + ["--armature", "nan"], r"--armature\[0\]: expected a finite value >= 0, got nan"),
        (GAINS + ["--robot", "/no/arm.urdf"], r"--robot: URDF file not found or not readable: '/no/arm.urdf'"),
        (GAINS + ["--plant", "elastic", "--dt", "1e-7"], r"--dt: expected a control period that the elastic plant's 3000 Hz "
                                                         r"torque loop divides .*, got 1e-07 s"),
        (["info", "lwr4plus", "--armature", "-1", "--repetitions", "1"], r"--armature\[0\]: expected a finite value >= 0, got -1"),
    ]
    for argv, message in cases:
        assert gtc.cli.main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert re.fullmatch("gtc: error: " + message + ".*", err), err
