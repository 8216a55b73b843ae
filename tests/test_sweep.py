"""Sweeps on a real Dask LocalCluster (two workers on loopback), resume after a
killed run, and equality with a serial run point by point."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gtc.analysis.sweep import SweepFileError, load_sweep, read_results, run_batch, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def write_sweep(tmp_path, body, name="s.toml"):
    (tmp_path / "base.toml").write_text((ROOT / "examples" / "lwr_tracking.toml").read_text())
    f = tmp_path / name
    f.write_text('base = "base.toml"\n' + body)
    return f


SMALL = """
duration = 0.3
batch = 2
[grid]
k = [-300.0, 0.0, 100.0]
Omega = [30.0]
[random]
samples = 2
seed = 3
mass_scale = [0.9, 1.1]
"""


def test_sweep_on_a_local_cluster_equals_a_serial_run(tmp_path):
    from dask.distributed import Client, LocalCluster

    spec = load_sweep(write_sweep(tmp_path, SMALL))
    assert len(spec.points) == 6
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cluster, \
            Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        par = run_sweep(spec, tmp_path / "par", client=client, progress=False)
    ser = run_sweep(spec, tmp_path / "ser", serial=True, progress=False)
    assert par["computed"] == ser["computed"] == 6
    a = {r["id"]: r for r in par["rows"]}
    b = {r["id"]: r for r in ser["rows"]}
    assert a.keys() == b.keys()
    for i in a:
        for m in ("rms_q_err", "max_q_err", "rms_qd_err", "tau_peak", "saturated_ticks"):
            assert a[i][m] == b[i][m] or (np.isnan(a[i][m]) and np.isnan(b[i][m])), m
        assert a[i]["diverged"] == b[i]["diverged"] and a[i]["certificate"] == b[i]["certificate"]
    # gamma = -300 / 30 < -1: recorded as diverged with its error, the sweep went on
    bad = [r for r in par["rows"] if r["k"] == -300.0]
    assert bad and all(r["diverged"] and "runaway" in r["error"] and r["certificate"] == "none" for r in bad)
    with pytest.raises(ValueError, match=r"out: .* already holds the results of a sweep; use resume=True to continue it"):
        run_sweep(spec, tmp_path / "ser", serial=True, progress=False)


def test_resume_after_a_killed_run_recomputes_nothing(tmp_path):
    body = SMALL.replace("batch = 2", "batch = 1").replace("samples = 2", "samples = 6").replace("duration = 0.3", "duration = 1.0")
    f = write_sweep(tmp_path, body)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "gtc", "sweep", str(f), "--out", str(out), "--serial"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(list((out / "results").glob("part-*.parquet"))) < 3:
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    parts = {p.name: p.stat().st_mtime_ns for p in (out / "results").glob("part-*.parquet")}
    spec = load_sweep(f)
    assert 3 <= len(parts) < len(spec.points)
    res = run_sweep(spec, out, resume=True, serial=True, progress=False)
    assert res["computed"] == len(spec.points) - len(parts)
    for name, mtime in parts.items():
        assert (out / "results" / name).stat().st_mtime_ns == mtime  # not rewritten
    ids = [r["id"] for r in read_results(out)]
    assert sorted(ids) == sorted({spec.point_id(p) for p in spec.points})
    assert not list((out / "results").glob(".part-*"))  # no half-written part


def test_sweep_command_writes_table_and_plots(tmp_path):
    f = write_sweep(tmp_path, SMALL.replace("Omega = [30.0]", "Omega = [20.0, 30.0]"))
    res = subprocess.run([sys.executable, "-m", "gtc", "sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "2"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "best rms_q_err" in res.stdout
    for name in ("best.csv", "heatmap_k_omega.png", "stability_gamma.png", "error_distribution.png"):
        assert (tmp_path / "o" / name).stat().st_size > 50


def test_sweep_file_errors(tmp_path):
    with pytest.raises(SweepFileError, match="grid.kp: unknown parameter"):
        load_sweep(write_sweep(tmp_path, "[grid]\nkp = [1.0]\n"))
    with pytest.raises(SweepFileError, match=r"random.mass_scale: expected a range \[low, high\]"):
        load_sweep(write_sweep(tmp_path, "[random]\nsamples = 2\nmass_scale = [1.1, 0.9]\n"))
    with pytest.raises(SweepFileError, match="base: no scenario file"):
        (tmp_path / "x.toml").write_text('base = "missing.toml"\n')
        load_sweep(tmp_path / "x.toml")
    with pytest.raises(SweepFileError, match="batch: expected a whole number >= 1"):
        load_sweep(write_sweep(tmp_path, "batch = 0\n"))


def test_a_task_space_sweep_varies_the_task_gains(tmp_path):
    (tmp_path / "base.toml").write_text((ROOT / "examples" / "lwr_circle.toml").read_text())
    f = tmp_path / "t.toml"
    f.write_text('base = "base.toml"\nduration = 0.5\n[grid]\ntask_K_scale = [0.1, 1.0]\ntask_Omega = [10.0, 20.0]\n')
    res = run_sweep(load_sweep(f), tmp_path / "o", serial=True, progress=False)
    rows = res["rows"]
    assert len(rows) == 4 and all(not r["error"] and not r["diverged"] for r in rows)
    err = {(r["task_K_scale"], r["task_Omega"]): r["rms_position_err"] for r in rows}
    assert err[(1.0, 20.0)] < err[(0.1, 20.0)]  # a stiffer task tracks better


# load-time validation: every point checked before anything runs ----------------


def test_duplicate_grid_values_are_refused(tmp_path):
    with pytest.raises(SweepFileError, match=r"grid.k: duplicate value 10.0: each value once"):
        load_sweep(write_sweep(tmp_path, "[grid]\nk = [10.0, 0.0, 10]\n"))


@pytest.mark.parametrize("body, message", [
    # a task-space parameter on the joint-space base (lwr_tracking.toml: a gtc controller)
    ("[grid]\ntask_K_scale = [0.5, 1.0]\n", r"point 1 of 2 \(task_K_scale = 0.5\): task_K_scale: needs a task_gtc base controller, the base has GTC"),
    # alpha sets H and Omega: k would be ignored silently
    ("[grid]\nalpha = [5.0]\nk = [1.0, 2.0]\n", r"point 1 of 2 \(alpha = 5, k = 1\): k: cannot be combined with alpha"),
    ("[grid]\nmass_scale = [1.0, -0.5]\n", r"grid.mass_scale: expected finite numbers > 0, got -0.5"),
    ("[grid]\npayload_mass = [-1.0]\n", r"grid.payload_mass: expected finite numbers >= 0, got -1.0"),
    ("[grid]\nOmega = [0.0, 30.0]\n", r"grid.Omega: expected finite numbers > 0, got 0.0"),
    ("[grid]\nk = [nan]\n", r"grid.k: expected finite numbers, got nan"),
    ("[random]\nsamples = 3\nq_noise_std = [-1e-4, 1e-4]\n", r"random.q_noise_std: expected a range \[low, high\] of finite numbers >= 0"),
    ("[random]\nsamples = 3\nfriction_scale = [-2.0, -1.0]\n", r"random.friction_scale: expected a range \[low, high\] of finite numbers >= 0"),
    ("[random]\nmass_scale = [0.9, 1.1]\n", r"random.samples: expected a whole number >= 1 with random ranges \(mass_scale\), got 0"),
    ("[random]\nsamples = 2\nseed = -1\nmass_scale = [0.9, 1.1]\n", r"random.seed: expected a whole number >= 0, got -1"),
    ("[grid]\nmass_scale = [1.0]\n[random]\nsamples = 2\nmass_scale = [0.9, 1.1]\n", r"random.mass_scale: already a grid parameter"),
])
def test_invalid_points_are_found_at_load(tmp_path, body, message):
    with pytest.raises(SweepFileError, match=message):
        load_sweep(write_sweep(tmp_path, body))


def test_a_joint_space_parameter_on_a_task_space_base_is_named_at_load(tmp_path):
    (tmp_path / "base.toml").write_text((ROOT / "examples" / "lwr_circle.toml").read_text())
    f = tmp_path / "t.toml"
    f.write_text('base = "base.toml"\n[grid]\nk = [1.0]\n')
    with pytest.raises(SweepFileError, match=r"point 1 of 1 \(k = 1\): k: needs a gtc or slotine_li base controller, the base has TaskGTC"):
        load_sweep(f)


def test_workers_must_be_positive_and_only_for_the_local_cluster(tmp_path):
    spec = load_sweep(write_sweep(tmp_path, SMALL))
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match=rf"workers: expected a whole number >= 1 \(LocalCluster worker processes\), got {bad!r}"):
            run_sweep(spec, tmp_path / f"o{bad}", workers=bad, progress=False)
    with pytest.raises(ValueError, match=r"workers: sets the LocalCluster's size; not with a client or serial=True"):
        run_sweep(spec, tmp_path / "s", workers=2, serial=True, progress=False)


def test_a_damaged_part_names_the_file_to_remove(tmp_path):
    f = write_sweep(tmp_path, SMALL.replace("samples = 2", "samples = 1"))
    out = tmp_path / "o"
    spec = load_sweep(f)
    run_sweep(spec, out, serial=True, progress=False)
    parts = sorted((out / "results").glob("part-*.parquet"))
    parts[0].write_bytes(b"not parquet at all")
    with pytest.raises(ValueError, match=rf"{parts[0]}: not a readable results part .*remove this file and run again with --resume"):
        run_sweep(spec, out, resume=True, serial=True, progress=False)
    res = subprocess.run([sys.executable, "-m", "gtc", "sweep", str(f), "--out", str(out), "--resume", "--serial"],
                         capture_output=True, text=True)
    assert res.returncode == 2
    errors = [x for x in res.stderr.strip().splitlines() if not x.startswith("gtc: warning: ")]
    assert errors == [f"gtc: error: {parts[0]}: " + res.stderr.split(f"{parts[0]}: ", 1)[1].strip()]
    assert "remove this file" in res.stderr and "Traceback" not in res.stderr
    # removed as told: --resume runs that part's points again and completes
    parts[0].unlink()
    res = run_sweep(spec, out, resume=True, serial=True, progress=False)
    assert res["computed"] == 2 and len({r["id"] for r in res["rows"]}) == len(spec.points) == 3


def test_sweep_command_line_errors_are_one_line(tmp_path):
    f = write_sweep(tmp_path, SMALL)
    for args, message in (
        (["--workers", "0"], "gtc: error: --workers: expected a whole number >= 1 (LocalCluster worker processes), got 0"),
        (["--workers", "-1"], "gtc: error: --workers: expected a whole number >= 1 (LocalCluster worker processes), got -1"),
        (["--workers", "2", "--serial"], "gtc: error: --workers: sets the LocalCluster's size; not with --serial"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "gtc: error: --workers: sets the LocalCluster's size; not with --scheduler"),
    ):
        res = subprocess.run([sys.executable, "-m", "gtc", "sweep", str(f), "--out", str(tmp_path / "o"), *args],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 2, (args, res.stderr[-2000:])
        assert res.stderr.strip() == message
        assert not (tmp_path / "o").exists()  # refused before anything ran


def test_a_bogus_scheduler_is_a_clear_error(tmp_path, monkeypatch, capsys):
    import socket

    import gtc.cli

    with socket.socket() as s:  # a free port: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(gtc.cli, "SCHEDULER_TIMEOUT", 2.0, raising=False)  # 8 s by default
    f = write_sweep(tmp_path, SMALL)
    rc = gtc.cli.main(["sweep", str(f), "--out", str(tmp_path / "o"), "--scheduler", f"tcp://127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.strip() == (f"gtc: error: --scheduler: cannot reach a Dask scheduler at 'tcp://127.0.0.1:{port}': "
                           f"Timed out trying to connect to tcp://127.0.0.1:{port} after 2 s")
    assert gtc.cli.main(["sweep", str(f), "--out", str(tmp_path / "o"), "--scheduler", "tcp//nohost"]) == 2
    assert capsys.readouterr().err.startswith("gtc: error: --scheduler: cannot reach a Dask scheduler at 'tcp//nohost': ")


# Ctrl-C and shutdown: no traceback, nothing lost ----------------------------------


@pytest.mark.parametrize("mode", [["--serial"], ["--workers", "2"]])
def test_ctrl_c_stops_cleanly_and_resume_completes(tmp_path, mode):
    body = SMALL.replace("batch = 2", "batch = 1").replace("samples = 2", "samples = 8").replace("duration = 0.3", "duration = 1.0")
    f = write_sweep(tmp_path, body)
    out = tmp_path / "out"
    spec = load_sweep(f)
    # a Ctrl-C at a terminal reaches the whole process group: gtc and its Dask workers
    proc = subprocess.Popen([sys.executable, "-m", "gtc", "sweep", str(f), "--out", str(out), *mode],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.time() + 180
        while time.time() < deadline and len(list((out / "results").glob("part-*.parquet"))) < 2:
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, stderr[-3000:]
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr and "distributed." not in stderr, stderr[-3000:]
    parts = {p.name: p.stat().st_mtime_ns for p in (out / "results").glob("part-*.parquet")}
    saved = len(read_results(out))
    assert 2 <= saved < len(spec.points)
    last = stderr.strip().splitlines()[-1]
    again = f"gtc sweep {f} --out {out} --resume {' '.join(mode)}"
    assert last == f"gtc: interrupted: {saved} of {len(spec.points)} points saved in {out / 'results'}; to continue: {again}"
    # the command it prints completes the sweep and rewrites no finished part
    cmd = last.split("to continue: ", 1)[1].split()
    res = subprocess.run([sys.executable, "-m", "gtc", *cmd[1:]], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"{len(spec.points) - saved} rollouts" in res.stdout
    for name, mtime in parts.items():
        assert (out / "results" / name).stat().st_mtime_ns == mtime
    ids = [r["id"] for r in read_results(out)]
    assert sorted(ids) == sorted(spec.point_id(p) for p in spec.points)  # each point once


def test_cluster_shutdown_is_quiet_in_repeated_runs(tmp_path):
    """Dask's workers log a CommClosedError traceback when a heartbeat is in flight as
    the cluster closes (a race, 1 run in 3 on a loaded machine): six runs, two at a
    time (the load makes the race likely), and none prints anything but gtc's progress."""
    f = write_sweep(tmp_path, SMALL.replace("duration = 0.3", "duration = 0.05"))
    for round_ in range(3):
        procs = [subprocess.Popen([sys.executable, "-m", "gtc", "sweep", str(f), "--out", str(tmp_path / f"o{round_}{i}"),
                                   "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for i in range(2)]
        for p in procs:
            _, err = p.communicate(timeout=300)
            assert p.returncode == 0, err[-3000:]
            noise = [line for line in err.splitlines() if line.strip() and not line.lstrip().startswith("[")]
            assert not noise, err[-3000:]


def test_the_shutdown_filter_drops_only_the_shutdown_records():
    import logging

    from distributed.comm.core import CommClosedError

    from gtc.analysis._dask_quiet import _WorkerShutdown

    def record(name, msg, exc=None):
        return logging.LogRecord(name, logging.ERROR, __file__, 1, msg, (), (type(exc), exc, None) if exc else None)

    f = _WorkerShutdown()
    assert not f.filter(record("distributed.worker", "Failed to communicate with scheduler during heartbeat.", CommClosedError("x")))
    assert not f.filter(record("distributed.worker.state_machine",
                               "Async instruction for <Task cancelled name=\"execute('run_batch-1')\"> ended with CancelledError"))
    # the same message with another cause, and other records, pass
    assert f.filter(record("distributed.worker", "Failed to communicate with scheduler during heartbeat.", OSError("x")))
    assert f.filter(record("distributed.worker", "Compute Failed", CommClosedError("x")))
    assert f.filter(record("distributed.scheduler", "Failed to communicate with scheduler during heartbeat.", CommClosedError("x")))


def test_the_velocity_claim_sweep_file_loads_and_crosses_every_sample_with_the_grid():
    spec = load_sweep(ROOT / "examples" / "sweep_velocity_claim.toml")
    assert len(spec.points) == 3 * 3 * 2 * 2 * 4
    draw = ("stiffness_scale", "shaped_inertia_scale", "q_noise_std", "velocity_cutoff")
    samples = {tuple(p[x] for x in draw) for p in spec.points}
    assert len(samples) == 4
    for s in samples:  # every sample at every (k, delay, sensor, torque rate)
        assert len([p for p in spec.points if tuple(p[x] for x in draw) == s]) == 36
    # a zero delay and the motor-side sensor are valid values (they were refused as "> 0")
    short = type(spec)(**{**spec.__dict__, "duration": 0.05})
    rows = run_batch(short, [p for p in spec.points if p["delay_ticks"] == 0 and p["link_sensor"] == 0][:1])
    assert rows[0]["error"] == "" and not rows[0]["diverged"] and math.isfinite(rows[0]["rms_qd_err"])


# the sweep folder: gtc's own, with a manifest; a user's files are never touched ----------


def tree(folder: Path) -> dict:
    import hashlib

    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def gtc_main(capsys, *args) -> tuple:
    """rc and the error lines of an in-process gtc command."""
    import gtc.cli

    rc = gtc.cli.main([str(a) for a in args])
    # the progress line (carriage returns) and warnings are not errors; stdout kept in gtc_main.out
    captured = capsys.readouterr()
    gtc_main.out = captured.out
    err = [x for x in captured.err.strip().splitlines() if x.startswith("gtc: ") and not x.startswith("gtc: warning: ")]
    return rc, err


TINY = SMALL.replace("duration = 0.3", "duration = 0.05").replace("Omega = [30.0]", "Omega = [20.0, 30.0]")


def test_sweep_out_dot_and_a_folder_of_user_files_are_refused_up_front(tmp_path, monkeypatch, capsys):
    from gtc.analysis import sweep as sweep_mod

    f = write_sweep(tmp_path, TINY)
    ran = []
    monkeypatch.setattr(sweep_mod, "run_batch", lambda *a: ran.append(a))
    monkeypatch.setattr(sweep_mod, "load_sweep", lambda *a: ran.append("load") or load_sweep(*a))
    (tmp_path / "best.csv").write_text("my,own\n")
    (tmp_path / "heatmap_k_omega.png").write_bytes(b"my figure")
    before = tree(tmp_path)
    monkeypatch.chdir(tmp_path)
    rc, err = gtc_main(capsys, "sweep", f, "--out", ".", "--serial")
    assert rc == 2 and err == ["gtc: error: --out: expected a results folder of its own, got '.', which is the working "
                               "directory; give a new or empty folder, e.g. out/run1"]
    for name in ("notes.txt", "best.csv"):
        d = tmp_path / f"with-{name}"
        d.mkdir()
        (d / name).write_text("mine")
        before[f"with-{name}/{name}"] = tree(d)[name]
        for extra in ([], ["--resume"]):
            rc, err = gtc_main(capsys, "sweep", f, "--out", d, "--serial", *extra)
            assert rc == 2 and err == [f"gtc: error: --out: '{d}' holds files gtc did not write ({name}); gtc replaces only "
                                       "its own results folders: give a new or empty folder, or move those files away"]
    assert tree(tmp_path) == before and ran == []  # nothing changed, nothing loaded or run


def test_a_sweep_folder_lists_its_files_and_rewrites_only_them(tmp_path, capsys):
    from gtc._results_dir import MANIFEST, foreign_files, read_manifest

    f = write_sweep(tmp_path, TINY)
    out = tmp_path / "o"
    assert gtc_main(capsys, "sweep", f, "--out", out, "--serial") == (0, [])
    manifest = read_manifest(out)
    assert manifest["kind"] == "sweep" and foreign_files(out) == []
    assert {e["name"] for e in manifest["files"]} == {"results", "best.csv", "heatmap_k_omega.png", "stability_gamma.png",
                                                      "error_distribution.png"}
    assert manifest["identity"] == load_sweep(f).identity
    first = tree(out)
    # a second run needs --resume; resumed, gtc rewrites its own table and plots, atomically
    rc, err = gtc_main(capsys, "sweep", f, "--out", out, "--serial")
    assert rc == 2 and err == [f"gtc: error: --out: '{out}' already holds the results of a sweep; use --resume to continue it, "
                               "or give a new or empty folder"]
    assert gtc_main(capsys, "sweep", f, "--out", out, "--serial", "--resume") == (0, [])
    assert tree(out).keys() == first.keys() and not [p for p in out.rglob("*gtc-partial*")]
    # the same sweep on one Omega: no heatmap now, and the earlier one (gtc's own) does not stay behind
    g = write_sweep(tmp_path, TINY.replace("Omega = [20.0, 30.0]", "Omega = [20.0]"), name="one.toml")
    assert gtc_main(capsys, "sweep", g, "--out", out, "--serial", "--resume") == (0, [])
    assert not (out / "heatmap_k_omega.png").exists() and foreign_files(out) == []
    assert (out / "stability_gamma.png").is_file()
    # a user's file that appears among them is not gtc's: the next --resume is refused, the file kept
    (out / "notes.txt").write_text("mine")
    rc, err = gtc_main(capsys, "sweep", f, "--out", out, "--serial", "--resume")
    assert rc == 2 and "holds files gtc did not write (notes.txt)" in err[0]
    assert (out / "notes.txt").read_text() == "mine" and MANIFEST in tree(out)


def test_resume_accepts_only_a_gtc_sweep_folder(tmp_path, capsys):
    f = write_sweep(tmp_path, TINY)
    (tmp_path / "empty").mkdir()
    run = tmp_path / "run"
    rows = run_sweep(load_sweep(f), tmp_path / "o", serial=True, progress=False)["rows"]
    assert len(rows) == 12
    # a result folder of gtc simulate is not a sweep folder
    assert gtc_main(capsys, "simulate", ROOT / "examples" / "lwr_tracking.toml", "--duration", "0.02", "--out", run)[0] == 0
    for target, message in (
        (tmp_path / "none", f"--resume: expected a gtc sweep folder to continue, got '{tmp_path / 'none'}', which does not exist; "
                            "run without --resume to start one there"),
        (tmp_path / "empty", f"--resume: expected a gtc sweep folder to continue, got '{tmp_path / 'empty'}', an empty folder; "
                             "run without --resume to start one there"),
        (run, f"--out: '{run}' is a gtc result folder, not a sweep folder: give a new or empty folder"),
    ):
        rc, err = gtc_main(capsys, "sweep", f, "--out", target, "--serial", "--resume")
        assert rc == 2 and err == [f"gtc: error: {message}"]
    assert not (tmp_path / "none").exists() and not any((tmp_path / "empty").iterdir())


# a point is the base scenario, the duration and its parameters -----------------------------


def test_resume_into_another_sweeps_folder_is_refused_and_never_reports_its_numbers(tmp_path, capsys):
    f = write_sweep(tmp_path, TINY)
    out = tmp_path / "o"
    assert gtc_main(capsys, "sweep", f, "--out", out, "--serial") == (0, [])
    before = tree(out)
    # the same grid on another duration, and on another base scenario
    other_duration = write_sweep(tmp_path, TINY.replace("duration = 0.05", "duration = 0.04"), name="d.toml")
    base2 = tmp_path / "base2.toml"
    base2.write_text((ROOT / "examples" / "lwr_tracking.toml").read_text().replace("seed = 1", "seed = 2"))
    other_base = tmp_path / "b.toml"
    other_base.write_text(f.read_text().replace('base = "base.toml"', 'base = "base2.toml"'))
    a, b, c = load_sweep(f), load_sweep(other_duration), load_sweep(other_base)
    assert a.points == b.points == c.points  # the same parameters ...
    ids = [{s.point_id(p) for p in s.points} for s in (a, b, c)]
    assert not (ids[0] & ids[1]) and not (ids[0] & ids[2])  # ... are other points
    for other, message in ((other_duration, "duration 0.05; this one: base_sha256 .*, duration 0.04"),
                           (other_base, r"base_sha256 \w+, duration 0.05; this one: base_sha256 \w+, duration 0.05")):
        rc, err = gtc_main(capsys, "sweep", other, "--out", out, "--serial", "--resume")
        assert rc == 2 and len(err) == 1, err
        assert re.match(rf"gtc: error: --resume: '{re.escape(str(out))}' holds the results of another sweep \(.*{message}\)", err[0]), err[0]
    assert tree(out) == before
    # the API filters by id too: rows of other points in the folder are not this sweep's rows
    res = run_sweep(a, out, resume=True, serial=True, progress=False)
    assert res["computed"] == 0 and {r["id"] for r in res["rows"]} == ids[0]


def test_best_lines_and_table_carry_every_swept_parameter(tmp_path, capsys):
    import csv

    f = write_sweep(tmp_path, SMALL.replace("duration = 0.3", "duration = 0.05").replace("[random]", "H_scale = [1.0, 1.2]\n[random]"))
    spec = load_sweep(f)
    assert spec.swept() == ("k", "Omega", "H_scale", "mass_scale")
    rows = run_sweep(spec, tmp_path / "o", serial=True, progress=False)["rows"]
    from gtc.analysis.sweep import best_table

    lines, table = best_table(spec, rows)
    header, *body = list(csv.reader(table.splitlines()))
    assert header == ["metric", "value", "k", "Omega", "H_scale", "mass_scale"]
    assert all(len(r) == 6 for r in body) and all("mass_scale = " in line and "H_scale = " in line for line in lines)
    # an adaptive sweep: adaptation_scale is in the table (it was dropped)
    (tmp_path / "payload.toml").write_text((ROOT / "examples" / "lwr_payload_adaptive.toml").read_text())
    g = tmp_path / "a.toml"
    g.write_text('base = "payload.toml"\nduration = 0.03\n[grid]\nadaptation_scale = [0.5, 2.0]\n')
    assert gtc_main(capsys, "sweep", g, "--out", tmp_path / "a", "--serial") == (0, [])
    out = gtc_main.out
    assert "best rms_q_err: " in out and " at adaptation_scale = " in out
    header, *body = list(csv.reader((tmp_path / "a" / "best.csv").read_text().splitlines()))
    assert header == ["metric", "value", "adaptation_scale"] and {r[2] for r in body} <= {"0.5", "2.0"} and body


def test_torque_rate_points_are_checked_at_load_on_the_elastic_plant(tmp_path, capsys):
    (tmp_path / "base.toml").write_text((ROOT / "examples" / "lwr_elastic.toml").read_text())
    f = tmp_path / "e.toml"
    # 1500 Hz at dt = 1 ms: torque_rate * dt = 1.5 (not whole); 500 Hz: 0.5 (below one torque step per tick)
    for rate, ratio in (("1500.0", "1.5"), ("500.0", "0.5")):
        f.write_text(f'base = "base.toml"\nduration = 0.02\n[grid]\ntorque_rate = [3000.0, {rate}]\nk = [0.0]\n')
        with pytest.raises(SweepFileError, match=rf"point 2 of 2 \(torque_rate = {rate[:-2]}, k = 0\): torque_rate: expected a rate whose "
                                                 rf"period divides the control period dt = 0.001 s .*\(torque_rate \* dt = {ratio}\)"):
            load_sweep(f)
        rc, err = gtc_main(capsys, "sweep", f, "--out", tmp_path / "o", "--serial")
        assert rc == 2 and len(err) == 1 and "torque_rate * dt" in err[0] and not (tmp_path / "o").exists()
    f.write_text('base = "base.toml"\nduration = 0.02\n[grid]\ntorque_rate = [1000.0, 3000.0]\nk = [0.0]\n')
    rows = run_sweep(load_sweep(f), tmp_path / "ok", serial=True, progress=False)["rows"]
    assert [r["error"] for r in rows] == ["", ""]


def test_a_point_whose_adaptive_law_froze_is_counted_invalid(tmp_path):
    """adaptation_scale = 1e12 freezes the natural law on every step: the point is
    not a result of the law (it said '0 diverged or invalid' before)."""
    from gtc.analysis.sweep import load_sweep, run_point

    f = tmp_path / "s.toml"
    f.write_text(f'name = "frozen"\nbase = "{ROOT / "examples" / "lwr_payload_adaptive.toml"}"\nduration = 0.2\n\n'
                 "[grid]\nadaptation_scale = [1.0, 1e12]\n")
    spec = load_sweep(f)
    rows = {p["adaptation_scale"]: run_point(spec, p) for p in spec.points}
    assert rows[1.0]["error"] == "" and not rows[1.0]["diverged"]
    assert "the adaptive law did not adapt" in rows[1e12]["error"] and "adaptation steps frozen" in rows[1e12]["error"]
