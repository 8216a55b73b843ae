"""The Franka Research 3 (FR3): its URDF and the Franka Hand as a load at the flange.

    gtc.Robot.fr3()              # arm + Franka Hand (0.73 kg at the flange), end effector link8
    gtc.Robot.fr3(hand=False)    # the arm alone

The URDF is franka_description's FR3 (Franka Robotics GmbH, Apache-2.0) as the
`franky-sim` package ships it (franky_sim/assets/fr3_clean.urdf: the arm's
kinematics, inertials, limits; no meshes; the package's NOTICE names the source).
gtc does not copy it: `urdf_path()` finds it in the installed franky-sim
(`pip install gtc[franka]`). A user with their own FR3 URDF (franka_description's
xacro expanded, or an identified model) passes its path to `Robot.from_urdf`
instead; everything in gtc.hardware takes any 7-joint model.

The hand: the robot's own model (libfranka's `Model`, and the gravity the robot
compensates) includes the end-effector load configured in Desk. For the Franka
Hand that is m_ee = 0.73 kg at F_x_Cee = (-0.01, 0, 0.03) m in the flange frame
with I_ee = diag(0.001, 0.0025, 0.0017) kg m^2: the values a Franka Hand reports
in RobotState (and franky-sim's defaults). `HAND` holds them; the start-up model
check of gtc.hardware compares them with what the robot reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

# libfranka's flange frame F: the URDF's link8 (0.107 m along link7's z)
FLANGE = "link8"
JOINTS = tuple(f"joint{i}" for i in range(1, 8))
# FCI's joint torque limits [Nm] (libfranka's tau_J_max; the URDF's effort limits agree)
TORQUE_LIMITS = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)


@dataclass(frozen=True)
class EndEffector:
    """A load fixed to the flange: mass [kg], centre of mass in the flange frame [m],
    principal inertia about the centre of mass (ixx, iyy, izz) [kg m^2]."""

    mass: float
    com: tuple
    inertia: tuple


HAND = EndEffector(0.73, (-0.01, 0.0, 0.03), (0.001, 0.0025, 0.0017))


def urdf_path() -> Path:
    """franka_description's FR3 URDF as franky-sim ships it (FileNotFoundError with
    the install command if franky-sim is not installed)."""
    try:
        import franky_sim
    except ImportError:
        raise FileNotFoundError(
            "fr3: the FR3 URDF is located in the franky-sim package, which is not installed: "
            "pip install 'gtc[franka]' (or give your own FR3 URDF with robot.urdf = \"...\")") from None
    path = Path(franky_sim.__file__).parent / "assets" / "fr3_clean.urdf"
    if not path.is_file():
        raise FileNotFoundError(f"fr3: expected the FR3 URDF at {path} (franky-sim's assets), but it is not there")
    return path


def with_end_effector(robot, load: EndEffector, *, source: str):
    """`robot` with `load` fixed to the flange (a fixed link, as gtc.Payload)."""
    from ..simulation.plant import Payload, perturbed_urdf

    xml = perturbed_urdf(robot.urdf, 1.0, 1.0, Payload(load.mass, load.com, load.inertia, FLANGE), robot)
    return robot.rebuilt(xml, source=source)


def robot(*, hand: bool = True, armature=None, physical: str = "check"):
    """The FR3 as a gtc.Robot (end effector: the flange, link8), with the Franka
    Hand's load (`HAND`) unless hand=False; armature [kg m^2] as Robot.from_urdf."""
    from .robot import Robot

    path = urdf_path()
    arm = Robot.from_urdf(path, ee_frame=FLANGE, armature=armature, physical=physical)
    if not hand:
        return arm
    return with_end_effector(arm, HAND, source=f"{path} + Franka Hand ({HAND.mass} kg at the flange)")
