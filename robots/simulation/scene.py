"""The teaching scene: the robot on a table with a bowl and a plate (for Pepper, the rice
container and the target bowl of thesis section 4.3.3).

Objects are built from primitives so PyBullet collides them exactly and viser can
draw them. A bowl is a disc with a ring of wall boxes, so a spoon can go inside it.
Positions are in the robot's base frame [m], +z up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from forkful.robots.errors import ForkfulError
from forkful.robots.simulation.pybullet_world import PyBulletWorld


@dataclass(frozen=True)
class SceneObject:
    """A bowl (radius, height) or a plate (radius, height) standing on the table."""

    name: str
    kind: str  # "bowl" | "plate"
    xy: tuple[float, float]  # [m]
    radius: float  # [m]
    height: float  # [m]
    color: tuple[float, float, float] = (0.9, 0.9, 0.92)


@dataclass(frozen=True)
class SceneLayout:
    """A table whose top is at ``table_z`` [m] in the base frame, and what stands on it."""

    table_z: float
    table_size: tuple[float, float] = (1.6, 1.6)  # [m], centred under the base
    objects: tuple[SceneObject, ...] = field(default_factory=tuple)


LAYOUTS: dict[str, SceneLayout] = {
    "ur5": SceneLayout(0.0, (1.8, 1.8), (
        SceneObject("bowl", "bowl", (0.45, -0.25), 0.08, 0.06, (0.95, 0.95, 0.97)),
        SceneObject("plate", "plate", (0.45, 0.25), 0.12, 0.015))),
    "niryo_one": SceneLayout(0.0, (0.9, 0.9), (
        SceneObject("bowl", "bowl", (0.22, -0.13), 0.05, 0.045, (0.95, 0.95, 0.97)),
        SceneObject("plate", "plate", (0.22, 0.14), 0.08, 0.012))),
    "niryo_one_v2": SceneLayout(0.0, (0.9, 0.9), (
        SceneObject("bowl", "bowl", (0.22, -0.13), 0.05, 0.045, (0.95, 0.95, 0.97)),
        SceneObject("plate", "plate", (0.22, 0.14), 0.08, 0.012))),
    "kinova_mico": SceneLayout(0.0, (1.4, 1.4), (
        SceneObject("bowl", "bowl", (0.40, -0.25), 0.07, 0.055, (0.95, 0.95, 0.97)),
        SceneObject("plate", "plate", (0.40, 0.25), 0.11, 0.015))),
    # Pepper's arm is rooted at its torso; the table stands in front of the robot, 11 cm
    # under the torso frame, and both bowls lie within the left hand's short reach
    # (x < 0.3 m): the blue rice container beside the hip, the target bowl further out.
    "pepper_left_arm": SceneLayout(-0.11, (0.8, 1.2), (
        SceneObject("rice container", "bowl", (0.095, 0.235), 0.085, 0.035,
                    (0.25, 0.45, 0.9)),
        SceneObject("target bowl", "bowl", (0.093, 0.40), 0.06, 0.05, (0.95, 0.95, 0.97)))),
}


def layout_for(model: str) -> SceneLayout:
    """The layout of ``model``'s scene; the error names the models that have one."""
    if model not in LAYOUTS:
        raise ForkfulError(f"no scene for {model!r}; scenes exist for {', '.join(LAYOUTS)}")
    return LAYOUTS[model]


def _box_shapes(parts: list[tuple[np.ndarray, np.ndarray, float]], cid: int) -> int:
    """One compound collision shape of boxes (half extents, position, yaw)."""
    return pb.createCollisionShapeArray(
        shapeTypes=[pb.GEOM_BOX] * len(parts),
        halfExtents=[list(map(float, h)) for h, _, _ in parts],
        collisionFramePositions=[list(map(float, p)) for _, p, _ in parts],
        collisionFrameOrientations=[pb.getQuaternionFromEuler([0, 0, yaw]) for _, _, yaw in parts],
        physicsClientId=cid)


def add_scene(world: PyBulletWorld, layout: SceneLayout, wall_segments: int = 12,
              ) -> dict[str, int]:
    """Add the table and objects to ``world``; returns PyBullet body ids by name."""
    cid = world.client
    bodies: dict[str, int] = {}
    thickness = 0.04
    half = np.array([layout.table_size[0] / 2, layout.table_size[1] / 2, thickness / 2])
    shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half.tolist(), physicsClientId=cid)
    bodies["table"] = pb.createMultiBody(0, shape, basePosition=[0, 0, layout.table_z -
                                                                 thickness / 2],
                                         physicsClientId=cid)
    for obj in layout.objects:
        base = [obj.xy[0], obj.xy[1], layout.table_z]
        if obj.kind == "plate":
            shape = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=obj.radius,
                                            height=obj.height, physicsClientId=cid)
            bodies[obj.name] = pb.createMultiBody(0, shape, basePosition=[
                base[0], base[1], base[2] + obj.height / 2], physicsClientId=cid)
            continue
        wall = 0.006
        parts = [(np.array([obj.radius * 0.7, obj.radius * 0.7, wall / 2]),
                  np.array([0.0, 0.0, wall / 2]), 0.0)]  # the bottom
        chord = 2 * obj.radius * np.tan(np.pi / wall_segments)
        for k in range(wall_segments):
            a = 2 * np.pi * k / wall_segments
            parts.append((np.array([wall / 2, chord / 2, obj.height / 2]),
                          np.array([obj.radius * np.cos(a), obj.radius * np.sin(a),
                                    obj.height / 2]), a))
        bodies[obj.name] = pb.createMultiBody(0, _box_shapes(parts, cid), basePosition=base,
                                              physicsClientId=cid)
    return bodies
