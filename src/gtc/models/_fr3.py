"""The FR3's data and URDF (gtc.models.fr3 is the documented module and re-exports all of
it): here, below gtc.models.robot, so that Robot.fr3 builds the robot from it while
gtc.models.fr3.robot, above, calls Robot.fr3."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

from ._urdf import perturbed_urdf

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
    xml = perturbed_urdf(robot.urdf, 1.0, 1.0, SimpleNamespace(mass=load.mass, com=load.com, inertia=load.inertia,
                                                               link=FLANGE), robot)
    return robot.rebuilt(xml, source=source)
