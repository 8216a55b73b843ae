"""3D replays of results: one self-contained HTML page per replay, viewed in
any browser without a server or the network.

    result = gtc.simulate(scenario)
    result.replay("replay.html")                          # or: gtc replay RESULT_DIR -o replay.html
    write_replay([slc, stiff], "push.html", title="Exp. 3", labels=["SLC", "K = 100 H"],
                 layout="side_by_side")                   # or "sequence": one after the other

The viewer is meshcat's (its three.js page ships in the `meshcat` wheel): the
scene is sent to meshcat's own server on 127.0.0.1 (started for the call,
ended after it) and `static_html()` returns the page with every script and
mesh inlined. What the page shows:
- the arm over the run, posed by Pinocchio's joint placements (forward
  kinematics of the reduced model: locked joints held as in gtc.Robot), at a
  display rate of `fps` frames per second of simulated time;
- the desired pose q_des as a transparent ghost (joint-space runs);
- the task-space target path and the moving target (task-space runs);
- arrows for external forces: FramePush forces at their frames (recomputed
  from the logged state with the plant's law F = shape(t) force -
  stiffness (p - anchor) - damping p_dot) and joint-torque disturbances as
  torque vectors along the joint axes (right-hand rule), with length
  proportional to the magnitude;
- meshcat's controls (play, pause, reset, time slider) opened, and a legend.
The page also defines `window.gtcReplay` (`ready()`, `seek(t)`, `duration`)
and reads `?t=SECONDS` (pause at that time), for tests and still frames.

Size: every display frame adds a keyframe per animated node (about 130 bytes
each: an arm of n joints has n + 1 nodes, its ghost as many again), so the
page grows with fps times the run's duration. replay_html estimates the page
before it computes anything and refuses (ValueError naming fps, with the
number of frames it would need) a page above MAX_PAGE_BYTES (256 MB).

Files: write_replay writes the page through gtc._results_dir.write_file: the
page carries gtc's marker (a comment "gtc-file: replay ..." near its top), a
new file is created, a page gtc wrote is replaced atomically, and any other
file, a folder or an unwritable place is refused before the page is built.

Geometry: the URDF's visual meshes where it has them (package:// paths
resolved against the example-robot-data wheel and `package_dirs`),
simplified to at most `max_triangles` per mesh (fast-simplification's
quadric decimation; the ghost gets a third of that); otherwise cylinders
and spheres between the joint frames (the built-in LWR IV+ has no meshes).
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .. import _results_dir

LAYOUTS = ("side_by_side", "sequence")
MAX_PAGE_BYTES = 256e6  # the largest replay page gtc writes [bytes] (its estimate, see page_size)
_BYTES_PER_KEY = 130  # one animated node at one display frame (position + quaternion), measured on the LWR

# colors of the runs (arm, ghost, arrows)
_ARM_COLORS = (0xE8833A, 0x4C8BD6, 0x59A14F, 0xB07AA1)
_GHOST_COLOR = 0x7FD1FF
_PUSH_COLOR = 0xE03030
_TORQUE_COLOR = 0xA040C0
_TARGET_COLOR = 0x20B050


def _meshcat():
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.transformations
    except ImportError as e:
        raise ImportError("replays need the meshcat package: pip install 'gtc[replay]' (or pip install meshcat)") from e
    return meshcat


# robot geometry ---------------------------------------------------------------------


@dataclass
class _Part:
    """One piece of geometry rigidly attached to joint `joint` (0 = the base)."""

    joint: int
    placement: np.ndarray  # (4, 4) in the joint frame
    kind: str  # "mesh", "cylinder", "sphere", "box"
    vertices: Optional[np.ndarray] = None  # (V, 3) [m], meshes
    faces: Optional[np.ndarray] = None  # (F, 3)
    size: tuple = ()  # cylinder (height, radius), sphere (radius,), box (x, y, z)
    color: int = 0xD9D9D9


class _Kinematics:
    """Pinocchio's reduced model of a gtc.Robot's URDF and the parts drawn on it."""

    def __init__(self, robot, *, max_triangles: int = 3000, package_dirs: Sequence[str] = ()):
        import pinocchio as pin

        self.pin = pin
        xml = robot.urdf
        if xml is None:
            raise ValueError("robot: expected a gtc.Robot built from a URDF (it keeps its XML), got one without")
        args = robot._build_args
        full = pin.buildModelFromXML(xml)
        dirs = [str(d) for d in package_dirs] + _example_robot_data_dirs()
        try:
            visual = pin.buildGeomFromUrdfString(full, xml, pin.GeometryType.VISUAL, package_dirs=dirs)
        except (RuntimeError, ValueError) as e:
            warnings.warn(f"replay: the URDF's visual meshes did not load ({e}); drawing the kinematics instead")
            visual = pin.GeometryModel()
        locked = [full.getJointId(j) for j in args.get("locked_joints", ())]
        q_ref = pin.neutral(full)
        for jid, value in zip(locked, args.get("locked_positions", ()) or [0.0] * len(locked)):
            q_ref[full.joints[jid].idx_q] = value
        if locked:
            self.model, visual = pin.buildReducedModel(full, visual, locked, q_ref)
        else:
            self.model = full
        self.data = self.model.createData()
        names = list(self.model.names)
        # gtc's joint order -> Pinocchio's configuration (continuous joints are (cos, sin) there)
        self.joint_ids = [names.index(n) for n in robot.joint_names]
        self.continuous = [self.model.joints[j].nq == 2 for j in self.joint_ids]
        self.parts = self._mesh_parts(visual, max_triangles) if len(visual.geometryObjects) else self._primitive_parts()
        self.has_meshes = any(p.kind == "mesh" for p in self.parts)

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's q of gtc's q (nv,) [rad or m]."""
        out = self.pin.neutral(self.model)
        for v, jid, cont in zip(q, self.joint_ids, self.continuous):
            i = self.model.joints[jid].idx_q
            if cont:
                out[i], out[i + 1] = math.cos(v), math.sin(v)
            else:
                out[i] = v
        return out

    def placements(self, q: np.ndarray) -> np.ndarray:
        """(njoints, 4, 4) world placements of the joint frames (index 0 the base) at gtc's q."""
        self.pin.forwardKinematics(self.model, self.data, self.configuration(q))
        return np.array([m.homogeneous for m in self.data.oMi])

    def joint_axes(self, q: np.ndarray) -> np.ndarray:
        """(nv,) x 3 world axes of gtc's joints (angular part of the motion subspace; linear for prismatic)."""
        self.pin.forwardKinematics(self.model, self.data, self.configuration(q))
        axes = []
        for jid in self.joint_ids:
            S = np.asarray(self.data.joints[jid].S).reshape(6, -1)[:, 0]
            local = S[3:] if np.linalg.norm(S[3:]) > 0 else S[:3]
            axes.append(self.data.oMi[jid].rotation @ (local / np.linalg.norm(local)))
        return np.array(axes)

    def _mesh_parts(self, visual, max_triangles: int) -> list:
        parts = []
        for g in visual.geometryObjects:
            geom = g.geometry
            color = _rgb(g.meshColor)  # the URDF's material, Pinocchio's light grey without one
            M = g.placement.homogeneous
            name = type(geom).__name__
            if hasattr(geom, "num_tris") and geom.num_tris > 0:
                V = np.asarray(geom.vertices(), dtype=np.float64) * np.asarray(g.meshScale)
                F = np.array([[t[0], t[1], t[2]] for t in (geom.tri_indices(i) for i in range(geom.num_tris))], dtype=np.int64)
                parts.append(_Part(g.parentJoint, M, "mesh", V, F, color=color))
            elif name == "Cylinder":
                parts.append(_Part(g.parentJoint, M @ _rot_x(math.pi / 2), "cylinder", size=(2 * geom.halfLength, geom.radius), color=color))
            elif name == "Capsule":
                for z in (-geom.halfLength, geom.halfLength):
                    parts.append(_Part(g.parentJoint, M @ _translation([0, 0, z]), "sphere", size=(geom.radius,), color=color))
                parts.append(_Part(g.parentJoint, M @ _rot_x(math.pi / 2), "cylinder", size=(2 * geom.halfLength, geom.radius), color=color))
            elif name == "Sphere":
                parts.append(_Part(g.parentJoint, M, "sphere", size=(geom.radius,), color=color))
            elif name == "Box":
                parts.append(_Part(g.parentJoint, M, "box", size=tuple(2 * np.asarray(geom.halfSide)), color=color))
            else:
                warnings.warn(f"replay: visual geometry {g.name!r} of type {name} is not drawn")
        # simplify each mesh to the triangle budget
        for p in parts:
            if p.kind == "mesh":
                p.vertices, p.faces = simplify(p.vertices, p.faces, max_triangles)
        return parts

    def _primitive_parts(self) -> list:
        """Cylinders from each joint frame to its children (joints and frames), spheres at the joints."""
        model = self.model
        children = {j: [] for j in range(model.njoints)}
        for j in range(1, model.njoints):
            children[model.parents[j]].append(model.jointPlacements[j].translation.copy())
        for f in model.frames:
            if f.type in (self.pin.FrameType.BODY, self.pin.FrameType.OP_FRAME, self.pin.FrameType.FIXED_JOINT):
                children[f.parentJoint].append(f.placement.translation.copy())
        lengths = [np.linalg.norm(c) for cs in children.values() for c in cs]
        reach = max(sum(lengths), 0.2)
        radius = float(np.clip(0.045 * reach, 0.015, 0.08))
        parts = [_Part(0, _translation([0, 0, -0.02 * reach]) @ _rot_x(math.pi / 2), "cylinder", size=(0.04 * reach, 2.2 * radius), color=0x555555)]
        for j in range(model.njoints):
            color = 0x888888 if j == 0 else _ARM_COLORS[0]
            if j > 0:
                parts.append(_Part(j, np.eye(4), "sphere", size=(1.15 * radius,), color=0x444444))
            for c in children[j]:
                L = float(np.linalg.norm(c))
                if L < 1e-4:
                    continue
                parts.append(_Part(j, _segment(np.zeros(3), c), "cylinder", size=(L, radius), color=color))
        return parts


def simplify(vertices: np.ndarray, faces: np.ndarray, max_triangles: int):
    """(V, 3), (F, 3) reduced to at most about `max_triangles` faces (quadric decimation)."""
    if len(faces) <= max_triangles:
        return vertices, faces
    import fast_simplification

    v, f = fast_simplification.simplify(np.ascontiguousarray(vertices, dtype=np.float32),
                                        np.ascontiguousarray(faces, dtype=np.int32),
                                        target_reduction=1.0 - max_triangles / len(faces))
    return np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)


def _example_robot_data_dirs() -> list:
    try:
        from ..models.examples import robots_dir

        share = robots_dir().parent.parent
        return [str(share), str(share / "example-robot-data")]
    except FileNotFoundError:
        return []


# small geometry helpers --------------------------------------------------------------


def _rgb(c) -> int:
    r, g, b = (int(round(255 * float(x))) for x in np.asarray(c)[:3])
    return (r << 16) + (g << 8) + b


def _translation(p) -> np.ndarray:
    M = np.eye(4)
    M[:3, 3] = p
    return M


def _rot_x(a: float) -> np.ndarray:
    M = np.eye(4)
    c, s = math.cos(a), math.sin(a)
    M[1:3, 1:3] = [[c, -s], [s, c]]
    return M


def _y_onto(d: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking +y onto the unit vector d (meshcat's cylinders run along y)."""
    y = np.array([0.0, 1.0, 0.0])
    v = np.cross(y, d)
    c = float(np.dot(y, d))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _segment(a, b) -> np.ndarray:
    """Placement of a y-axis cylinder from a to b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    M = np.eye(4)
    M[:3, :3] = _y_onto((b - a) / np.linalg.norm(b - a))
    M[:3, 3] = (a + b) / 2
    return M


# what a result carries for its replay ---------------------------------------------------


def replay_robot(result, robot=None):
    """The gtc.Robot a result's replay draws: `robot` if given, else the one
    recorded by simulate (Result.replay_info, saved as robot.urdf + replay.json)."""
    if robot is not None:
        return robot
    info = getattr(result, "replay_info", None)
    if not info or "robot" not in info:
        raise ValueError(f"{result.name}: expected a result of gtc.simulate (it records its robot for the replay), "
                         "got one without replay_info; pass robot=")
    from ..models.robot import Robot

    r = info["robot"]
    # a replay needs the kinematics only: the inertial parameters are not checked here
    return Robot.from_urdf(r["urdf"], locked_joints=r.get("locked_joints", ()),
                           locked_positions=r.get("locked_positions") or None, ee_frame=r.get("ee_frame"),
                           physical="ignore")


def push_forces(result, robot, frames_t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> list:
    """For each FramePush of the run: (name, points (T, 3) [m], forces (T, 3) [N]) at the
    times frames_t (T,) and states q, qd (T, nv), with the plant's law (module docstring)."""
    out = []
    for k, p in enumerate((getattr(result, "replay_info", None) or {}).get("pushes", ())):
        frame = robot.frame_id(p["frame"])
        pts, forces = np.zeros((len(frames_t), 3)), np.zeros((len(frames_t), 3))
        for i, (t, qi, qdi) in enumerate(zip(frames_t, q, qd)):
            pos = robot.frame_position(qi, frame)
            pts[i] = pos
            if not (p["t_start"] <= t < p["t_end"]):
                continue
            shape = 1.0
            if p["shape"] == "ramp":
                shape = min(1.0, (t - p["t_start"]) / p["rise"])
            elif p["shape"] == "half_sine":
                shape = math.sin(math.pi * (t - p["t_start"]) / (p["t_end"] - p["t_start"]))
            v = robot.frame_jacobian(qi, frame, "local_world_aligned")[:3] @ qdi
            forces[i] = shape * np.asarray(p["force"]) - p["stiffness"] * (pos - np.asarray(p["anchor"])) - p["damping"] * v
        out.append((f"push{k}", pts, forces))
    return out


def joint_torques(result, robot, frames_t: np.ndarray) -> np.ndarray:
    """(T, nv) joint-torque disturbances (Step, Ramp, Pulse) of the run at the times frames_t [Nm]."""
    from ..simulation import disturbances as dist

    items = []
    for d in (getattr(result, "replay_info", None) or {}).get("joint_torques", ()):
        d = dict(d)
        cls = {"Step": dist.Step, "Ramp": dist.Ramp, "Pulse": dist.Pulse}[d.pop("type")]
        items.append(cls(**d))
    return dist.joint_torque_table(robot, items, np.asarray(frames_t))


# the scene ---------------------------------------------------------------------------------


@dataclass
class _Run:
    result: object
    label: str
    kin: _Kinematics
    robot: object
    idx: np.ndarray  # (T,) tick of each display frame
    t: np.ndarray  # (T,) its time [s]
    world: np.ndarray  # (T, njoints, 4, 4) joint placements
    ghost: Optional[np.ndarray]  # (T, njoints, 4, 4) at q_des, or None
    offset: np.ndarray = None  # (3,) where the run stands
    start: int = 0  # first display frame (sequence layout)


def _display_ticks(t: np.ndarray, fps: float) -> np.ndarray:
    """Tick index of each display frame: the tick nearest to 0, 1/fps, 2/fps, ... up to the last tick."""
    if t.size == 0:
        raise ValueError("result: expected a run with at least one tick, got none")
    times = np.arange(0.0, t[-1] + 0.5 / fps, 1.0 / fps)
    hi = np.clip(np.searchsorted(t, times), 0, t.size - 1)
    lo = np.clip(hi - 1, 0, t.size - 1)
    return np.where(np.abs(t[lo] - times) <= np.abs(t[hi] - times), lo, hi)


def _frame_count(t: np.ndarray, fps: float) -> int:
    """len(_display_ticks(t, fps)), without building it."""
    if t.size == 0:
        raise ValueError("result: expected a run with at least one tick, got none")
    return int(math.ceil((float(t[-1]) + 0.5 / fps) * fps - 1e-9))


def page_size(results: Sequence, fps: float, layout: str = "side_by_side") -> tuple:
    """(display frames, estimated page size [bytes]) of a replay of `results`
    (a list of Result) at `fps`: the animation's keyframes (module docstring)
    plus 1 MB for the viewer; cheap (nothing is drawn)."""
    frames = [_frame_count(np.asarray(r.t), fps) for r in results]
    total = sum(frames) if layout == "sequence" else max(frames)
    keys = 0
    for r, n in zip(results, frames):
        joints = np.shape(r.q)[1] + 1 if np.ndim(r.q) == 2 else 1
        info = getattr(r, "replay_info", None) or {}
        nodes = 2 * joints + 3 * (len(info.get("pushes", ())) + len(info.get("joint_torques", ()))) + 1
        keys += (total if layout == "sequence" else n) * nodes
    return total, 1e6 + _BYTES_PER_KEY * float(keys)


def check_page(duration: float, nv: int, fps: float, name: str = "fps") -> None:
    """The checks of replay_html's fps for a run not made yet (e.g. gtc simulate
    --replay, before the run): fps finite and > 0, and the page of a run of
    `duration` [s] on an arm of `nv` joints within MAX_PAGE_BYTES."""
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
        raise ValueError(f"{name}: expected a finite value > 0 [1/s], got {fps}")
    from types import SimpleNamespace

    check_page_size([SimpleNamespace(t=np.array([0.0, float(duration)]), q=np.zeros((1, nv)))], float(fps),
                     "side_by_side", name)


def check_page_size(items: list, fps: float, layout: str = "side_by_side", name: str = "fps") -> None:
    """Refuse (ValueError naming `name`) a replay of `items` (Results) at `fps`
    whose page_size is above MAX_PAGE_BYTES, with the frames it would need."""
    frames, size = page_size(items, fps, layout)
    if size > MAX_PAGE_BYTES:
        top = fps * (MAX_PAGE_BYTES - 1e6) / (size - 1e6)
        raise ValueError(f"{name}: {fps:g} frames per second need {frames:,} display frames, a page of about {size / 1e6:,.0f} MB; "
                         f"the limit is {MAX_PAGE_BYTES / 1e6:g} MB (gtc.viz.replay.MAX_PAGE_BYTES): give fps <= {top:.3g}")


def _make_run(result, label, robot, fps, max_triangles, package_dirs) -> _Run:
    robot = replay_robot(result, robot)
    kin = _Kinematics(robot, max_triangles=max_triangles, package_dirs=package_dirs)
    idx = _display_ticks(result.t, fps)
    world = np.array([kin.placements(result.q[i]) for i in idx])
    ghost = None
    if result.x is None and np.all(np.isfinite(result.q_des[idx])):
        ghost = np.array([kin.placements(result.q_des[i]) for i in idx])
    return _Run(result, label, kin, robot, idx, result.t[idx], world, ghost)


def _layout(runs: list, layout: str, fps: float):
    """Offsets of the runs (side by side along the longer horizontal extent) and the camera."""
    pts = np.concatenate([r.world[:, :, :3, 3].reshape(-1, 3) for r in runs])
    for r in runs:
        if r.result.x is not None:
            pts = np.concatenate([pts, r.result.x_des[:, :3]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ext = np.maximum(hi - lo, 0.2)
    axis = 0 if ext[0] >= ext[1] else 1  # runs in a row along this axis, camera looking across it
    spacing = ext[axis] + 0.35 * max(ext)
    for i, r in enumerate(runs):
        r.offset = np.zeros(3)
        if layout == "side_by_side":
            r.offset[axis] = (i - (len(runs) - 1) / 2) * spacing
    if layout == "sequence":
        start = 0
        for r in runs:
            r.start = start
            start += len(r.idx)
    lo = lo + min(r.offset[axis] for r in runs) * np.eye(3)[axis]
    hi = hi + max(r.offset[axis] for r in runs) * np.eye(3)[axis]
    center = (lo + hi) / 2
    size = float(np.max(hi - lo))
    # look across the row, from slightly above and to the side
    view = np.array([0.0, 0.0, 0.45])
    view[1 - axis] = 1.0 if axis == 1 else -1.0
    view[axis] = 0.25
    view /= np.linalg.norm(view)
    camera = center + view * (0.45 * size / math.tan(math.radians(75 / 2)) + 0.3)
    return center, camera, axis


def _geometry(mc, part: _Part, ghost: bool, color: Optional[int] = None):
    g = mc.geometry
    if part.kind == "mesh":
        V, F = part.vertices, part.faces
        if ghost:
            V, F = simplify(V, F, max(200, len(F) // 3))
        geom = g.TriangularMeshGeometry(V, F)
    elif part.kind == "cylinder":
        geom = g.Cylinder(part.size[0], part.size[1] * (1.15 if ghost else 1.0))
        geom.radialSegments = 20
    elif part.kind == "sphere":
        geom = g.Sphere(part.size[0] * (1.15 if ghost else 1.0))
    else:
        geom = g.Box(list(part.size))
    c = _GHOST_COLOR if ghost else (part.color if color is None else color)
    # the ghost shows its back faces only: where it coincides with the arm it hides behind it
    material = (g.MeshPhongMaterial(color=c, opacity=0.35, transparent=True, depthWrite=False, side=1) if ghost
                else g.MeshPhongMaterial(color=c))
    return geom, material


def _arrow(mc, color: int, length: float):
    """An arrow along +y of its node, tip at the node origin, `length` long [m]."""
    g = mc.geometry
    head = 0.25 * length
    shaft = g.Cylinder(length - head, 0.05 * length)
    cone = g.Cylinder(head, radiusTop=0.0, radiusBottom=0.12 * length)
    m = g.MeshPhongMaterial(color=color)
    return [(shaft, m, _translation([0, -head - (length - head) / 2, 0])), (cone, m, _translation([0, -head / 2, 0]))]


def _scene(vis, mc, runs: list, layout: str, fps: float, arrow_length: float):
    """Send the geometry, the static transforms and the animation to the viewer."""
    anim = mc.animation.Animation(default_framerate=fps)
    total = sum(len(r.idx) for r in runs) if layout == "sequence" else max(len(r.idx) for r in runs)
    center, camera, _ = _layout(runs, layout, fps)
    # the scene is shifted so that its center is the orbit target
    vis["/Grid"].set_transform(_translation(-center))
    vis.set_transform(_translation(-center))
    cam = camera - center
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(cam[0]), float(cam[2]), float(-cam[1])])
    vis["/Axes"].set_property("visible", False)

    for i, r in enumerate(runs):
        node = vis[f"run{i}"]
        node.set_transform(_translation(r.offset))
        arm_color = None if r.kin.has_meshes else _ARM_COLORS[i % len(_ARM_COLORS)]
        n_frames = len(r.idx)
        frames = [(k, min(k - r.start, n_frames - 1)) for k in range(total)] if layout == "sequence" else \
            [(k, min(k, n_frames - 1)) for k in range(n_frames)]
        # arm and ghost: one node per joint frame, the parts below it at fixed placements
        for which, poses in (("arm", r.world), ("ghost", r.ghost)):
            if poses is None:
                continue
            for p_i, part in enumerate(r.kin.parts):
                geom, material = _geometry(mc, part, which == "ghost", None if part.color != _ARM_COLORS[0] else arm_color)
                leaf = node[which][f"j{part.joint}"][f"part{p_i}"]
                leaf.set_object(geom, material)
                leaf.set_transform(part.placement)
            for j in range(r.world.shape[1]):
                for k, f in frames:
                    with anim.at_frame(node[which][f"j{j}"], k) as a:
                        a.set_transform(poses[max(f, 0)][j])
        # task space: the target path and the moving target
        if r.result.x is not None:
            x_des = r.result.x_des[:, :3]
            line = mc.geometry.Line(mc.geometry.PointsGeometry(x_des[::5].T.astype(np.float32)),
                                    mc.geometry.LineBasicMaterial(color=_TARGET_COLOR, linewidth=2))
            node["target_path"].set_object(line)
            node["target"].set_object(mc.geometry.Sphere(0.015), mc.geometry.MeshPhongMaterial(color=_TARGET_COLOR))
            for k, f in frames:
                with anim.at_frame(node["target"], k) as a:
                    a.set_transform(_translation(x_des[r.idx[max(f, 0)]]))
        # external forces: pushes at frames, joint torques along the joint axes
        q, qd = r.result.q[r.idx], r.result.qd[r.idx]
        arrows = [(name, pts, F, _PUSH_COLOR) for name, pts, F in push_forces(r.result, r.robot, r.t, q, qd)]
        tau = joint_torques(r.result, r.robot, r.t)
        if np.any(tau != 0):
            axes = np.array([r.kin.joint_axes(qi) for qi in q])
            origins = r.world[:, r.kin.joint_ids][:, :, :3, 3]
            for j in np.flatnonzero(np.any(tau != 0, axis=0)):
                arrows.append((f"torque{j}", origins[:, j], axes[:, j] * tau[:, j:j + 1], _TORQUE_COLOR))
        for name, pts, vec, color in arrows:
            mag = np.linalg.norm(vec, axis=1)
            ref = mag.max() if mag.max() > 0 else 1.0
            for p_i, (geom, material, M) in enumerate(_arrow(mc, color, arrow_length)):
                node[name][f"part{p_i}"].set_object(geom, material)
                node[name][f"part{p_i}"].set_transform(M)
            for k, f in frames:
                f = max(f, 0)
                with anim.at_frame(node[name], k) as a:
                    M = np.eye(4)
                    on = mag[f] > 1e-9 * ref
                    M[:3, :3] = _y_onto(vec[f] / mag[f]) if on else np.eye(3)
                    M[:3, 3] = pts[f]
                    a.set_transform(M)
                    a.set_property("scale", "vector3", [1.0, float(max(mag[f] / ref, 1e-3)), 1.0])
                    a.set_property("visible", "boolean", bool(on))
        if layout == "sequence":
            for k in range(total):
                with anim.at_frame(node, k) as a:
                    a.set_property("visible", "boolean", bool(r.start <= k < r.start + n_frames))
    vis.set_animation(anim, play=True, repetitions=math.inf)
    return (total - 1) / fps


# the page ----------------------------------------------------------------------------------

_PAGE_SCRIPT = r"""
<div id="gtc-legend" style="position:absolute;left:8px;top:8px;max-width:46%;padding:6px 10px;
 background:rgba(255,255,255,0.85);font:13px sans-serif;color:#222;border-radius:4px">
 <b>__TITLE__</b><br>__LINES__<br><span id="gtc-time">t = 0.00 s</span>
 <span style="color:#666">(controls: top right; drag to orbit, scroll to zoom)</span></div>
<script>
(function () {
  var expected = __COMMANDS__, handled = 0;
  var original = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (bytes) { original(bytes); handled += 1; };
  var params = new URLSearchParams(window.location.search);
  var startAt = params.has("t") ? parseFloat(params.get("t")) : null;
  var seeked = false;
  window.gtcReplay = {
    duration: __DURATION__,
    fps: __FPS__,
    ready: function () { return handled >= expected && viewer.animator.actions.length > 0 && (startAt === null || seeked); },
    seek: function (t) {
      viewer.animator.pause();
      viewer.animator.seek(t);
      viewer.animator.display_progress(t);
      viewer.render();
      return viewer.animator.time;
    },
    time: function () { return viewer.animator.time; },
    show: function (part, on) {  // "arm", "ghost", "target", "target_path", "push0", ... of every run
      var root = viewer.scene_tree.find(["meshcat"]);
      Object.keys(root.children).forEach(function (run) {
        var node = root.children[run].children[part];
        if (node) { node.object.visible = on; }
      });
      viewer.set_dirty();
    },
    zoom: function (factor) { viewer.camera.zoom = factor; viewer.camera.updateProjectionMatrix(); viewer.set_dirty(); },
    chrome: function (show) {  // the controls and the legend, e.g. off for still frames
      viewer.gui.domElement.style.display = show ? "" : "none";
      document.getElementById("gtc-legend").style.display = show ? "" : "none";
    }
  };
  function tick() {
    if (handled >= expected && viewer.animator.actions.length > 0) {
      if (startAt !== null && !seeked) { window.gtcReplay.seek(startAt); seeked = true; }
      document.getElementById("gtc-time").textContent = "t = " + viewer.animator.time.toFixed(2) + " s";
      if (!tick.opened) { viewer.gui.open(); tick.opened = true;
        var scene = viewer.gui.__folders["Scene"]; if (scene) { scene.close(); } }
    }
    requestAnimationFrame(tick);
  }
  tick();
})();
</script>
"""


def replay_html(results, *, title: Optional[str] = None, labels: Optional[Sequence[str]] = None,
                layout: str = "side_by_side", fps: float = 30.0, robot=None, max_triangles: int = 3000,
                package_dirs: Sequence[str] = ()) -> str:
    """The replay page of one Result or several (see module docstring) as HTML text.

    layout: "side_by_side" (the runs in a row, played together) or "sequence"
        (one after the other at the same place).
    fps: display frames per second of simulated time (the log is sampled at
        the nearest tick); labels: one per result (default: the result names);
    robot: the gtc.Robot to draw (default: the one the result recorded).
    """
    import html as _html

    mc = _meshcat()
    from ..simulation.result import Result

    items = [results] if isinstance(results, Result) else list(results)
    if not items or not all(isinstance(r, Result) for r in items):
        raise ValueError(f"results: expected a gtc Result or a non-empty list of them, got {type(results).__name__}")
    if layout not in LAYOUTS:
        raise ValueError(f"layout: expected one of {', '.join(map(repr, LAYOUTS))}, got {layout!r}")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: expected a finite value > 0 [1/s], got {fps}")
    if not (isinstance(max_triangles, int) and max_triangles >= 12):
        raise ValueError(f"max_triangles: expected an integer >= 12, got {max_triangles!r}")
    labels = [r.name for r in items] if labels is None else [str(x) for x in labels]
    if len(labels) != len(items):
        raise ValueError(f"labels: expected {len(items)} labels (one per result), got {len(labels)}")
    check_page_size(items, float(fps), layout)  # before anything is drawn
    runs = [_make_run(r, l, robot, fps, max_triangles, package_dirs) for r, l in zip(items, labels)]
    reach = max(float(np.max(np.linalg.norm(r.world[:, :, :3, 3] - r.world[:1, :1, :3, 3], axis=-1))) for r in runs)
    with _visualizer(mc) as vis:
        duration = _scene(vis, mc, runs, layout, fps, arrow_length=max(0.3 * reach, 0.1))
        page = vis.static_html()
    # legend and the page's small API before </body>
    order = {"side_by_side": ["left to right: "] if len(runs) > 1 else [""], "sequence": ["one after the other: "]}[layout]
    run_lines = []
    for i, r in enumerate(runs):
        color = f"#{_ARM_COLORS[i % len(_ARM_COLORS)]:06x}"
        status = "" if r.result.success else f" <span style='color:#b00'>(stopped: {_html.escape(r.result.message)})</span>"
        swatch = "" if r.kin.has_meshes else f"<span style='color:{color}'>&#9632;</span> "
        run_lines.append(f"{swatch}{_html.escape(r.label)}{status}")
    notes = [order[0] + ", ".join(run_lines)]
    if any(r.ghost is not None for r in runs):
        notes.append("<span style='color:#3aa0d8'>transparent</span>: the desired pose q_des")
    if any(r.result.x is not None for r in runs):
        notes.append("<span style='color:#20b050'>green</span>: the task-space target path")
    if any((getattr(r.result, "replay_info", None) or {}).get("pushes") for r in runs):
        notes.append("<span style='color:#e03030'>red arrow</span>: push force at its frame (length ~ |F|)")
    if any((getattr(r.result, "replay_info", None) or {}).get("joint_torques") for r in runs):
        notes.append("<span style='color:#a040c0'>purple arrow</span>: external joint torque (axis, right-hand rule)")
    script = (_PAGE_SCRIPT.replace("__TITLE__", _html.escape(title or ", ".join(labels)))
              .replace("__LINES__", "<br>".join(notes))
              .replace("__COMMANDS__", str(page.count('fetch("data:')))
              .replace("__DURATION__", repr(float(duration)))
              .replace("__FPS__", repr(float(fps))))
    page = page.replace("<title>MeshCat</title>", f"<title>{_html.escape(title or 'gtc replay')}</title>", 1)
    page = page.replace("</body>", script + "</body>", 1)
    # gtc's marker near the top: gtc replaces this page later, and no file without it
    marker = f"<!-- {_results_dir.file_marker('replay')} -->"
    doctype = re.search(r"<!DOCTYPE html>", page[:1000], re.I)
    return page[:doctype.end()] + "\n" + marker + page[doctype.end():] if doctype else marker + "\n" + page


def write_replay(results, path, *, title: Optional[str] = None, layout: str = "side_by_side", name: str = "path",
                 **options) -> Path:
    """Write replay_html(results, ...) to `path` (see replay_html for the options);
    returns the path. A path gtc must not write (a file gtc did not write, a
    folder, an unwritable place: gtc._results_dir.write_file) is refused with
    ResultsDirError naming `name`, before the page is built."""
    _results_dir.check_file_writable(path, "replay", name)
    page = replay_html(results, title=title, layout=layout, **options)
    return _results_dir.write_file(path, page, "replay", name)


@contextlib.contextmanager
def _visualizer(mc):
    """meshcat's Visualizer with its own server on 127.0.0.1, ended on exit."""
    with contextlib.redirect_stdout(io.StringIO()):  # it prints its URL
        vis = mc.Visualizer()
    try:
        yield vis
    finally:
        proc = getattr(vis.window, "server_proc", None)
        vis.window.zmq_socket.close(linger=0)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()


# still frames ----------------------------------------------------------------------------


def still_frames(page: Path, times: Sequence[float], *, width: int = 640, height: int = 480, zoom: float = 1.0) -> list:
    """Screenshots (RGB arrays (H, W, 3) uint8) of a replay page at the given times [s], in
    headless Chromium (gtc.viz.browser; BrowserUnavailable without it)."""
    from .browser import Browser

    import matplotlib.image as mpimg

    frames = []
    with Browser(width, height) as b:
        b.open(Path(page).resolve().as_uri())
        b.wait_for("window.gtcReplay && gtcReplay.ready()")
        b.evaluate("gtcReplay.chrome(false)")
        b.evaluate(f"gtcReplay.zoom({float(zoom)!r})")
        fps = b.evaluate("gtcReplay.fps")
        for t in times:
            # on a display frame (just after it), so that on/off tracks show that frame's state
            t = math.floor(float(t) * fps + 1e-6) / fps + 1e-4
            b.evaluate(f"gtcReplay.seek({t!r})")
            b.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
            img = mpimg.imread(io.BytesIO(b.screenshot()), format="png")
            frames.append((np.asarray(img)[..., :3] * 255).round().astype(np.uint8))
    return frames


def write_strip(page: Path, path: Path, times: Sequence[float], *, title: str = "", width: int = 560, height: int = 400,
                zoom: float = 1.35) -> Path:
    """A PNG strip of still frames of a replay page at `times` [s] (each on the display frame
    at or before it), labelled with the time; `zoom` magnifies the page's default view."""
    frames = still_frames(page, times, width=width, height=height, zoom=zoom)
    times = [float(t) for t in times]
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, len(frames), figsize=(2.6 * len(frames), 2.6 * height / width + 0.5), squeeze=False)
    for a, img, t in zip(ax[0], frames, times):
        a.imshow(img)
        a.set_title(f"t = {t:.2f} s", fontsize=9)
        a.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)


# gtc reproduce ------------------------------------------------------------------------------


def report_replays(out: Path, e3=None, ts=None, setup=None) -> tuple:
    """The replays of `gtc reproduce` in `out`: Exp. 3's push (SLC and K = 100 H side by
    side: replay_exp3.html, plus a strip of still frames exp3_push_strip.png when a
    browser renders it) and the task-space circle (replay_task.html). Returns
    (section title, images, HTML with the links and notes) for the report."""
    import html as _html

    out = Path(out)
    links, images, notes = [], [], []
    try:
        _meshcat()
    except ImportError as e:
        return "3D replays", [], f"<p><i>Replays skipped: {_html.escape(str(e))}.</i></p>"
    if e3 is not None:
        # SLC against the stiffest parameterization
        pick = [list(e3.k_values).index(0.0), int(max(range(len(e3.k_values)), key=lambda i: e3.k_values[i]))]
        runs = [e3.results[i] for i in pick]
        stiff = f"K = {e3.k_values[pick[1]]:g} H"
        labels = ["SLC (K = 0)", stiff]
        write_replay(runs, out / "replay_exp3.html", title=f"Exp. 3: a push at the flange, SLC vs {stiff}", labels=labels)
        links.append(("replay_exp3.html", f"Exp. 3: the push, SLC (left) and {stiff} (right)"))
        if setup is not None:
            p = setup.exp3_push
            times = [max(p.t_start - 0.2, 0.0), p.t_start + p.rise, 0.5 * (p.t_start + p.t_end), p.t_end - 0.01,
                     p.t_end + 0.3, setup.exp3_duration - 0.05]
            try:
                write_strip(out / "replay_exp3.html", out / "exp3_push_strip.png", times,
                            title=f"Exp. 3 (still frames of the replay): SLC left, {stiff} right; push on from "
                                  f"{p.t_start:g} s to {p.t_end:g} s")
                images.append("exp3_push_strip.png")
            except Exception as e:  # no browser: the report says so and builds
                from .browser import BrowserUnavailable

                if not isinstance(e, (BrowserUnavailable, TimeoutError)):
                    raise
                notes.append(f"Still frames of the push skipped: {e}.")
    if ts is not None:
        labels = [f"K_x = {k:g} N/m" for k in ts.stiffness]
        write_replay(list(ts.results), out / "replay_task.html", title="Task space: the flange on a circle", labels=labels)
        links.append(("replay_task.html", "Task space: the flange on a circle (" + ", ".join(labels) + ")"))
    body = "<p>3D replays (self-contained pages: open them in a browser, no network needed):</p><ul>" + "".join(
        f"<li><a href='{href}'>{_html.escape(text)}</a> ({(out / href).stat().st_size / 1e6:.1f} MB)</li>" for href, text in links
    ) + "</ul>" + "".join(f"<p><i>{_html.escape(n)}</i></p>" for n in notes)
    return "3D replays", images, body
