"""A property-based fuzz test of gtc's writers and readers (Hypothesis), in the
style of test_fuzz.py: Result.save, Result.load, `gtc replay` and `gtc sweep`.

Each example builds a fresh workspace (a temporary folder holding a user's files,
a saved gtc result and a gtc sweep folder, with the working directory among the
user's files) and spoils one target path or option: an existing user file or
folder, the working directory or a folder above it, a file in place of a folder
(or a path below one), a symbolic link, a gtc folder of another kind or with a
user's file in it, the saved run's own results.npz, a corrupted results.npz, a
bad --fps or --workers. Then:

  - no user file changes (the SHA-256 of every one, before and after), nor the
    saved run's results.npz;
  - a valid target is written (and reads back); every other one is refused with
    one line that names the option (`directory: ...` from the API, rc 2 and
    `gtc: error: --out: ...` on the command line), never a traceback.

    GTC_FUZZ_EXAMPLES=N   examples per test (default 12 here, not test_fuzz's 25:
                          each example writes real folders and pages)
    GTC_FUZZ_RANDOM=1     a fresh random seed (default: derandomized)
    GTC_FUZZ_SHRINK=1     shrink a failing example (slower)
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import hashlib
import io
import os
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gtc
from gtc import cli
from gtc._results_dir import MANIFEST, ResultsDirError, file_kind
from test_fuzz import FUZZ

OUTPUTS = settings(FUZZ, max_examples=int(os.environ.get("GTC_FUZZ_EXAMPLES", "12")))
ROOT = Path(__file__).resolve().parents[1]
SWEEP = 'base = "base.toml"\nduration = {duration}\nbatch = 2\n[grid]\nk = [0.0, 10.0]\nOmega = [20.0, 30.0]\n'


@functools.lru_cache(maxsize=None)
def result() -> gtc.Result:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = gtc.Robot.lwr4plus()
        H = np.array([50, 50, 50, 20, 10, 5, 5.0])
        q0 = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0])
        return gtc.simulate(gtc.Scenario(robot=robot, controller=gtc.GTC(robot, K=10 * H, Omega=30.0, H=H),
                                         trajectory=gtc.Hold(q0), duration=0.03, log_lyapunov=False))


@functools.lru_cache(maxsize=None)
def sweep_template() -> Path:
    """A finished gtc sweep folder (copied into each workspace) and its sweep files."""
    from gtc.analysis.sweep import load_sweep, run_sweep

    d = Path(tempfile.mkdtemp(prefix="gtc-fuzz-sweep-"))
    atexit.register(shutil.rmtree, d, True)  # nothing left in /tmp after the tests
    (d / "base.toml").write_text((ROOT / "examples" / "lwr_tracking.toml").read_text())
    (d / "s.toml").write_text(SWEEP.format(duration=0.02))
    (d / "other.toml").write_text(SWEEP.format(duration=0.01))  # another sweep: another duration
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run_sweep(load_sweep(d / "s.toml"), d / "done", serial=True, progress=False)
    return d


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@contextlib.contextmanager
def workspace():
    """A temporary folder: user/ (the working directory, a user's files, among them
    names gtc writes), file.txt, link -> user, run/ (a saved gtc result), sweep/ (a
    gtc sweep folder) and the sweep files; yields (root, {protected file: hash})."""
    old = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="gtc-fuzz-") as d:
        root = Path(d)
        user = root / "user"
        user.mkdir()
        for name, text in (("notes.txt", "mine"), ("best.csv", "my,table\n"), ("replay.html", "<p>my page</p>"),
                           ("heatmap_k_omega.png", "my figure"), ("results.npz", "my archive")):
            (user / name).write_text(text)
        (root / "file.txt").write_text("a file")
        (root / "link").symlink_to(user)
        (root / "pagelink.html").symlink_to(user / "replay.html")
        run = result().save(root / "run")
        mixed = result().save(root / "mixed")
        (mixed / "notes.txt").write_text("mine, in a gtc folder")
        template = sweep_template()
        shutil.copytree(template / "done", root / "sweep")
        for name in ("base.toml", "s.toml", "other.toml"):
            shutil.copy(template / name, root / name)
        protected = [*user.iterdir(), root / "file.txt", mixed / "notes.txt", run / "results.npz"]
        os.chdir(user)
        try:
            yield root, {p: sha(p) for p in protected}
        finally:
            os.chdir(old)


def unchanged(protected: dict):
    for p, h in protected.items():
        assert p.is_file() and sha(p) == h, f"{p} was changed"


def run_cli(*args) -> tuple:
    """rc, the error lines (warnings and progress left out) and stdout of an in-process gtc command."""
    err, out = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        warnings.simplefilter("ignore")
        rc = cli.main([str(a) for a in args])
    lines = [x for x in err.getvalue().strip().splitlines() if x.startswith("gtc: ") and not x.startswith("gtc: warning: ")]
    return rc, lines, out.getvalue()


def refused_in_one_line(rc, lines, option: str, where: str):
    assert rc == 2, f"{where}: accepted (rc {rc})"
    assert len(lines) == 1 and lines[0].startswith(f"gtc: error: {option}: "), f"{where}: {lines}"


# Result.save: the folder -----------------------------------------------------------------

# target -> (path in the workspace, written?)
SAVE_TARGETS = {
    "new": ("out/new", True), "empty": ("empty", True), "an older gtc result": ("run", True),
    "the working directory": (".", False), "a folder above it": ("..", False), "a user's folder": ("user", False),
    "a file": ("file.txt", False), "below a file": ("file.txt/run", False), "a link": ("link", False),
    "a gtc folder with a user's file": ("mixed", False), "a sweep folder": ("sweep", False),
}


@OUTPUTS
@given(target=st.sampled_from(sorted(SAVE_TARGETS)), plot=st.booleans())
def test_result_save_targets(target, plot):
    rel, ok = SAVE_TARGETS[target]
    with workspace() as (root, protected):
        (root / "empty").mkdir()
        path = rel if rel in (".", "..") else root / rel
        try:
            out = result().save(path, plot=plot)
        except ResultsDirError as e:
            assert not ok, f"{target}: refused: {e}"
            assert "\n" not in str(e) and str(e).startswith("directory: "), f"{target}: {e}"
        else:
            assert ok, f"{target}: written"
            np.testing.assert_array_equal(gtc.Result.load(out).q, result().q)
        unchanged(protected)
        assert not [p for p in root.rglob("*gtc-partial*")], "a staging folder was left behind"


# Result.load: a corrupted results.npz -----------------------------------------------------


@st.composite
def corruptions(draw):
    kind = draw(st.sampled_from(["truncate", "flip", "drop", "reshape", "retype", "garbage", "empty"]))
    return kind, draw(st.integers(0, 10**6)), draw(st.integers(0, 255))


@OUTPUTS
@given(corruption=corruptions())
def test_result_load_of_a_corrupted_archive(corruption):
    kind, where, byte = corruption
    with workspace() as (root, _):
        path = root / "run" / "results.npz"
        raw = bytearray(path.read_bytes())
        fields = dict(np.load(path))
        keys = sorted(fields)
        if kind == "truncate":
            raw = raw[: where % len(raw)]
        elif kind == "flip":
            raw[where % len(raw)] ^= byte or 1
        elif kind == "garbage":
            raw = bytearray(np.random.default_rng(where).integers(0, 256, 1 + where % 5000, dtype=np.uint8).tobytes())
        elif kind == "empty":
            raw = bytearray()
        else:
            key = keys[where % len(keys)]
            if kind == "drop":
                del fields[key]
            elif kind == "reshape":
                a = fields[key]
                fields[key] = a.reshape(-1)[:-1] if a.size else np.zeros(3)
            else:
                fields[key] = np.full(np.shape(fields[key]), "x")
            buf = io.BytesIO()
            np.savez(buf, **fields)
            raw = bytearray(buf.getvalue())
        path.write_bytes(bytes(raw))
        try:
            loaded = gtc.Result.load(root / "run")
        except ValueError as e:
            msg = str(e)
            assert "\n" not in msg and msg.startswith(f"directory: '{path}'"), f"{kind}: {msg}"
            for leak in ("allow_pickle", "Traceback"):
                assert leak not in msg, f"{kind}: {msg}"
        else:  # a change that does not matter (e.g. a flipped byte in a file name's padding): a whole result
            T = loaded.t.size
            assert all(a.shape[0] == T for a in loaded.arrays().values()), kind
            assert loaded.q.shape == (T, len(loaded.joint_names)) and loaded.log_every >= 1, kind


# gtc replay: the page and its options ------------------------------------------------------

# target -> (the -o path, or None: in place; written?)
REPLAY_TARGETS = {
    "new": ("page.html", True), "new, in a new folder": ("pages/a/page.html", True), "gtc's own page": ("own.html", True),
    "in place": (None, True), "in place, next to a user's page": (None, False),
    "in place, not a gtc folder": (None, False),
    "a user's file": ("user/notes.txt", False), "a user's page": ("user/replay.html", False),
    "the run's results.npz": ("run/results.npz", False), "the result folder itself": ("run", False),
    "a folder": ("user", False), "the working directory": (".", False), "below a file": ("file.txt/page.html", False),
    "a link to a page": ("pagelink.html", False),
}
FPS = st.sampled_from(["10", "0", "-1", "nan", "inf", "1e9"])


@OUTPUTS
@given(target=st.sampled_from(sorted(REPLAY_TARGETS)), fps=FPS)
def test_gtc_replay_targets_and_options(target, fps):
    pytest.importorskip("meshcat")
    rel, ok = REPLAY_TARGETS[target]
    with workspace() as (root, protected):
        run = root / "run"
        result().replay(root / "own.html", fps=5)  # a page gtc wrote before
        if target == "in place, next to a user's page":
            (run / "replay.html").write_text("<p>my page</p>")
            protected[run / "replay.html"] = sha(run / "replay.html")
        if target == "in place, not a gtc folder":
            (run / MANIFEST).unlink()
        out = None if rel is None else (rel if rel == "." else root / rel)
        rc, lines, _ = run_cli("replay", run, *([] if out is None else ["-o", out]), "--fps", fps)
        good_fps = fps == "10"
        if ok and good_fps:
            assert rc == 0 and lines == [], f"{target}: {lines}"
            page = run / "replay.html" if out is None else out
            assert file_kind(page) == "replay"
        else:
            option = "--fps" if ok else ("RESULT_DIR" if out is None else "-o")
            if not ok and not good_fps:  # two spoilt: either may be named (the target is checked first)
                option = "RESULT_DIR" if out is None else "-o"
            refused_in_one_line(rc, lines, option, f"{target}, fps {fps}")
            if out is None and target != "in place, next to a user's page":
                assert not (run / "replay.html").exists()
        unchanged(protected)


# gtc sweep: the folder and its options -------------------------------------------------------

# target -> (--out, --resume?, written?)
SWEEP_TARGETS = {
    "new": ("out/new", False, True), "empty": ("empty", False, True), "resumed": ("sweep", True, True),
    "the working directory": (".", False, False), "the working directory, resumed": (".", True, False),
    "a folder above it": ("..", False, False), "a user's folder": ("user", False, False),
    "a user's folder, resumed": ("user", True, False), "a file": ("file.txt", False, False),
    "below a file": ("file.txt/out", False, False), "a link": ("link", False, False),
    "a gtc result folder": ("run", False, False), "a gtc result folder, resumed": ("run", True, False),
    "a sweep folder, not resumed": ("sweep", False, False), "a new folder, resumed": ("out/new", True, False),
    "another sweep's folder, resumed": ("sweep", True, False),
    "a sweep folder with a user's file": ("sweep", True, False),
}


@OUTPUTS
@given(target=st.sampled_from(sorted(SWEEP_TARGETS)), workers=st.sampled_from([None, "0", "-2"]))
def test_gtc_sweep_targets_and_options(target, workers):
    rel, resume, ok = SWEEP_TARGETS[target]
    with workspace() as (root, protected):
        (root / "empty").mkdir()
        if target == "a sweep folder with a user's file":
            (root / "sweep" / "results" / "notes.txt").write_text("mine")
            protected[root / "sweep" / "results" / "notes.txt"] = sha(root / "sweep" / "results" / "notes.txt")
        sweep_file = root / ("other.toml" if target.startswith("another") else "s.toml")
        out = rel if rel in (".", "..") else root / rel
        args = ["sweep", sweep_file, "--out", out, "--serial"] + (["--resume"] if resume else [])
        if workers is not None:
            args = ["sweep", sweep_file, "--out", out, "--workers", workers] + (["--resume"] if resume else [])
        rc, lines, stdout = run_cli(*args)
        if workers is not None:
            refused_in_one_line(rc, lines, "--workers", f"{target}, workers {workers}")
        elif ok:
            assert rc == 0 and lines == [], f"{target}: {lines}"
            assert (Path(out) / "best.csv").read_text().startswith("metric,value,k,Omega")
            assert "best rms_q_err" in stdout
        else:
            option = "--resume" if resume and target in ("a new folder, resumed", "another sweep's folder, resumed") else "--out"
            refused_in_one_line(rc, lines, option, target)
        unchanged(protected)
        assert not [p for p in root.rglob("*gtc-partial*")]
