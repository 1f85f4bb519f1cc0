"""Write a serial-chain URDF from a joint table, with primitive collision geometry.

No installable package ships the Niryo One, the Kinova MICO (m1n6s200) or a
mesh-free Pepper arm, so Forkful writes their URDFs from the kinematic tables in
``shared/reference/robots.md`` (and qibullet's ``pepper.urdf``). Each link gets a
cylinder from its own origin to the origin of the next joint, sized by the chain's
link radius, so PyBullet can collide the arm and viser can draw it. The generated
files are committed under ``forkful/robots/models/urdf/``; ``python -m forkful.robots.models.build``
writes them again, and a test checks the committed copies are current.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint: origin [m, rad rpy] in the parent link, limits [rad], [rad/s], [N m]."""

    name: str
    parent: str
    child: str
    xyz: Vec3
    rpy: Vec3
    lower: float
    upper: float
    velocity: float
    effort: float = 10.0
    axis: Vec3 = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class FrameSpec:
    """A fixed frame (tool tip, spoon) attached to ``parent`` at xyz [m] / rpy [rad].

    With ``shaft_from`` (a point of the parent frame [m], where the utensil leaves its
    clamp) the frame's link carries the utensil itself: a cylinder of ``radius`` [m]
    from there to the frame's origin (the tip)."""

    name: str
    parent: str
    xyz: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)
    shaft_from: Vec3 | None = None
    radius: float = 0.008


@dataclass(frozen=True)
class Box:
    """A link's collision box: its axis-aligned extents [m] in the link frame."""

    lower: Vec3
    upper: Vec3


@dataclass(frozen=True)
class ChainSpec:
    """A whole serial arm: base link, joints in order, the tool frame and link sizes [m], [kg]."""

    name: str
    base_link: str
    joints: tuple[JointSpec, ...]
    tool: FrameSpec
    link_radius: float = 0.03
    tool_radius: float = 0.01
    link_mass: float = 0.5
    comment: str = ""
    #: Links drawn and collided as boxes (the real link's extents) instead of cylinders.
    boxes: tuple[tuple[str, Box], ...] = ()


def _fmt(values: tuple[float, ...] | np.ndarray) -> str:
    return " ".join(f"{float(v) + 0.0:.10g}" for v in values)  # + 0.0 turns -0 into 0


def matrix_to_rpy(R: np.ndarray) -> Vec3:
    """URDF roll-pitch-yaw [rad] (R = Rz(yaw) Ry(pitch) Rx(roll)), with roll = 0 at gimbal lock."""
    pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))
    if abs(math.cos(pitch)) < 1e-9:
        return 0.0, pitch, math.atan2(-float(R[0, 1]), float(R[1, 1]))
    return (math.atan2(float(R[2, 1]), float(R[2, 2])), pitch,
            math.atan2(float(R[1, 0]), float(R[0, 0])))


def _segment_origin(v: np.ndarray) -> tuple[Vec3, Vec3, float]:
    """Origin (xyz, rpy) of a z-aligned cylinder spanning 0 -> v, and its length [m]."""
    length = float(np.linalg.norm(v))
    z = np.array([0.0, 0.0, 1.0])
    u = v / length
    axis = np.cross(z, u)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        rot = Rotation.identity() if u[2] > 0 else Rotation.from_rotvec([math.pi, 0.0, 0.0])
    else:
        rot = Rotation.from_rotvec(axis / s * math.atan2(s, float(np.dot(z, u))))
    rpy = matrix_to_rpy(rot.as_matrix())
    mid = v / 2.0
    return (mid[0], mid[1], mid[2]), (rpy[0], rpy[1], rpy[2]), length


def _add_link(root: ET.Element, name: str, segment: np.ndarray | None, radius: float,
              mass: float, box: Box | None = None, start: np.ndarray | None = None) -> None:
    """A link whose geometry is ``box``, or spans ``start`` (default its origin) ->
    ``start + segment`` (a sphere when short); with neither, a bare frame."""
    link = ET.SubElement(root, "link", name=name)
    length = 0.0 if segment is None else float(np.linalg.norm(segment))
    if segment is None and box is None:  # a bare frame: a token mass for PyBullet
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "mass", value="0.01")
        ET.SubElement(inertial, "inertia", ixx="1e-06", ixy="0", ixz="0", iyy="1e-06",
                      iyz="0", izz="1e-06")
        return
    offset = np.zeros(3) if start is None else np.asarray(start, float)
    if box is not None:
        lo, hi = np.asarray(box.lower, float), np.asarray(box.upper, float)
        size = hi - lo
        xyz, rpy = tuple((lo + hi) / 2), (0.0, 0.0, 0.0)
        shape = ("box", {"size": _fmt(size)})
        i_xx = mass * (size[1] ** 2 + size[2] ** 2) / 12.0
        i_zz = mass * (size[0] ** 2 + size[1] ** 2) / 12.0
    elif length < 2 * radius:
        xyz, rpy = tuple(offset), (0.0, 0.0, 0.0)
        shape = ("sphere", {"radius": f"{radius:.10g}"})
        i_xx = i_zz = 0.4 * mass * radius**2
    else:
        mid, rpy, _ = _segment_origin(segment)
        xyz = tuple(np.asarray(mid) + offset)
        shape = ("cylinder", {"radius": f"{radius:.10g}", "length": f"{length:.10g}"})
        i_xx = mass * (3 * radius**2 + length**2) / 12.0
        i_zz = 0.5 * mass * radius**2
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
    ET.SubElement(inertial, "mass", value=f"{mass:.10g}")
    ET.SubElement(inertial, "inertia", ixx=f"{i_xx:.10g}", ixy="0", ixz="0",
                  iyy=f"{i_xx:.10g}", iyz="0", izz=f"{i_zz:.10g}")
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag)
        ET.SubElement(element, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
        geometry = ET.SubElement(element, "geometry")
        ET.SubElement(geometry, shape[0], **shape[1])
        if tag == "visual":
            material = ET.SubElement(element, "material", name="forkful_grey")
            ET.SubElement(material, "color", rgba="0.75 0.77 0.8 1")


def build_urdf(spec: ChainSpec) -> str:
    """The URDF text of ``spec``: links with primitive geometry, revolute joints, a fixed tool."""
    root = ET.Element("robot", name=spec.name)
    if spec.comment:
        root.append(ET.Comment(f" {spec.comment} "))
    children = {j.parent: j for j in spec.joints}
    boxes = dict(spec.boxes)
    links = [spec.base_link] + [j.child for j in spec.joints]
    for link in links:
        nxt = children.get(link)
        if link in boxes:
            _add_link(root, link, None, spec.link_radius, spec.link_mass, box=boxes[link])
        elif nxt is not None:
            _add_link(root, link, np.asarray(nxt.xyz, float), spec.link_radius, spec.link_mass)
        elif link == spec.tool.parent and spec.tool.shaft_from is None:
            _add_link(root, link, np.asarray(spec.tool.xyz, float), spec.tool_radius,
                      spec.link_mass / 5)
        else:
            _add_link(root, link, None, spec.link_radius, spec.link_mass)
    for j in spec.joints:
        joint = ET.SubElement(root, "joint", name=j.name, type="revolute")
        ET.SubElement(joint, "parent", link=j.parent)
        ET.SubElement(joint, "child", link=j.child)
        ET.SubElement(joint, "origin", xyz=_fmt(j.xyz), rpy=_fmt(j.rpy))
        ET.SubElement(joint, "axis", xyz=_fmt(j.axis))
        ET.SubElement(joint, "limit", lower=f"{j.lower:.10g}", upper=f"{j.upper:.10g}",
                      velocity=f"{j.velocity:.10g}", effort=f"{j.effort:.10g}")
    tool = spec.tool
    if tool.shaft_from is None:
        _add_link(root, tool.name, None, spec.link_radius, spec.link_mass)
    else:  # the utensil, from its clamp to its tip (tool frame = the parent's axes)
        if any(tool.rpy):
            raise ValueError(f"{tool.name}: a utensil shaft needs rpy 0 (the hand's axes)")
        start = np.asarray(tool.shaft_from, float) - np.asarray(tool.xyz, float)
        _add_link(root, tool.name, -start, tool.radius, spec.link_mass / 10, start=start)
    fixed = ET.SubElement(root, "joint", name=f"{tool.name}_fixed", type="fixed")
    ET.SubElement(fixed, "parent", link=tool.parent)
    ET.SubElement(fixed, "child", link=tool.name)
    ET.SubElement(fixed, "origin", xyz=_fmt(tool.xyz), rpy=_fmt(tool.rpy))
    ET.indent(root)
    return ('<?xml version="1.0"?>\n'
            '<!-- Generated by forkful/robots/models/build.py: do not edit. -->\n') + (
        ET.tostring(root, encoding="unicode") + "\n"
    )
