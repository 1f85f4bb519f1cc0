"""Niryo One joint tables: the v2 description and the thesis's custom v1 arm with its spoon.

Numbers from ``shared/reference/robots.md`` (the public niryo_one_description, and the
thesis appendix for v1). Angles [rad], lengths [m], velocities [rad/s].
"""

from __future__ import annotations

from math import pi

from forkful.robots.models.urdf_builder import Box, ChainSpec, FrameSpec, JointSpec

_LINKS = ("base_link", "shoulder_link", "arm_link", "elbow_link", "forearm_link", "wrist_link",
          "hand_link")
_RPY = ((0, 0, 0), (pi / 2, -pi / 2, 0), (0, 0, -pi / 2), (0, pi / 2, 0), (0, -pi / 2, 0),
        (0, pi / 2, 0))

#: Vendor motion-planning acceleration limits [rad/s^2], joints 1..6.
ACCELERATION_LIMITS = (1.5, 1.5, 1.4, 1.3, 1.8, 2.6)
#: Velocity limits [rad/s], joints 1..6: the vendor's motion-planning limits, except the
#: wrist roll. The description's 1.0 rad/s is no limit of the arm: the thesis's own
#: recordings move joint_6 at 2.4 rad/s (wash_spoon.txt) and 3.4 rad/s
#: (deposit_yogurt.txt), and a motion the arm made must be feasible on its model. Its
#: XL-320 servo turns at 11.9 rad/s unloaded (114 rpm); half of that is allowed.
VELOCITY_LIMITS = (2.2, 2.0, 2.0, 2.0, 2.5, 6.0)

#: Collision boxes: each link's v1 mesh extents in its own frame [m], from the public
#: niryo_one_description (``shared/reference/robots.md``). One radius for every link
#: made the small wrist and hand far too fat (the real recordings "collided").
BOXES = (
    ("base_link", Box((-0.080, -0.0875, 0.000), (0.070, 0.0875, 0.102))),
    ("shoulder_link", Box((-0.090, -0.0634, 0.000), (0.0635, 0.077, 0.1225))),
    ("arm_link", Box((-0.0425, -0.0425, -0.048), (0.2467, 0.0425, 0.0627))),
    ("elbow_link", Box((-0.083, -0.040, -0.0288), (0.040, 0.0557, 0.0288))),
    ("forearm_link", Box((-0.0478, -0.0237, 0.000), (0.0478, 0.0237, 0.1965))),
    ("wrist_link", Box((-0.051, -0.011, -0.0213), (0.0165, 0.027, 0.0213))),
    ("hand_link", Box((-0.0175, -0.0237, 0.000), (0.0175, 0.018, 0.013))),
)


def _joints(xyz: tuple, limits: tuple) -> tuple[JointSpec, ...]:
    return tuple(
        JointSpec(f"joint_{i + 1}", _LINKS[i], _LINKS[i + 1], xyz[i], _RPY[i], lo, hi,
                  VELOCITY_LIMITS[i])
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
    boxes=BOXES,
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
    # The spoon: a 10 mm thick shaft clamped on top of the hand, parallel to its x axis at
    # the tip's height, from 2 cm in front of the hand's origin to the tip. (The real
    # scoop takes the tip to 7 mm above the table: a fatter spoon would touch it.)
    tool=FrameSpec("spoon_link", "hand_link", (0.125, 0, 0.031), shaft_from=(0.02, 0, 0.031),
                   radius=0.005),
    link_radius=0.025,
    tool_radius=0.008,
    link_mass=0.3,
    boxes=BOXES,
    comment="The thesis's custom Niryo One (v1 geometry) with its spoon tip as spoon_link.",
)
