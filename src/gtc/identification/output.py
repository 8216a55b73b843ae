"""The identified model on disk: a URDF (the inertials rewritten) and its side file.

URDF has no fields for armature or friction, so they go in a side file next to the URDF,
`<stem>.gtc.json` (identified.urdf -> identified.gtc.json), read by gtc.Robot.from_urdf
when it is present:

    {"format": "gtc-identified-1",
     "joint_names": [...],                    # the order of the lists below
     "armature": [...],                       # [kg m^2], reflected rotor inertia per joint
     "viscous": [...],                        # [Nm s/rad]
     "coulomb": [...],                        # [Nm], the level of fc tanh(qd / coulomb_velocity)
     "coulomb_velocity": 0.01,                # [rad/s]
     "locked_joints": [...], "locked_positions": [...], "ee_frame": "...",   # the build of the prior
     "source": "..."}                          # what it was identified from

from_urdf uses armature (unless given one) and the build entries (unless given any);
friction is for gtc.Friction (side_file_friction) and the adaptive law's start.
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Optional

import numpy as np

from .. import _core

FORMAT = "gtc-identified-1"


def side_file(urdf_path) -> Path:
    """The side file of a URDF path: identified.urdf -> identified.gtc.json."""
    p = Path(os.fspath(urdf_path))
    return p.with_name(p.stem + ".gtc.json")


def read_side_file(urdf_path) -> Optional[dict]:
    """The side file's contents next to urdf_path, checked; None when there is none."""
    path = side_file(urdf_path)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"urdf: the side file '{path}' is not readable JSON: {e}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise ValueError(f"urdf: the side file '{path}' is not a gtc identified model (expected format {FORMAT!r}, got {got!r})")
    n = len(data.get("joint_names", ()))
    for key in ("armature", "viscous", "coulomb"):
        v = data.get(key)
        if not (isinstance(v, list) and len(v) == n and all(isinstance(x, (int, float)) and np.isfinite(x) and x >= 0 for x in v)):
            raise ValueError(f"urdf: the side file '{path}': {key!r} expected {n} finite values >= 0 (one per joint), got {v!r}")
    return data


def side_file_defaults(urdf_path, armature, locked_joints, locked_positions, ee_frame):
    """from_urdf's build arguments with the side file's where the caller gave none:
    (armature, locked_joints, locked_positions, ee_frame); unchanged without a side file."""
    data = read_side_file(urdf_path)
    if data is None:
        return armature, locked_joints, locked_positions, ee_frame
    if armature is None:
        armature = list(data["armature"])
    if not locked_joints and data.get("locked_joints"):
        locked_joints = [str(j) for j in data["locked_joints"]]
        locked_positions = [float(v) for v in data.get("locked_positions") or ()]
    if ee_frame is None and data.get("ee_frame"):
        ee_frame = str(data["ee_frame"])
    return armature, locked_joints, locked_positions, ee_frame


URDF_KIND, SIDE_KIND = "identified-urdf", "identified-model"


def check_writable(path, name: str = "-o") -> tuple:
    """Refuse, before any work, an identified URDF's target or its side file that
    gtc must not write (gtc._results_dir's single-file rules: a new file, or gtc's own
    file of the same kind); returns both paths."""
    from .._results_dir import check_file_writable

    path = Path(os.fspath(path))
    if path.suffix != ".urdf":
        raise ValueError(f"{name}: expected a file name ending in .urdf, got {str(path)!r}")
    return check_file_writable(path, URDF_KIND, name), check_file_writable(side_file(path), SIDE_KIND, f"{name} (side file)")


def identified_urdf(robot, theta) -> str:
    """The robot's URDF with each body's inertial replaced by theta's (10 per body, in
    the body frame = the frame of its joint's child link): the whole body (fixed links
    merged) on that link, the merged links' inertials removed."""
    theta = np.asarray(theta, dtype=np.float64)
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.fromstring(robot.urdf, parser=parser)
    links = {l.get("name"): l for l in root.iter("link")}
    for b, names in enumerate(_core.body_links(robot._core)):
        p = theta[10 * b: 10 * b + 10]
        m, h = p[0], p[1:4]
        c = h / m
        xx, xy, yy, xz, yz, zz = p[4:10]
        I_o = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        I_c = I_o - m * (c @ c * np.eye(3) - np.outer(c, c))
        for k, name in enumerate(names):
            link = links.get(name)
            if link is None:
                continue
            for old in link.findall("inertial"):
                link.remove(old)
            if k == 0:
                inertial = ET.Element("inertial")
                ET.SubElement(inertial, "origin", xyz=" ".join(f"{x:.17g}" for x in c), rpy="0 0 0")
                ET.SubElement(inertial, "mass", value=f"{m:.17g}")
                ET.SubElement(inertial, "inertia", ixx=f"{I_c[0, 0]:.17g}", ixy=f"{I_c[0, 1]:.17g}",
                              ixz=f"{I_c[0, 2]:.17g}", iyy=f"{I_c[1, 1]:.17g}", iyz=f"{I_c[1, 2]:.17g}",
                              izz=f"{I_c[2, 2]:.17g}")
                link.insert(0, inertial)
    return ET.tostring(root, encoding="unicode")


def write_identified(path, robot, theta, *, nv: int, armature, viscous, coulomb, coulomb_velocity: float,
                     source: str) -> tuple:
    """identified URDF at `path` and its side file; returns (urdf path, side file path)."""
    path = Path(os.fspath(path))
    xml = identified_urdf(robot, theta)
    args = robot._build_args
    side = {
        "format": FORMAT,
        "joint_names": list(robot.joint_names),
        "armature": [float(x) for x in armature],
        "viscous": [float(x) for x in viscous],
        "coulomb": [float(x) for x in coulomb],
        "coulomb_velocity": float(coulomb_velocity),
        "locked_joints": list(args.get("locked_joints", ())),
        "locked_positions": list(args.get("locked_positions", ()) or ()),
        "ee_frame": args.get("ee_frame") or robot.ee_frame,
        "units": {"armature": "kg m^2", "viscous": "Nm s/rad", "coulomb": "Nm", "coulomb_velocity": "rad/s"},
        "source": source,
    }
    from .._results_dir import file_marker, write_file

    # each file carries gtc's marker (a comment before the URDF's root, the side file's
    # first key), so that gtc replaces only its own identified models
    check_writable(path, "path")
    write_file(path, f"<!-- {file_marker(URDF_KIND)} -->\n" + xml, URDF_KIND, "path")
    write_file(side_file(path), json.dumps({"gtc_file": file_marker(SIDE_KIND), **side}, indent=2) + "\n", SIDE_KIND,
               "path (side file)")
    return path, side_file(path)
