"""The caprese scene in PyBullet, and the wrist camera's rendered frames.

The table, the blue board, the slate plate and every slice are PyBullet bodies; so
are a copy of the arm and its fork, posed at the arm's measured joints before each
frame, so the arm and fork hide what they hide. The slices move by the rule of
:mod:`forkful.plating.fork_rule`, not by physics: each frame shows where the rule
has them. The renderer is PyBullet's TinyRenderer (it runs headless), lit from above
with ambient + diffuse = 1, so a face turned to the light shows its own colour: the
colours of :mod:`forkful.plating.layout`.

The world works beside any :class:`forkful.robots.robot.Robot`: a simulated arm or a
real driver; it only reads the joints.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from forkful.plating.fork_rule import SliceWorld
from forkful.plating.layout import BOARD_RGB, KINDS, PLATE_RGB, TABLE_RGB, PlatingLayout
from forkful.plating.wrist_camera import FORK_LENGTH, WristCamera
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.simulation.pybullet_world import PyBulletWorld
from forkful.robots.transforms import matrix_to_pose, wxyz_to_xyzw

FORK_RGB = (70, 72, 78)
FORK_WIDTH, FORK_THICKNESS = 0.022, 0.004  # [m]


def _rgba(rgb: tuple[int, int, int]) -> list[float]:
    return [c / 255 for c in rgb] + [1.0]


class PlatingWorld:
    """The scene's bodies in one headless PyBullet client; :meth:`render` a frame."""

    def __init__(self, model: RobotModel, layout: PlatingLayout, slices: SliceWorld,
                 camera: WristCamera | None = None) -> None:
        self.model, self.layout, self.slices = model, layout, slices
        self.camera = camera or WristCamera()
        self.world = PyBulletWorld(gravity=0.0)
        cid = self.world.client
        self.arm = self.world.add_robot(model)
        self._box("table", (0.9, 0.9, 0.02), (0.3, 0.0, -0.02), TABLE_RGB)
        bx, by = layout.board_center
        self._box("board", tuple(s / 2 for s in layout.board_size),
                  (bx, by, layout.board_top / 2), BOARD_RGB)
        shape = pb.createVisualShape(pb.GEOM_CYLINDER, radius=layout.plate_radius,
                                     length=layout.plate_height,
                                     rgbaColor=_rgba(PLATE_RGB), physicsClientId=cid)
        pb.createMultiBody(0, -1, shape, [*layout.plate_center, layout.plate_height / 2],
                           physicsClientId=cid)
        self.fork = self._box("fork", (FORK_LENGTH / 2 - 0.01, FORK_WIDTH / 2,
                                       FORK_THICKNESS / 2), (0, 0, -1), FORK_RGB)
        self.slice_bodies = []
        for s in slices.slices:
            kind = KINDS[s.kind]
            vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=kind.radius,
                                       length=kind.thickness, rgbaColor=_rgba(kind.rgb),
                                       physicsClientId=cid)
            self.slice_bodies.append(pb.createMultiBody(0, -1, vis, [0, 0, -1],
                                                        physicsClientId=cid))

    def _box(self, _name: str, half: tuple[float, ...], at: tuple[float, ...],
             rgb: tuple[int, int, int]) -> int:
        shape = pb.createVisualShape(pb.GEOM_BOX, halfExtents=list(half), rgbaColor=_rgba(rgb),
                                     physicsClientId=self.world.client)
        return pb.createMultiBody(0, -1, shape, list(at), physicsClientId=self.world.client)

    def _place(self, body: int, T: np.ndarray) -> None:
        position, quaternion = matrix_to_pose(T)
        pb.resetBasePositionAndOrientation(body, position.tolist(),
                                           wxyz_to_xyzw(quaternion).tolist(),
                                           physicsClientId=self.world.client)

    def pose_at(self, q: np.ndarray) -> None:
        """Pose the arm copy, its fork and every slice as they are now."""
        self.arm.reset(q)
        T_fork = self.camera.tip(self.model, q).copy()
        T_fork[:3, 3] -= T_fork[:3, 0] * (FORK_LENGTH / 2 - 0.01)  # its middle
        self._place(self.fork, T_fork)
        for s, body in zip(self.slices.slices, self.slice_bodies, strict=True):
            T = np.eye(4)
            T[:2, 3], T[2, 3] = s.xy, s.z + s.thickness / 2
            self._place(body, T)

    def render(self, q: np.ndarray) -> np.ndarray:
        """The wrist camera's frame (H, W, 3) uint8 at joints ``q`` [rad], in BGR order
        as OpenCV reads images (and :mod:`forkful.perception` takes them)."""
        self.pose_at(q)
        cam = self.camera.camera
        T = self.camera.pose(self.model, q)
        eye, forward, down = T[:3, 3], T[:3, 2], T[:3, 1]
        view = pb.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), (-down).tolist())
        fov = float(np.degrees(2 * np.arctan(cam.height / 2 / cam.K[1, 1])))
        proj = pb.computeProjectionMatrixFOV(fov, cam.width / cam.height, 0.02, 3.0)
        _, _, rgba, _, _ = pb.getCameraImage(
            cam.width, cam.height, view, proj, renderer=pb.ER_TINY_RENDERER, shadow=0,
            lightDirection=[0.0, 0.0, 1.0], lightAmbientCoeff=0.9, lightDiffuseCoeff=0.1,
            lightSpecularCoeff=0.0, physicsClientId=self.world.client)
        return np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)[..., 2::-1].copy()

    def close(self) -> None:
        self.world.close()
