"""Results folders (gtc._results_dir): gtc replaces only what gtc wrote, all
files in one swap, refuses a bad target before it computes anything, and
reads its results back bit for bit (Result.load)."""

from __future__ import annotations

import json
import multiprocessing
import os
import re
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np
import pytest

import gtc
from gtc import _results_dir
from gtc._results_dir import MANIFEST, ResultsDirError, check_writable
from conftest import LWR_ARMATURE, LWR_H, LWR_Q0, lwr_robots, lwr_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "panda_push.toml"
H, Q0, ARMATURE = LWR_H, LWR_Q0, LWR_ARMATURE
robots = lwr_robots


def scenario(robots, duration=0.05, **kw):
    return lwr_scenario(robots, duration, **kw)


@pytest.fixture(scope="module")
def result(robots):
    return gtc.simulate(scenario(robots, observer_gain=25.0, disturbances=[gtc.Step("a2", 5.0, 0.01)]))


def tree(folder: Path) -> dict:
    """Every file under folder -> its bytes (what a user would lose)."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def gtc_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "gtc", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def one_line_error(res, match: str):
    """rc 2 and a single line on stderr, no traceback."""
    assert res.returncode == 2, res.stderr
    # (a warning, e.g. about the identified LWR's inertial set, is a line of its own)
    lines = [x for x in res.stderr.strip().splitlines() if not x.startswith("gtc: warning: ")]
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith("gtc: error: ") and match in lines[0], lines[0]


# refusals: a user's files are never touched --------------------------------------


def test_a_folder_with_a_users_file_is_refused_and_kept(result, tmp_path):
    folder = tmp_path / "thesis"
    folder.mkdir()
    (folder / "thesis.tex").write_text("\\chapter{Results}")
    (folder / "figs").mkdir()
    (folder / "figs" / "a.pdf").write_bytes(b"%PDF")
    before = tree(tmp_path)
    with pytest.raises(ResultsDirError, match=r"directory: '.*thesis' holds files gtc did not write \(figs, thesis.tex, figs/a.pdf\)"):
        result.save(folder)
    assert isinstance(ResultsDirError("x"), ValueError)
    # the CLI: one line, rc 2, nothing changed, nothing left beside it
    one_line_error(gtc_cli("simulate", EXAMPLE, "--duration", "0.05", "--out", folder), "--out: ")
    assert tree(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]


def test_a_gtc_folder_with_a_users_file_added_is_refused(result, tmp_path):
    out = result.save(tmp_path / "run")
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ResultsDirError, match=r"holds files gtc did not write \(notes.txt\)"):
        result.save(out)
    assert (out / "notes.txt").read_text() == "mine"
    # a file swapped for a folder of the same name is not gtc's either
    (out / "notes.txt").unlink()
    (out / "metrics.json").unlink()
    (out / "metrics.json").mkdir()
    with pytest.raises(ResultsDirError, match=r"\(metrics.json\)"):
        result.save(out)


def test_out_dot_and_the_folders_above_are_refused(result, tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    (work / "data.csv").write_text("1,2,3")
    monkeypatch.chdir(work)
    for target in (".", "", "..", str(work)):
        with pytest.raises(ResultsDirError, match="working directory"):
            check_writable(target)
    with pytest.raises(ResultsDirError, match="which is the working directory"):
        result.save(".")
    res = gtc_cli("simulate", EXAMPLE, "--duration", "0.05", "--out", ".", cwd=work)
    one_line_error(res, "--out: expected a results folder of its own, got '.', which is the working directory")
    assert tree(work) == {"data.csv": b"1,2,3"}


def test_a_file_or_a_path_under_a_file_is_refused(result, tmp_path):
    f = tmp_path / "results.txt"
    f.write_text("keep me")
    with pytest.raises(ResultsDirError, match=r"results.txt' is a file, not a folder"):
        result.save(f)
    with pytest.raises(ResultsDirError, match=r"is below '.*results.txt', which is a file"):
        result.save(f / "sub" / "run")
    one_line_error(gtc_cli("simulate", EXAMPLE, "--duration", "0.05", "--out", f / "run"), "which is a file")
    assert f.read_text() == "keep me" and sorted(p.name for p in tmp_path.iterdir()) == ["results.txt"]


def _outcomes(targets) -> list:
    out = []
    for t in targets:
        try:
            check_writable(t)
            out.append("accepted")
        except ResultsDirError as e:
            out.append(f"refused {e}")
    return out


def _as_unprivileged_user(fn):
    """fn() in a forked child running as the user nobody (uid 65534) when we
    are root (root writes through any mode bits); its JSON-able result."""
    if os.geteuid() != 0:
        return fn()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: drop root, run, send the answer, leave without cleanup
        code = 1
        try:
            os.close(r)
            os.setgid(65534)
            os.setuid(65534)
            os.write(w, json.dumps(fn()).encode())
            code = 0
        finally:
            os._exit(code)
    os.close(w)
    with os.fdopen(r) as f:
        text = f.read()
    _, status = os.waitpid(pid, 0)
    assert status == 0 and text, "the unprivileged child failed"
    return json.loads(text)


def test_a_read_only_place_is_refused():
    """Real permissions, not a mock: the checks run as an unprivileged user
    (a forked child that gives up root), for whom a 0555 folder is read-only;
    the child first shows that it really cannot write there."""
    import shutil

    base = Path(tempfile.mkdtemp(prefix="gtc-ro-"))
    try:
        base.chmod(0o1777)  # like /tmp: anyone may create here
        ro = base / "ro"
        ro.mkdir()
        old = base / "old-run"  # a gtc folder the user may not remove
        old.mkdir()
        _results_dir.write_manifest(old, "result")
        for d in (ro, old):
            d.chmod(0o555)
        targets = [ro / "run", ro / "a" / "b" / "run", ro, old, base / "free"]

        def check():
            try:
                (ro / "probe").write_text("x")
                writable = True
            except PermissionError:
                writable = False
            return [writable] + _outcomes(targets)

        writable, *outcome = _as_unprivileged_user(check)
        assert writable is False  # the test means something: ro is read-only for this user
        assert outcome[0] == f"refused out: cannot write '{ro / 'run'}': '{ro}' is not writable (Permission denied)"
        assert outcome[1] == f"refused out: cannot write '{ro / 'a' / 'b' / 'run'}': '{ro}' is not writable (Permission denied)"
        assert outcome[2] == f"refused out: '{ro}' is not writable"  # an empty folder it cannot replace
        assert outcome[3] == f"refused out: '{old}' is not writable"  # an old gtc folder it cannot remove
        assert outcome[4] == "accepted"
        assert sorted(p.name for p in base.iterdir()) == ["old-run", "ro"] and not any(ro.iterdir())
    finally:
        for d in (base / "ro", base / "old-run"):
            d.chmod(0o755)
        shutil.rmtree(base)


def test_refusals_come_before_any_computation(tmp_path, monkeypatch):
    from gtc import cli
    from gtc.paper import experiments, report
    from gtc.simulation import scenario as scenario_module

    calls = []
    monkeypatch.setattr(scenario_module, "simulate", lambda *a, **k: calls.append("simulate"))
    monkeypatch.setattr(experiments, "paper_setup", lambda *a, **k: calls.append("paper_setup"))
    folder = tmp_path / "thesis"
    folder.mkdir()
    (folder / "thesis.tex").write_text("x")
    assert cli.main(["simulate", str(EXAMPLE), "--out", str(folder)]) == 2
    assert cli.main(["simulate", str(EXAMPLE), "--out", str(folder / "thesis.tex" / "run")]) == 2
    assert cli.main(["reproduce", "--quick", "--out", str(folder)]) == 2
    with pytest.raises(ResultsDirError, match="holds files gtc did not write"):
        report.reproduce(folder, quick=True, progress=None)
    assert calls == []
    assert tree(folder) == {"thesis.tex": b"x"}


# replacing gtc's own folders ---------------------------------------------------------


def test_an_older_gtc_folder_is_replaced_whole(robots, tmp_path):
    a = gtc.simulate(scenario(robots, duration=0.03, name="a"))
    b = gtc.simulate(scenario(robots, duration=0.02, name="b"))
    out = a.save(tmp_path / "run", plot=True)
    assert {p.name for p in out.iterdir()} == {"results.npz", "results.csv", "metrics.json", "result.png", "robot.urdf", "replay.json", MANIFEST}
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["kind"] == "result" and manifest["gtc_version"] == gtc.__version__
    assert {f["name"]: f["kind"] for f in manifest["files"]} == {n: "file" for n in ("results.npz", "results.csv", "metrics.json", "result.png", "robot.urdf", "replay.json")}
    b.save(out)  # no plot this time: a's result.png must not survive next to b's files
    assert {p.name for p in out.iterdir()} == {"results.npz", "results.csv", "metrics.json", "robot.urdf", "replay.json", MANIFEST}
    assert json.loads((out / "metrics.json").read_text())["name"] == "b"
    assert gtc.Result.load(out).name == "b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging folder left behind
    # an empty folder is taken as is
    (tmp_path / "empty").mkdir()
    b.save(tmp_path / "empty")
    assert gtc.Result.load(tmp_path / "empty").name == "b"


def test_a_file_added_later_by_gtc_is_registered(result, tmp_path):
    out = result.save(tmp_path / "run")
    (out / "replay.html").write_text("<html>")
    assert _results_dir.foreign_files(out) == ["replay.html"]
    _results_dir.register(out, "replay.html")
    assert _results_dir.foreign_files(out) == []
    result.save(out)  # replaced whole again, the page with it
    assert not (out / "replay.html").exists()
    with pytest.raises(ResultsDirError, match="names: expected files in"):
        _results_dir.register(out, "nothing.html")
    with pytest.raises(ResultsDirError, match="is not a gtc results folder"):
        _results_dir.register(tmp_path, "run")


def test_a_failed_write_leaves_the_old_folder(result, tmp_path, monkeypatch):
    out = result.save(tmp_path / "run")
    before = tree(out)

    def broken(self, directory, **kw):
        (directory / "results.npz").write_bytes(b"half")
        raise OSError("disk full")

    monkeypatch.setattr(gtc.Result, "_write", broken)
    with pytest.raises(OSError, match="disk full"):
        result.save(out)
    assert tree(out) == before and sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_file_added_during_a_run_stops_the_swap_and_keeps_both(result, tmp_path):
    out = result.save(tmp_path / "run")
    with pytest.raises(ResultsDirError, match=r"holds files gtc did not write \(late.txt\).*; the new results are in '(.*)'") as e:
        with _results_dir.writing(out, "result", name="directory") as tmp:
            result._write(tmp)
            (out / "late.txt").write_text("mine")
    kept = Path(re.search(r"the new results are in '(.*)'", str(e.value)).group(1))
    assert (out / "late.txt").read_text() == "mine" and gtc.Result.load(out).name == result.name
    assert kept.parent == tmp_path and gtc.Result.load(kept).name == result.name


def test_a_report_tree_is_replaced_whole(tmp_path):
    out = tmp_path / "report"
    with _results_dir.writing(out, "report") as tmp:
        (tmp / "raw" / "run1").mkdir(parents=True)
        (tmp / "raw" / "run1" / "results.npz").write_text("1")
        (tmp / "report.html").write_text("old")
    assert set(tree(out)) == {"raw/run1/results.npz", "report.html", MANIFEST}
    with _results_dir.writing(out, "report") as tmp:
        (tmp / "raw" / "run2").mkdir(parents=True)
        (tmp / "raw" / "run2" / "results.npz").write_text("2")
        (tmp / "report.html").write_text("new")
    assert set(tree(out)) == {"raw/run2/results.npz", "report.html", MANIFEST}
    assert (out / "report.html").read_text() == "new"
    # a user's file deep in the tree protects the whole tree
    (out / "raw" / "run2" / "mine.txt").write_text("mine")
    with pytest.raises(ResultsDirError, match=r"raw/run2/mine.txt"):
        with _results_dir.writing(out, "report") as tmp:
            pass


# concurrency -----------------------------------------------------------------------


def _save_in_child(res, out, barrier):
    barrier.wait()
    res.save(out)


def _read_in_child(out, stop, report):
    """Read the folder over and over; report what was seen and every failure.
    A listing is judged against the folder that is at `out` when it ends: one
    begun on the old folder just before a swap sees it emptied as it is removed."""
    seen, errors = set(), []
    while not stop.is_set():
        try:
            fd = os.open(out, os.O_RDONLY)
            try:
                names = set(os.listdir(fd))
                current = os.stat(out).st_ino == os.fstat(fd).st_ino
            finally:
                os.close(fd)
            if current and names != {"results.npz", "results.csv", "metrics.json", "robot.urdf", "replay.json", MANIFEST}:
                errors.append(f"incomplete: {sorted(names)}")
            seen.add(gtc.Result.load(out).name)
        except Exception as e:  # a reader must always find a complete folder
            errors.append(repr(e))
    report.put((sorted(seen), errors))


def _check_complete(out: Path):
    """The folder is one writer's complete set: npz, csv and metrics agree."""
    names = {p.name for p in out.iterdir()}
    assert names == {"results.npz", "results.csv", "metrics.json", "robot.urdf", "replay.json", MANIFEST}, names
    loaded = gtc.Result.load(out)
    metrics = json.loads((out / "metrics.json").read_text())
    csv = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1, ndmin=2)
    assert metrics["name"] == loaded.name and metrics["ticks"] == loaded.t.size == csv.shape[0]
    np.testing.assert_array_equal(csv[:, 0], loaded.t)
    return loaded.name


def test_concurrent_writers_never_mix_or_crash(robots, tmp_path):
    """15 pairs of processes save different results into one folder at the
    same moment while another process keeps reading it: every read and every
    final folder is one writer's complete set, and every writer succeeds."""
    runs = [gtc.simulate(scenario(robots, duration=0.01 * (i + 1), name=f"w{i}")) for i in range(2)]
    ctx = multiprocessing.get_context("fork")
    out = tmp_path / "run"
    runs[0].save(out)
    stop, report = ctx.Event(), ctx.Queue()
    reader = ctx.Process(target=_read_in_child, args=(out, stop, report))
    reader.start()
    try:
        for pair in range(15):
            barrier = ctx.Barrier(2)
            procs = [ctx.Process(target=_save_in_child, args=(r, out, barrier)) for r in runs]
            for p in procs:
                p.start()
            for p in procs:
                p.join(60)
            assert [p.exitcode for p in procs] == [0, 0], f"pair {pair}"
            assert _check_complete(out) in ("w0", "w1")
            assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    finally:
        stop.set()
        seen, errors = report.get(timeout=60)
        reader.join(60)
    assert errors == [] and set(seen) <= {"w0", "w1"} and seen


def test_concurrent_threads_never_mix_or_crash(robots, tmp_path):
    runs = [gtc.simulate(scenario(robots, duration=0.01 * (i + 1), name=f"w{i}")) for i in range(2)]
    out = tmp_path / "run"
    for pair in range(15):
        barrier, failures = threading.Barrier(2), []

        def write(r):
            barrier.wait()
            try:
                r.save(out, plot=False)
            except Exception as e:
                failures.append(repr(e))

        threads = [threading.Thread(target=write, args=(r,)) for r in runs]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        assert failures == [], f"pair {pair}"
        assert _check_complete(out) in ("w0", "w1")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


# Result.load and to_pandas -----------------------------------------------------------


def assert_identical(a: gtc.Result, b: gtc.Result):
    """Every field: arrays bit for bit (dtype, shape, bytes; NaN included), the rest equal."""
    from dataclasses import fields

    for f in fields(gtc.Result):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            x, y = np.asarray(x), np.asarray(y)
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), f.name
        else:
            assert type(x) is type(y) and x == y, f.name


def test_load_gives_back_the_saved_result(robots, result, tmp_path):
    assert np.isfinite(result.tau_ext_hat).all() and np.isfinite(result.V).all()
    assert_identical(gtc.Result.load(result.save(tmp_path / "a")), result)
    # a stopped run with NaN columns (no observer) and a message
    with pytest.warns(UserWarning):
        unstable = gtc.GTC(robots[0], K=-5 * 30 * H, Omega=30.0, H=H, allow_uncertified=True)
    with pytest.raises(gtc.SimulationError) as e:
        gtc.simulate(scenario(robots, duration=3.0, controller=unstable, max_error=0.5, log_every=3))
    failed = e.value.result
    assert not failed.success and failed.message and np.isnan(failed.tau_ext_hat).all()
    assert_identical(gtc.Result.load(failed.save(tmp_path / "b")), failed)


def test_load_gives_back_a_task_space_result(tmp_path):
    robot = gtc.Robot.lwr4plus(armature=ARMATURE)
    q0 = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0])
    ctrl = gtc.TaskGTC(robot, frame="lwr_link_7", orientation=True, joints=["e1"], K=[2000] * 3 + [200] * 3 + [200],
                       Omega=20.0, H=[30, 30, 30, 10, 5, 2, 2])
    x0 = ctrl.task_state(q0, np.zeros(7))[0]
    line = gtc.CartesianLine(x0[:3], x0[:3] + [0, 0.02, 0], 0.05, euler_start=x0[3:6], euler_end=x0[3:6], joints=list(x0[6:]))
    res = gtc.simulate(gtc.Scenario(robot=robot, controller=ctrl, trajectory=line, duration=0.05, q0=q0))
    assert res.x is not None and res.task_labels
    loaded = gtc.Result.load(res.save(tmp_path / "task"))
    assert_identical(loaded, res)
    assert json.dumps(loaded.metrics) == json.dumps(res.metrics)  # (NaN for the joint errors of a task run)


def test_load_refuses_what_is_not_a_gtc_result(tmp_path):
    with pytest.raises(ValueError, match="directory: '.*nothing' does not exist"):
        gtc.Result.load(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"is not a gtc result folder \(no results.npz\)"):
        gtc.Result.load(tmp_path / "empty")
    (tmp_path / "other").mkdir()
    np.savez(tmp_path / "other" / "results.npz", q=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="is not a gtc result saved by Result.save"):
        gtc.Result.load(tmp_path / "other")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "results.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="is not a readable gtc result"):
        gtc.Result.load(tmp_path / "bad")


def test_to_pandas_has_the_columns_its_docstring_names(result):
    df = result.to_pandas()
    names = result.joint_names
    logged = ["q", "qd", "q_meas", "qd_meas", "q_des", "qd_des", "qdd_des", "tau_cmd", "tau_applied", "tau_ext", "tau_ext_hat", "s",
              "q_err", "qd_err"]
    assert list(df.columns) == ["t"] + [f"{a}[{j}]" for a in logged for j in names] + ["V"]
    for doc_name in ("q_err[a1]", "qd_err[a1]", "q[a1]", "tau_ext_hat", "V"):
        assert doc_name in gtc.Result.to_pandas.__doc__
    np.testing.assert_array_equal(df["q_err[a2]"], result.q[:, 1] - result.q_des[:, 1])
    np.testing.assert_array_equal(df["qd_err[e1]"], result.qd[:, 2] - result.qd_des[:, 2])
    assert len(df) == result.t.size


# single files (replay pages, and the files of later tools) -------------------------------


def digest(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()


def page(kind="replay", body="hello"):
    return f"<!DOCTYPE html>\n<!-- {_results_dir.file_marker(kind)} -->\n<p>{body}</p>\n"


def test_a_single_file_replaces_only_gtcs_own_file_of_its_kind(tmp_path):
    target = tmp_path / "sub" / "page.html"
    assert _results_dir.write_file(target, page(body="one"), "replay") == target  # folders above are created
    assert _results_dir.file_kind(target) == "replay"
    _results_dir.write_file(target, page(body="two"), "replay")  # gtc's own: replaced
    assert "two" in target.read_text() and sorted(p.name for p in target.parent.iterdir()) == ["page.html"]
    # a user's file, a gtc file of another kind, a folder, a link, a path below a file: refused, unchanged
    user = tmp_path / "notes.html"
    user.write_text("<p>mine</p>")
    other = tmp_path / "robot.urdf"
    other.write_text(f"<?xml version='1.0'?>\n<!-- {_results_dir.file_marker('urdf')} -->\n<robot/>\n")
    link = tmp_path / "link.html"
    link.symlink_to(target)
    before = {p: digest(p) for p in (user, other, target)}
    for path, message in (
        (user, r"path: '.*notes.html' is a file gtc did not write \(no 'gtc-file' marker\); gtc replaces only its own files"),
        (other, r"path: '.*robot.urdf' is a gtc urdf file, not a replay file"),
        (tmp_path / "sub", r"path: expected a file, got '.*sub', which is a folder; give a file name, e.g. .*sub/replay.html"),
        (link, r"path: '.*link.html' is a symbolic link"),
        (user / "x.html", r"path: '.*notes.html/x.html' is below '.*notes.html', which is a file, not a folder"),
    ):
        with pytest.raises(ResultsDirError, match=message):
            _results_dir.write_file(path, page(), "replay")
        with pytest.raises(ResultsDirError, match=message):
            _results_dir.check_file_writable(path, "replay")
    assert {p: digest(p) for p in before} == before
    # gtc's own data must carry the marker of its kind (a programming error otherwise)
    with pytest.raises(ValueError, match=r"data: expected the marker file_marker\('replay'\)"):
        _results_dir.write_file(tmp_path / "new.html", "<p>no marker</p>", "replay")
    with pytest.raises(ValueError, match=r"data: expected the marker file_marker\('replay'\)"):
        _results_dir.write_file(tmp_path / "new.html", page("urdf"), "replay")
    assert not (tmp_path / "new.html").exists()
    # nothing left beside the files
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.html", "notes.html", "robot.urdf", "sub"]


def test_a_single_file_in_a_gtc_folder_is_listed_in_its_manifest(result, tmp_path):
    out = result.save(tmp_path / "run")
    _results_dir.write_file(out / "extra.html", page(), "replay")
    assert _results_dir.foreign_files(out) == []
    result.save(out)  # the folder stays gtc's: replaced whole, the page with it
    assert not (out / "extra.html").exists()
    # gtc's results.npz carries no marker: never replaced by a single file
    before = digest(out / "results.npz")
    with pytest.raises(ResultsDirError, match=r"-o: '.*results.npz' is a file gtc did not write"):
        _results_dir.write_file(out / "results.npz", page(), "replay", "-o")
    assert digest(out / "results.npz") == before


def test_a_single_file_in_a_read_only_place_is_refused():
    import shutil

    base = Path(tempfile.mkdtemp(prefix="gtc-ro-"))
    try:
        base.chmod(0o1777)
        ro = base / "ro"
        ro.mkdir()
        own = ro / "old.html"
        own.write_text(page())
        ro.chmod(0o555)

        def check():
            out = []
            for target in (ro / "new.html", own, ro / "a" / "b.html"):
                try:
                    _results_dir.write_file(target, page(), "replay", "-o")
                    out.append("written")
                except ResultsDirError as e:
                    out.append(str(e))
            return out

        outcome = _as_unprivileged_user(check)
        assert outcome == [f"-o: cannot write '{ro / 'new.html'}': '{ro}' is not writable (Permission denied)",
                           f"-o: cannot write '{own}': '{ro}' is not writable",
                           f"-o: cannot write '{ro / 'a' / 'b.html'}': '{ro}' is not writable (Permission denied)"]
        assert sorted(p.name for p in ro.iterdir()) == ["old.html"]
    finally:
        (base / "ro").chmod(0o755)
        shutil.rmtree(base)


def test_a_parts_folder_is_new_or_a_gtc_folder_of_its_kind_and_identity(result, tmp_path, monkeypatch):
    kw = dict(patterns=("results/part-*.bin",), identity={"base": "a"})
    out = _results_dir.open_parts_folder(tmp_path / "sweep", "sweep", **kw)
    (out / "results").mkdir()
    _results_dir.register(out, "results")
    (out / "results" / "part-1.bin").write_bytes(b"1")
    (out / "results" / ".x.gtc-partial-0123abcd").write_bytes(b"")  # a killed atomic write: gtc's
    assert _results_dir.foreign_files(out) == []
    # a second run needs resume; resume needs the same identity
    with pytest.raises(ResultsDirError, match=r"out: '.*sweep' already holds the results of a sweep; use resume to continue it"):
        _results_dir.open_parts_folder(out, "sweep", **kw)
    assert _results_dir.open_parts_folder(out, "sweep", resume=True, **kw) == out
    with pytest.raises(ResultsDirError, match=r"resume: '.*sweep' holds the results of another sweep \(base a; this one: base b\)"):
        _results_dir.open_parts_folder(out, "sweep", resume=True, patterns=kw["patterns"], identity={"base": "b"})
    # resume accepts nothing else: a missing or empty folder, a result folder, an old folder without a manifest
    (tmp_path / "empty").mkdir()
    run = result.save(tmp_path / "run")
    old = tmp_path / "old"
    (old / "results").mkdir(parents=True)
    (old / "results" / "part-1.bin").write_bytes(b"1")
    for target, message in ((tmp_path / "none", r"resume: expected a gtc sweep folder to continue, got '.*none', which does not exist"),
                            (tmp_path / "empty", r"resume: expected a gtc sweep folder to continue, got '.*empty', an empty folder"),
                            (run, r"out: '.*run' is a gtc result folder, not a sweep folder"),
                            (old, r"out: '.*old' holds files gtc did not write \(results, results/part-1.bin\)")):
        with pytest.raises(ResultsDirError, match=message):
            _results_dir.open_parts_folder(target, "sweep", resume=True, **kw)
    # a user's file in it, and the working directory: refused either way
    (out / "results" / "notes.txt").write_text("mine")
    with pytest.raises(ResultsDirError, match=r"holds files gtc did not write \(results/notes.txt\)"):
        _results_dir.open_parts_folder(out, "sweep", resume=True, **kw)
    monkeypatch.chdir(tmp_path / "empty")
    with pytest.raises(ResultsDirError, match="which is the working directory"):
        _results_dir.open_parts_folder(".", "sweep", **kw)
    assert not any((tmp_path / "empty").iterdir()) and not (tmp_path / "none").exists()


def test_write_into_writes_only_absent_or_listed_files(tmp_path):
    out = _results_dir.open_parts_folder(tmp_path / "sweep", "sweep")
    _results_dir.write_into(out, "best.csv", b"a\n")
    _results_dir.write_into(out, "best.csv", b"b\n")  # listed: replaced
    assert (out / "best.csv").read_bytes() == b"b\n" and _results_dir.foreign_files(out) == []
    assert sorted(p.name for p in out.iterdir()) == ["best.csv", MANIFEST]
    (out / "plot.png").write_bytes(b"mine")  # a user's file that appeared during the run
    with pytest.raises(ResultsDirError, match=r"--out: '.*sweep' holds files gtc did not write \(plot.png\)"):
        _results_dir.write_into(out, "plot.png", b"png", name="--out")
    assert (out / "plot.png").read_bytes() == b"mine"
    with pytest.raises(ResultsDirError, match="is not a gtc results folder"):
        _results_dir.write_into(tmp_path, "best.csv", b"x")
    assert not (tmp_path / "best.csv").exists()


# Result.load checks what it loads -------------------------------------------------------


def _spoilt_copies(result, tmp_path) -> dict:
    """A saved result spoilt in each way a folder can be: name -> (folder, the error's end)."""
    import shutil
    import zipfile

    good = result.save(tmp_path / "good")
    raw = (good / "results.npz").read_bytes()
    fields = dict(np.load(good / "results.npz"))
    cases = {}

    def copy(name, npz=None, **changes):
        d = tmp_path / name
        shutil.copytree(good, d)
        if npz is not None:
            (d / "results.npz").write_bytes(npz)
        if changes:
            z = dict(fields)
            for k, v in changes.items():
                if v is None:
                    del z[k]
                else:
                    z[k] = v
            np.savez(d / "results.npz", **z)
        return d

    n = len(result.joint_names)
    cases["empty"] = (copy("empty", b""), "is not a readable gtc result: the file is empty")
    cases["truncated"] = (copy("truncated", raw[: len(raw) // 2]), "is not a readable gtc result: a truncated or damaged npz archive")
    cases["cut short"] = (copy("short", raw[:100]), "is not a readable gtc result: a truncated or damaged npz archive")
    cases["garbage"] = (copy("garbage", bytes(range(256)) * 4), "is not a readable gtc result: not an npz archive")
    cases["pickle"] = (copy("pickle", q=np.array([{"a": 1}], dtype=object)), "a damaged entry (it holds a pickled object)")
    cases["no joint_names"] = (copy("names", joint_names=None), "is not a complete gtc result: no joint_names")
    cases["no q"] = (copy("noq", q=None), "is not a complete gtc result: no q")
    cases["short q"] = (copy("shape", q=fields["q"][:-2]),
                        f"q has shape ({result.t.size - 2}, {n}), expected ({result.t.size}, {n}) ({result.t.size} ticks in t, {n} columns)")
    cases["q columns"] = (copy("cols", q=fields["q"][:, :2]), f"q has shape ({result.t.size}, 2), expected ({result.t.size}, {n})")
    cases["V 2-D"] = (copy("v", V=fields["V"][:, None]), f"V has shape ({result.t.size}, 1), expected ({result.t.size},)")
    cases["log_every 0"] = (copy("every", log_every=np.array(0)), "log_every = 0, expected a whole number >= 1")
    cases["log_every list"] = (copy("every2", log_every=np.array([1, 2])), "log_every has shape (2,), expected a single value")
    cases["text q"] = (copy("text", q=np.full(fields["q"].shape, "x")), "q is not an array of numbers")
    cases["part of a group"] = (copy("group", x=np.zeros((result.t.size, 3))),
                                "its task arrays are in part (no xd, x_des, xd_des, x_err, task_labels)")
    d = copy("json")
    (d / "replay.json").write_text('{"robot": ')
    cases["broken replay.json"] = (d, f"'{d / 'replay.json'}' is not valid JSON (line 1, column 11: Expecting value)")
    d = copy("urdf")
    (d / "robot.urdf").unlink()
    cases["no robot.urdf"] = (d, f"'{d / 'robot.urdf'}' cannot be read (replay.json needs it)")
    d = copy("zip")
    with zipfile.ZipFile(d / "results.npz", "w") as z:
        z.writestr("notes.txt", "not numpy")
    cases["a zip of text"] = (d, "entry 'notes.txt' is not a numpy array")
    return cases


def test_load_refuses_a_spoilt_result_with_one_line_naming_the_file(result, tmp_path, capsys):
    from gtc import cli

    for case, (folder, end) in _spoilt_copies(result, tmp_path).items():
        with pytest.raises(ValueError) as e:
            gtc.Result.load(folder)
        msg = str(e.value)
        assert type(e.value) is ValueError and "\n" not in msg, case
        assert msg.startswith(f"directory: '{folder}") and end in msg, (case, msg)
        for leak in ("allow_pickle", "BadZipFile:", "KeyError", "Expecting value: line"):
            assert leak not in msg, (case, msg)
        # the command line: one line, rc 2
        assert cli.main(["replay", str(folder), "-o", str(tmp_path / "page.html")]) == 2, case
        err = [x for x in capsys.readouterr().err.strip().splitlines() if not x.startswith("gtc: warning: ")]
        assert err == [f"gtc: error: {msg}"], case
    assert not (tmp_path / "page.html").exists()


def test_remove_own_removes_only_a_listed_file(tmp_path):
    out = _results_dir.open_parts_folder(tmp_path / "sweep", "sweep")
    _results_dir.write_into(out, "old.png", b"png")
    (out / "mine.png").write_bytes(b"mine")
    assert _results_dir.remove_own(out, "old.png") and not (out / "old.png").exists()
    assert not _results_dir.remove_own(out, "mine.png") and (out / "mine.png").read_bytes() == b"mine"
    assert not _results_dir.remove_own(tmp_path, "sweep")  # no manifest there
    assert _results_dir.foreign_files(out) == ["mine.png"]
