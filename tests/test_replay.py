"""3D replays (gtc.viz.replay): the page is self-contained, and what it animates is
checked against independent computations: Pinocchio's own forward kinematics of
the URDF, the plant's logged external torques (J^T F of the drawn push arrows),
the desired trajectory and the task-space target. The browser tests are in
test_browser.py."""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gtc
from gtc.models import lwr4plus

pytest.importorskip("meshcat", reason="replays need the meshcat package (requirements-dev.txt)")
import umsgpack  # noqa: E402  (a dependency of meshcat)

from gtc.viz import replay as rp  # noqa: E402

H3 = np.array([15, 15, 15, 6, 3, 1.5, 1.5])
EXP3_Q = np.array([-np.pi / 2, np.pi / 2, 0, 0, 0, 0, 0])
# URLs in meshcat's viewer that never load anything: an XML namespace, and the
# websocket of viewer.connect(), which a static page does not call
INERT_URLS = {"http://www.w3.org/1999/xhtml", "ws://${location.host}`"}


def commands(page: str) -> list:
    """The meshcat commands embedded in a static page, decoded."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def tracks(page: str) -> dict:
    """path -> {property: (times [frames], values)} of the page's animation."""
    anim = [c for c in commands(page) if c["type"] == "set_animation"]
    assert len(anim) == 1
    out = {}
    for a in anim[0]["animations"]:
        out[a["path"]] = {t["name"][1:]: ([k["time"] for k in t["keys"]], np.array([k["value"] for k in t["keys"]]))
                          for t in a["clip"]["tracks"]}
    return out


def push_scenario(k=0.0, duration=1.2, **kw):
    robot = gtc.Robot.lwr4plus()
    push = gtc.FramePush("lwr_link_7", force=(15.0, 0.0, -10.0), stiffness=50.0, damping=5.0, t_start=0.3, t_end=0.9,
                         shape="ramp", rise=0.2)
    return gtc.Scenario(robot=robot, controller=gtc.GTC(robot, K=k * H3, Omega=30.0, H=H3), trajectory=gtc.Hold(EXP3_Q),
                        duration=duration, plant=gtc.PlantSpec(robot=gtc.Robot.lwr4plus(armature=[0.05] * 7)),
                        disturbances=[push, gtc.Step("a3", 4.0, 0.5, 0.8)], name=f"push K = {k:g} H", **kw)


@pytest.fixture(scope="module")
def push_runs():
    return gtc.simulate(push_scenario(0.0)), gtc.simulate(push_scenario(100.0))


@pytest.fixture(scope="module")
def push_page(push_runs):
    return rp.replay_html(list(push_runs), title="push", labels=["SLC", "K = 100 H"], fps=25)


def test_page_is_self_contained(push_page):
    # no external script, style sheet, image or frame; every URL in the text is inert
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)\s*=", push_page, re.I)
    urls = set(re.findall(r"(?:https?|wss?|ftp)://[^\"' )<>\\]*", push_page))
    assert urls <= INERT_URLS, urls - INERT_URLS
    assert "viewer.connect(" not in push_page
    assert push_page.count("MeshCat.Viewer") >= 1 and "gtcReplay" in push_page


def test_arm_and_ghost_follow_independent_kinematics(push_runs, push_page):
    model = pin.buildModelFromXML(lwr4plus.urdf("identified"))
    data = model.createData()
    tr = tracks(push_page)
    for i, r in enumerate(push_runs):
        frames, _ = tr[f"/meshcat/run{i}/arm/j7"]["position"]
        assert frames == list(range(len(frames))) and len(frames) == int(round(r.t[-1] * 25)) + 1
        for f in (0, len(frames) // 2, len(frames) - 1):
            tick = int(np.argmin(np.abs(r.t - f / 25)))  # the nearest tick
            pin.forwardKinematics(model, data, r.q[tick])
            for j in range(1, 8):
                pos = tr[f"/meshcat/run{i}/arm/j{j}"]["position"][1][f]
                np.testing.assert_allclose(pos, data.oMi[j].translation, atol=1e-9)
            # three.js quaternions are (x, y, z, w)
            qx = tr[f"/meshcat/run{i}/arm/j7"]["quaternion"][1][f]
            R = pin.Quaternion(qx[3], qx[0], qx[1], qx[2]).toRotationMatrix()
            np.testing.assert_allclose(R, data.oMi[7].rotation, atol=1e-9)
            pin.forwardKinematics(model, data, r.q_des[tick])
            np.testing.assert_allclose(tr[f"/meshcat/run{i}/ghost/j7"]["position"][1][f], data.oMi[7].translation, atol=1e-9)
    # the push deflects the arm: the flange of SLC moves further than K = 100 H's
    dev = [np.ptp(tr[f"/meshcat/run{i}/arm/j7"]["position"][1], axis=0).max() for i in range(2)]
    assert dev[0] > 2 * dev[1] > 0


def test_push_arrows_give_the_plants_external_torques(push_runs):
    # J(q)^T F of the drawn forces plus the joint steps = the torques the plant applied (its log)
    r = push_runs[0]
    robot = rp.replay_robot(r)
    ticks = np.arange(0, r.t.size, 7)
    (_, pts, F), = rp.push_forces(r, robot, r.t[ticks], r.q[ticks], r.qd[ticks])
    tau_steps = rp.joint_torques(r, robot, r.t[ticks])
    frame = robot.frame_id("lwr_link_7")
    for i, k in enumerate(ticks):
        J = robot.frame_jacobian(r.q[k], frame)[:3]
        np.testing.assert_allclose(J.T @ F[i] + tau_steps[i], r.tau_ext[k], atol=1e-9)
        np.testing.assert_allclose(pts[i], robot.frame_position(r.q[k], frame), atol=1e-12)
    assert np.abs(F).max() > 10 and np.count_nonzero(tau_steps[:, 3]) > 0


def test_push_arrow_visible_only_while_pushing(push_runs, push_page):
    tr = tracks(push_page)
    frames, vis = tr["/meshcat/run0/push0"]["visible"]
    t = np.array(frames) / 25
    on = (t > 0.3) & (t < 0.9)  # frames at 0.28, 0.32, ..., 0.88, 0.92 s: none on the edges
    assert vis.astype(bool)[on].all() and not vis.astype(bool)[(t < 0.3) | (t >= 0.9)].any()
    # the torque arrow of joint a3 (index 3) is on for 0.5 <= t < 0.8
    frames, vis = tr["/meshcat/run0/torque3"]["visible"]
    t = np.array(frames) / 25
    np.testing.assert_array_equal(vis.astype(bool), (t >= 0.5 - 1e-9) & (t < 0.8 - 1e-9))


def test_primitives_follow_the_lwr_joint_offsets():
    kin = rp._Kinematics(gtc.Robot.lwr4plus())
    assert not kin.has_meshes
    model = pin.buildModelFromXML(lwr4plus.urdf("identified"))
    # a cylinder from each joint frame to its child joint's origin (the URDF offset), at its middle, along it
    for j in range(1, 8):
        c = model.jointPlacements[j].translation
        if np.linalg.norm(c) < 1e-4:
            continue
        ok = [p for p in kin.parts if p.kind == "cylinder" and p.joint == model.parents[j]
              and np.allclose(p.placement[:3, 3], c / 2, atol=1e-12)]
        assert len(ok) == 1
        assert ok[0].size[0] == pytest.approx(np.linalg.norm(c), abs=1e-12)
        np.testing.assert_allclose(ok[0].placement[:3, 1], c / np.linalg.norm(c), atol=1e-12)


def test_panda_meshes_simplified_and_ten_seconds_under_four_mb(tmp_path):
    robot = gtc.Robot.example("panda")
    H = np.full(7, 5.0)
    q0 = np.array([0, -0.5, 0, -2.0, 0, 1.6, 0.8])
    sc = gtc.Scenario(robot=robot, controller=gtc.GTC(robot, K=10 * H, Omega=10.0, H=H), log_lyapunov=False,
                      trajectory=gtc.SumOfCosines(q0, [[0.3] * 7], [5.0], 10.0), duration=10.0)
    r = gtc.simulate(sc)
    kin = rp._Kinematics(robot, max_triangles=2000)
    meshes = [p for p in kin.parts if p.kind == "mesh"]
    assert len(meshes) >= 8 and all(len(p.faces) <= 2000 for p in meshes)
    # the wheel's meshes have far more triangles than that
    full = rp._Kinematics(robot, max_triangles=10 ** 9)
    assert sum(len(p.faces) for p in full.parts) > 5 * sum(len(p.faces) for p in meshes)
    path = r.replay(tmp_path / "panda.html")
    size = path.stat().st_size
    assert 0.5e6 < size < 4e6, size
    page = path.read_text()
    assert sum(c["type"] == "set_object" and c["object"]["geometries"][0]["type"] == "BufferGeometry" for c in commands(page)) >= 16


def test_task_space_target_path():
    robot = gtc.Robot.lwr4plus()
    q0 = np.array([0.1, 0.6, 0.1, -1.2, 0.2, 0.8, 0.1])
    kw = dict(frame="lwr_link_7", orientation=True, joints=["e1"])
    x0, _ = gtc.TaskGTC(robot, K=1.0, Omega=1.0, H=1.0, **kw).task_state(q0, np.zeros(7))
    circle = gtc.CartesianCircle(center=x0[:3] - [0, 0, 0.05], radius=0.05, normal=[1, 0, 0], duration=1.0,
                                 euler=x0[3:6], joints=list(x0[6:]))
    ctrl = gtc.TaskGTC(robot, K=[2000.0] * 3 + [200.0] * 4, Omega=20.0, H=[30, 30, 30, 10, 5, 2, 2], **kw)
    sc = gtc.Scenario(robot=robot, controller=ctrl, trajectory=circle, duration=1.0, q0=q0)
    r = gtc.simulate(sc, raise_on_failure=False)
    page = rp.replay_html(r, fps=20)
    tr = tracks(page)
    frames, pos = tr["/meshcat/run0/target"]["position"]
    for f in (0, len(frames) // 2, len(frames) - 1):
        np.testing.assert_allclose(pos[f], r.x_des[int(np.argmin(np.abs(r.t - f / 20))), :3], atol=1e-12)
    lines = [c for c in commands(page) if c["type"] == "set_object" and c["path"].endswith("target_path")]
    assert len(lines) == 1 and "/meshcat/run0/ghost/j1" not in tr  # no joint-space ghost for a task-space run


def test_sequence_layout_shows_one_run_at_a_time(push_runs):
    page = rp.replay_html(list(push_runs), layout="sequence", fps=10)
    tr = tracks(page)
    n0 = int(round(push_runs[0].t[-1] * 10)) + 1
    _, v0 = tr["/meshcat/run0"]["visible"]
    _, v1 = tr["/meshcat/run1"]["visible"]
    assert v0.astype(bool)[:n0].all() and not v0.astype(bool)[n0:].any()
    np.testing.assert_array_equal(v1.astype(bool), ~v0.astype(bool))


def test_bad_arguments_are_named(push_runs):
    r = push_runs[0]
    with pytest.raises(ValueError, match="layout: expected one of 'side_by_side', 'sequence', got 'grid'"):
        rp.replay_html(r, layout="grid")
    with pytest.raises(ValueError, match=r"fps: expected a finite value > 0 \[1/s\], got 0"):
        rp.replay_html(r, fps=0)
    with pytest.raises(ValueError, match="labels: expected 2 labels"):
        rp.replay_html(list(push_runs), labels=["one"])
    with pytest.raises(ValueError, match="results: expected a gtc Result"):
        rp.replay_html([])
    bare = type(r)(**{**r.__dict__, "replay_info": None})
    with pytest.raises(ValueError, match="replay_info; pass robot="):
        rp.replay_html(bare)
    assert "MeshCat" in rp.replay_html(bare, robot=gtc.Robot.lwr4plus(), fps=5)


def test_saved_result_replays_from_its_folder(push_runs, tmp_path):
    r = push_runs[0]
    r.save(tmp_path / "run")
    assert (tmp_path / "run" / "robot.urdf").read_text() == gtc.Robot.lwr4plus().urdf
    back = gtc.Result.load(tmp_path / "run")
    np.testing.assert_array_equal(back.q, r.q)
    assert back.replay_info["pushes"] == r.replay_info["pushes"]
    robot = rp.replay_robot(back)
    np.testing.assert_allclose(robot.frame_position(r.q[-1], "lwr_link_7"),
                               gtc.Robot.lwr4plus().frame_position(r.q[-1], "lwr_link_7"), atol=1e-14)
    out = subprocess.run([sys.executable, "-m", "gtc", "replay", str(tmp_path / "run"), "-o", str(tmp_path / "r.html"), "--fps", "10"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "MB)" in out.stdout and (tmp_path / "r.html").stat().st_size > 1e5
    bad = subprocess.run([sys.executable, "-m", "gtc", "replay", str(tmp_path / "nothing")], capture_output=True, text=True)
    assert bad.returncode == 2 and "RESULT_DIR: expected a folder written by Result.save" in bad.stderr


def test_simulate_command_writes_a_replay(tmp_path):
    out = subprocess.run([sys.executable, "-m", "gtc", "simulate", "examples/lwr_tracking.toml", "--duration", "0.3",
                          "--out", str(tmp_path / "o"), "--replay", "--fps", "10"], capture_output=True, text=True,
                         cwd=str(__import__("pathlib").Path(__file__).parents[1]))
    assert out.returncode == 0, out.stderr
    page = (tmp_path / "o" / "replay.html").read_text()
    assert len(tracks(page)["/meshcat/run0/arm/j1"]["position"][0]) == 4  # 0, 0.1, 0.2, 0.3 s (last tick 0.299 s)


def test_report_without_a_browser_notes_the_missing_strip(push_runs, tmp_path, monkeypatch):
    from types import SimpleNamespace

    monkeypatch.setenv("GTC_CHROMIUM", "no-such-browser-here")
    e3 = SimpleNamespace(k_values=(0.0, 100.0), results=push_runs)
    setup = SimpleNamespace(exp3_push=push_scenario().disturbances[0], exp3_duration=1.2)
    title, images, body = rp.report_replays(tmp_path, e3, None, setup)
    assert images == [] and "Still frames of the push skipped: no chromium on PATH" in body
    assert "href='replay_exp3.html'" in body and (tmp_path / "replay_exp3.html").stat().st_size > 1e5


# the page is one of gtc's single files (gtc._results_dir.write_file) -------------------------


def digests(folder) -> dict:
    import hashlib

    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def replay_cli(capsys, *args) -> tuple:
    """rc and the error lines of an in-process `gtc replay`."""
    import gtc.cli

    rc = gtc.cli.main(["replay", *map(str, args)])
    err = [x for x in capsys.readouterr().err.strip().splitlines() if not x.startswith("gtc: warning: ")]
    return rc, err


@pytest.fixture(scope="module")
def short_run():
    return gtc.simulate(push_scenario(duration=0.1))


def test_replay_never_overwrites_the_run_or_a_users_file(short_run, tmp_path, capsys):
    from gtc._results_dir import foreign_files

    run = short_run.save(tmp_path / "run")
    user = tmp_path / "slides.html"
    user.write_text("<p>my slides</p>")
    before = digests(tmp_path)
    for target, message in (
        (run / "results.npz", f"-o: '{run / 'results.npz'}' is a file gtc did not write (no 'gtc-file' marker)"),
        (user, f"-o: '{user}' is a file gtc did not write (no 'gtc-file' marker)"),
        (run, f"-o: expected a file, got '{run}', which is a folder; give a file name, e.g. {run / 'replay.html'}"),
        (tmp_path, f"-o: expected a file, got '{tmp_path}', which is a folder"),
        (user / "p.html", f"-o: '{user / 'p.html'}' is below '{user}', which is a file, not a folder"),
    ):
        rc, err = replay_cli(capsys, run, "-o", target, "--fps", "10")
        assert rc == 2 and len(err) == 1 and err[0].startswith(f"gtc: error: {message}"), err
    assert digests(tmp_path) == before
    gtc.Result.load(run)  # the run is still there
    # gtc's own page is replaced, in place it is listed in the folder's manifest
    assert replay_cli(capsys, run, "-o", tmp_path / "page.html", "--fps", "10") == (0, [])
    assert replay_cli(capsys, run, "-o", tmp_path / "page.html", "--fps", "5") == (0, [])
    assert replay_cli(capsys, run, "--fps", "10") == (0, [])
    assert foreign_files(run) == [] and "gtc-file: replay" in (run / "replay.html").read_text()[:1000]
    assert replay_cli(capsys, run, "--fps", "5") == (0, [])


def test_an_in_place_replay_checks_the_folder_before_it_writes(short_run, tmp_path, capsys):
    import shutil

    from gtc._results_dir import MANIFEST, foreign_files

    # a folder with a result but no manifest (e.g. copied by hand) and a user's replay.html
    run = short_run.save(tmp_path / "run")
    bare = tmp_path / "bare"
    shutil.copytree(run, bare)
    (bare / MANIFEST).unlink()
    (bare / "replay.html").write_text("<p>my page</p>")
    rc, err = replay_cli(capsys, bare, "--fps", "10")
    assert rc == 2 and err == [f"gtc: error: RESULT_DIR: '{bare}' is not a gtc results folder (no gtc-manifest.json): "
                               "the page is not written into it; give -o FILE"]
    assert (bare / "replay.html").read_text() == "<p>my page</p>"
    # a gtc folder with a user's replay.html: refused, the page neither overwritten nor listed as gtc's
    (run / "replay.html").write_text("<p>my page</p>")
    rc, err = replay_cli(capsys, run, "--fps", "10")
    assert rc == 2 and err == [f"gtc: error: RESULT_DIR: '{run / 'replay.html'}' is a file gtc did not write (no 'gtc-file' "
                               "marker); gtc replaces only its own files: give a new name, or move that file away"]
    assert (run / "replay.html").read_text() == "<p>my page</p>" and foreign_files(run) == ["replay.html"]


def test_replay_into_a_read_only_place_is_one_line(short_run, tmp_path):
    import os
    import tempfile

    if os.geteuid() == 0:  # root writes anywhere: the check runs as the user nobody
        from test_results_dir import _as_unprivileged_user
    else:
        _as_unprivileged_user = lambda fn: fn()  # noqa: E731
    base = Path(tempfile.mkdtemp(prefix="gtc-ro-"))
    try:
        run = short_run.save(base / "run")
        for p in [base, *base.rglob("*")]:
            p.chmod(0o755 if p.is_dir() else 0o644)
        ro = base / "ro"
        ro.mkdir(mode=0o555)
        ro.chmod(0o555)

        def go():
            import contextlib
            import io

            import gtc.cli

            out = []
            for args in (["-o", ro / "p.html"], []):  # []: into run/, which this user may not write
                err = io.StringIO()
                with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                    rc = gtc.cli.main(["replay", str(run), *map(str, args), "--fps", "5"])
                out.append([rc, err.getvalue()])
            return out

        for rc, stderr in _as_unprivileged_user(go):
            lines = [x for x in stderr.strip().splitlines() if not x.startswith("gtc: warning: ")]
            assert rc == 2 and len(lines) == 1 and "Traceback" not in stderr, stderr
            assert re.match(r"gtc: error: (-o|RESULT_DIR): cannot write '.*': '.*' is not writable", lines[0]), lines[0]
    finally:
        (base / "ro").chmod(0o755)
        import shutil

        shutil.rmtree(base)


def test_a_page_too_large_is_refused_before_it_is_built(short_run, tmp_path, capsys, monkeypatch):
    run = short_run.save(tmp_path / "run")
    frames, size = rp.page_size([short_run], 1e9)
    assert frames == int(round(short_run.t[-1] * 1e9)) + 1 and size > 1e11
    assert rp.page_size([short_run], 10)[0] == len(rp._display_ticks(short_run.t, 10))
    monkeypatch.setattr(rp, "_make_run", lambda *a: pytest.fail("the page was being built"))
    with pytest.raises(ValueError, match=rf"fps: 1e\+09 frames per second need {frames:,} display frames, a page of about "
                                         r"[\d,]+ MB; the limit is 256 MB \(gtc.viz.replay.MAX_PAGE_BYTES\): give fps <= "):
        rp.replay_html(short_run, fps=1e9)
    rc, err = replay_cli(capsys, run, "--fps", "1e9")
    assert rc == 2 and len(err) == 1 and err[0].startswith(f"gtc: error: --fps: 1e+09 frames per second need {frames:,} display frames")
    assert not (run / "replay.html").exists()
    # gtc simulate --replay: refused before the run
    from gtc import cli
    from gtc.simulation import scenario as scenario_module

    monkeypatch.setattr(scenario_module, "simulate", lambda *a, **k: pytest.fail("the run started"))
    rc = cli.main(["simulate", str(Path(__file__).parents[1] / "examples" / "lwr_tracking.toml"), "--out", str(tmp_path / "o"), "--replay", "--fps", "1e9"])
    assert rc == 2 and "--fps: 1e+09 frames per second need" in capsys.readouterr().err and not (tmp_path / "o").exists()
