"""Niryo One joint tables: the v2 description and the thesis's custom v1 arm with its spoon.

Numbers from ``shared/reference/robots.md`` (the public niryo_one_description, and the
thesis appendix for v1). Angles [rad], lengths [m], velocities [rad/s].
"""

from __future__ import annotations

from math import pi

from forkful.robots.models.urdf_builder import ChainSpec, FrameSpec, JointSpec

_LINKS = ("base_link", "shoulder_link", "arm_link", "elbow_link", "forearm_link", "wrist_link",
          "hand_link")
_RPY = ((0, 0, 0), (pi / 2, -pi / 2, 0), (0, 0, -pi / 2), (0, pi / 2, 0), (0, -pi / 2, 0),
        (0, pi / 2, 0))

#: Vendor motion-planning acceleration limits [rad/s^2], joints 1..6.
ACCELERATION_LIMITS = (1.5, 1.5, 1.4, 1.3, 1.8, 2.6)


def _joints(xyz: tuple, limits: tuple) -> tuple[JointSpec, ...]:
    return tuple(
        JointSpec(f"joint_{i + 1}", _LINKS[i], _LINKS[i + 1], xyz[i], _RPY[i], lo, hi, 1.0)
        for i, (lo, hi) in enumerate(limits)
    )


V2 = ChainSpec(
    name="niryo_one_v2",
    base_link="base_link",
    joints=_joints(
        ((0, 0, 0.103), (0, 0, 0.080), (0.210, 0, 0), (0.0415, 0.030, 0), (0, 0, 0.180),
         (0.0164, -0.0055, 0)),
        ((-3.05433, 3.05433), (-1.57080, 0.640187), (-1.397485, pi / 2), (-3.05433, 3.05433),
         (-1.74533, 1.91986), (-2.57436, 2.57436)),
    ),
    tool=FrameSpec("tool_link", "hand_link", (0, 0, 0.0073), (-pi / 2, -pi / 2, 0)),
    link_radius=0.025,
    link_mass=0.3,
    comment="Niryo One, v2 description, written from its public joint table.",
)

V1 = ChainSpec(
    name="niryo_one",
    base_link="base_link",
    joints=_joints(
        ((0, 0, 0.103), (0, 0, 0.080), (0.21004, 0, 0), (0.037, 0.032, 0), (0, 0, 0.180),
         (0.018, 0, 0)),
        ((-3.05433, 3.05433), (-1.57080, 0.628319), (-1.401, 0.994838), (-2.61799, 2.61799),
         (-2.26893, 2.26893), (-2.57, 2.57)),
    ),
    tool=FrameSpec("spoon_link", "hand_link", (0.125, 0, 0.031)),
    link_radius=0.025,
    tool_radius=0.008,
    link_mass=0.3,
    comment="The thesis's custom Niryo One (v1 geometry) with its spoon tip as spoon_link.",
)
