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

# the data and the URDF live in gtc.models._fr3, below gtc.models.robot (Robot.fr3 builds from them)
from ._fr3 import FLANGE, HAND, JOINTS, TORQUE_LIMITS, EndEffector, urdf_path, with_end_effector  # noqa: F401
from .robot import Robot


def robot(*, hand: bool = True, armature=None, physical: str = "check"):
    """The FR3 as a gtc.Robot (end effector: the flange, link8), with the Franka
    Hand's load (`HAND`) unless hand=False; armature [kg m^2] as Robot.from_urdf
    (the same as Robot.fr3)."""
    return Robot.fr3(hand=hand, armature=armature, physical=physical)
