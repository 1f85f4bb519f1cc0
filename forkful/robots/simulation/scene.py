"""The teaching scene built in PyBullet: the table, bowls and plates of a model's layout
(:mod:`forkful.robots.simulation.layouts`).

Objects are built from primitives so PyBullet collides them exactly and viser can
draw them. A bowl is a disc with a ring of wall boxes, so a spoon can go inside it.
Positions are in the robot's base frame [m], +z up.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from forkful.robots.simulation.layouts import SceneLayout
from forkful.robots.simulation.pybullet_world import PyBulletWorld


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
