"""Pepper's left arm (5 DOF), taken from the ``pepper.urdf`` that qibullet ships.

qibullet's meshes are downloaded separately and its installer does not run here, so
only the left arm's kinematics are read (joint origins, axes, limits) and the links are
drawn with primitives. The arm's base is Pepper's ``torso`` frame; the tool frame is
``l_hand`` at the origin of qibullet's LHand joint (+0.025 m along x of ``l_wrist``),
where the thesis attaches the spoon.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib.util import find_spec
from pathlib import Path

from forkful.errors import RobotModelError
from forkful.robots.models.urdf_builder import ChainSpec, FrameSpec, JointSpec

ARM_JOINTS = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw")


def qibullet_pepper_urdf() -> Path:
    """Path of the ``pepper.urdf`` bundled with qibullet."""
    spec = find_spec("qibullet")  # located, not imported: importing qibullet starts pybullet
    if spec is None or not spec.submodule_search_locations:  # pragma: no cover
        raise RobotModelError("qibullet is not installed; it provides pepper.urdf")
    path = Path(next(iter(spec.submodule_search_locations))) / "robot_data" / "pepper.urdf"
    if not path.is_file():  # pragma: no cover
        raise RobotModelError(f"qibullet installed without pepper.urdf at {path}")
    return path


def _floats(text: str | None) -> tuple[float, float, float]:
    a, b, c = (float(v) for v in (text or "0 0 0").split())
    return a, b, c


def pepper_left_arm_spec(path: Path | None = None) -> ChainSpec:
    """The left-arm chain read from qibullet's URDF (or ``path``)."""
    root = ET.parse(path or qibullet_pepper_urdf()).getroot()
    by_name = {j.get("name"): j for j in root.findall("joint")}
    joints = []
    for name in ARM_JOINTS:
        j = by_name[name]
        origin, limit = j.find("origin"), j.find("limit")
        joints.append(JointSpec(
            name=name,
            parent=j.find("parent").get("link"),
            child=j.find("child").get("link"),
            xyz=_floats(origin.get("xyz")),
            rpy=_floats(origin.get("rpy")),
            lower=float(limit.get("lower")),
            upper=float(limit.get("upper")),
            velocity=float(limit.get("velocity")),
            effort=float(limit.get("effort")),
            axis=_floats(j.find("axis").get("xyz")),
        ))
    hand = by_name["LHand"].find("origin")
    return ChainSpec(
        name="pepper_left_arm",
        base_link=joints[0].parent,
        joints=tuple(joints),
        tool=FrameSpec("l_hand", joints[-1].child, _floats(hand.get("xyz"))),
        link_radius=0.03,
        tool_radius=0.02,
        link_mass=0.3,
        comment="Pepper left arm: kinematics from qibullet's pepper.urdf, primitive links.",
    )
