"""Kinova MICO (m1n6s200) joint table: 6 DOF, 60-degree wrist.

example-robot-data ships a Jaco2 (j2s6s200, spherical wrist), which is not the MICO of
the thesis, so the MICO is written here from ``shared/reference/robots.md``. The
vendor's continuous joints (1, 4, 5, 6) are modelled as revolute joints over
[-2 pi, 2 pi] so every model has one coordinate per joint.
"""

from __future__ import annotations

from math import pi

from forkful.robots.models.urdf_builder import ChainSpec, FrameSpec, JointSpec

_LINKS = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6")
_XYZ = ((0, 0, 0.15675), (0, 0.0016, -0.11875), (0, -0.290, 0), (0, 0.1231, -0.0086),
        (0, -0.03703, -0.06414), (0, -0.03703, -0.06414))
_RPY = ((0, pi, 0), (-pi / 2, 0, pi), (0, pi, 0), (-pi / 2, 0, pi), (pi / 3, 0, pi),
        (pi / 3, 0, pi))
_LIMITS = ((-2 * pi, 2 * pi), (0.8727, 5.4105), (0.6109, 5.6723), (-2 * pi, 2 * pi),
           (-2 * pi, 2 * pi), (-2 * pi, 2 * pi))
_VELOCITY = (0.6283, 0.6283, 0.6283, 0.8378, 0.8378, 0.8378)
_EFFORT = (40, 80, 40, 20, 20, 20)

MICO = ChainSpec(
    name="kinova_mico",
    base_link="base_link",
    joints=tuple(
        JointSpec(f"joint_{i + 1}", _LINKS[i], _LINKS[i + 1], _XYZ[i], _RPY[i], *_LIMITS[i],
                  _VELOCITY[i], _EFFORT[i])
        for i in range(6)
    ),
    tool=FrameSpec("end_effector", "link_6", (0, 0, -0.160), (pi, 0, pi / 2)),
    link_radius=0.035,
    tool_radius=0.03,
    link_mass=0.6,
    comment="Kinova MICO m1n6s200, written from its public joint table (60-degree wrist).",
)
