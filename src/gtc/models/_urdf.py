"""Edits of a robot's URDF text that build the models of gtc: link masses and inertias
scaled, a load fixed to a link (gtc.Payload on a simulated plant, the Franka Hand on
the FR3). Here, below gtc.models.robot and gtc.simulation, so that both use it."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np


def perturbed_urdf(xml: str, mass_scale: float, inertia_scale: float, payload, robot) -> str:
    """The URDF with scaled link masses and inertias and a payload link added (payload: a
    gtc.Payload, or anything with its mass, com, inertia and link; None: no payload; robot:
    the gtc.Robot whose end-effector frame is the default link)."""
    root = ET.fromstring(xml)
    for inertial in root.iter("inertial"):
        mass = inertial.find("mass")
        if mass is not None:
            mass.set("value", repr(float(mass.get("value")) * mass_scale))
        inertia = inertial.find("inertia")
        if inertia is not None:
            for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
                if inertia.get(key) is not None:
                    inertia.set(key, repr(float(inertia.get(key)) * inertia_scale))
    if payload is not None:
        m = float(payload.mass)
        if not (np.isfinite(m) and m > 0):
            raise ValueError(f"payload.mass: expected a finite value > 0 [kg], got {payload.mass}")
        link = payload.link or _link_of_frame(root, robot.ee_frame)
        if root.find(f"link[@name='{link}']") is None:
            raise ValueError(f"payload.link: no link named {link!r} in the URDF")
        com = [float(x) for x in payload.com]
        I = [0.4 * m * 0.05**2] * 3 if payload.inertia is None else [float(x) for x in payload.inertia]
        if len(com) != 3 or len(I) != 3 or not all(np.isfinite(com + I)) or min(I) <= 0:
            raise ValueError(f"payload: expected com (3,) [m] and inertia (3,) > 0 [kg m^2], got {payload.com}, {payload.inertia}")
        body = ET.SubElement(root, "link", name="gtc_payload")
        inertial = ET.SubElement(body, "inertial")
        ET.SubElement(inertial, "origin", xyz=" ".join(map(repr, com)), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(m))
        ET.SubElement(inertial, "inertia", ixx=repr(I[0]), iyy=repr(I[1]), izz=repr(I[2]), ixy="0", ixz="0", iyz="0")
        joint = ET.SubElement(root, "joint", name="gtc_payload_joint", type="fixed")
        ET.SubElement(joint, "parent", link=link)
        ET.SubElement(joint, "child", link="gtc_payload")
    return ET.tostring(root, encoding="unicode")


def _link_of_frame(root, frame: str) -> str:
    """A frame of a link is the link itself in Pinocchio's URDF import."""
    if root.find(f"link[@name='{frame}']") is not None:
        return frame
    raise ValueError(f"payload.link: the end-effector frame {frame!r} is not a link; name the link")
