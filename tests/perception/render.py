"""PyBullet camera renders with known intrinsics and pose, for perception tests."""

from __future__ import annotations

import numpy as np
import pybullet as pb

from forkful.perception.camera import PinholeCamera
from forkful.perception.head_scene import depth_cloud, look_at

__all__ = ["add_disc", "add_mesh", "add_sphere", "add_table", "depth_cloud", "look_at",
           "render"]


def render(cid: int, camera: PinholeCamera, T_world_camera: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """RGB (H, W, 3) uint8 and PyBullet's per-pixel body ids (H, W)."""
    T_gl = T_world_camera @ np.diag([1.0, -1.0, -1.0, 1.0])  # OpenGL looks along -z, y up
    view = np.linalg.inv(T_gl).T.flatten().tolist()
    fov = np.degrees(2 * np.arctan(camera.height / (2 * camera.K[1, 1])))
    proj = pb.computeProjectionMatrixFOV(fov, camera.width / camera.height, 0.01, 5.0)
    _, _, rgba, _, seg = pb.getCameraImage(camera.width, camera.height, view, proj,
                                           renderer=pb.ER_TINY_RENDERER, physicsClientId=cid)
    rgba = np.reshape(rgba, (camera.height, camera.width, 4)).astype(np.uint8)
    return rgba[..., :3][..., ::-1].copy(), np.reshape(seg, (camera.height, camera.width))


def add_table(cid: int, color=(0.1, 0.25, 0.8, 1)) -> int:
    col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[1, 1, 0.01], physicsClientId=cid)
    vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[1, 1, 0.01], rgbaColor=color,
                               physicsClientId=cid)
    return pb.createMultiBody(0, col, vis, basePosition=[0, 0, -0.01], physicsClientId=cid)


def add_disc(cid: int, xy, radius=0.02, thickness=0.002, color=(0.9, 0.15, 0.1, 1)) -> int:
    vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=radius, length=thickness,
                               rgbaColor=color, physicsClientId=cid)
    return pb.createMultiBody(0, -1, vis, basePosition=[xy[0], xy[1], thickness / 2],
                              physicsClientId=cid)


def add_sphere(cid: int, xy, radius=0.03, color=(0.95, 0.6, 0.1, 1)) -> int:
    vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=radius, rgbaColor=color,
                               physicsClientId=cid)
    return pb.createMultiBody(0, -1, vis, basePosition=[xy[0], xy[1], radius],
                              physicsClientId=cid)


def add_mesh(cid: int, vertices: np.ndarray, indices: np.ndarray, T_world: np.ndarray,
             color=(0.85, 0.7, 0.6, 1)) -> int:
    """A visual-only triangle mesh at pose ``T_world``."""
    from forkful.robots.transforms import matrix_to_pose, wxyz_to_xyzw

    vis = pb.createVisualShape(pb.GEOM_MESH, vertices=vertices.tolist(),
                               indices=indices.astype(int).ravel().tolist(), rgbaColor=color,
                               physicsClientId=cid)
    pos, quat = matrix_to_pose(T_world)
    return pb.createMultiBody(0, -1, vis, basePosition=pos.tolist(),
                              baseOrientation=wxyz_to_xyzw(quat).tolist(), physicsClientId=cid)
