"""Depth clouds of a head rendered in PyBullet, for mouth registration's tests and bench.

The head is the model's own surface (:func:`~forkful.perception.registration.
head_surface`) as a two-sided triangle mesh, rendered by PyBullet's TinyRenderer into a
depth image with known intrinsics, back-projected into world points. A view is
``front`` (the camera 0.6 m before the face), ``oblique`` (the same distance, 35° to
the side and 15° above) or ``occluded`` (front, with the upper part of the face on
one side hidden, as by a spoon or a hand).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb
from scipy.spatial.transform import Rotation

from forkful.perception.camera import PinholeCamera
from forkful.perception.registration import head_surface
from forkful.robots.transforms import matrix_to_pose, wxyz_to_xyzw

VIEWS = ("front", "oblique", "occluded")


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``T_world_camera`` in OpenCV axes (z forward, y down) looking from eye at target."""
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0]) if abs(z[2]) > 0 else np.cross(z, [0, 1, 0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def depth_cloud(cid: int, camera: PinholeCamera, T_world_camera: np.ndarray,
                body: int | None = None, near: float = 0.05, far: float = 3.0) -> np.ndarray:
    """World points (m, 3) [m] of a depth render (only ``body``'s pixels if given)."""
    T_gl = T_world_camera @ np.diag([1.0, -1.0, -1.0, 1.0])
    view = np.linalg.inv(T_gl).T.flatten().tolist()
    fov = np.degrees(2 * np.arctan(camera.height / (2 * camera.K[1, 1])))
    proj = pb.computeProjectionMatrixFOV(fov, camera.width / camera.height, near, far)
    _, _, _, depth, seg = pb.getCameraImage(camera.width, camera.height, view, proj,
                                            renderer=pb.ER_TINY_RENDERER,
                                            physicsClientId=cid)
    depth = np.reshape(depth, (camera.height, camera.width))
    seg = np.reshape(seg, (camera.height, camera.width))
    z = far * near / (far - (far - near) * depth)
    keep = (seg == body) if body is not None else (depth < 1.0)
    v, u = np.nonzero(keep)
    zz = z[v, u]
    x = (u - camera.K[0, 2]) / camera.K[0, 0] * zz
    y = (v - camera.K[1, 2]) / camera.K[1, 1] * zz
    pts = np.column_stack([x, y, zz])
    return pts @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]


def head_mesh(samples: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) [m] and triangles (t, 3) of the head surface, both faces."""
    u = np.linspace(-np.pi, np.pi, 2 * samples, endpoint=False)
    v = np.linspace(-np.pi / 2 + 0.05, np.pi / 2 - 0.05, samples)
    U, V = np.meshgrid(u, v)
    P = head_surface(U, V).reshape(-1, 3)
    rows, cols = V.shape
    tris = []
    for i in range(rows - 1):
        for j in range(cols):
            a, b = i * cols + j, i * cols + (j + 1) % cols
            c, d = a + cols, b + cols
            tris += [(a, c, b), (b, c, d), (a, b, c), (b, d, c)]  # both faces: no culling
    return P, np.array(tris)


def facing_pose(yaw: float, xyz: tuple[float, float, float]) -> np.ndarray:
    """``T_world_head`` with the face (head +x) towards world -x, turned by ``yaw``."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", np.pi + yaw).as_matrix()
    T[:3, 3] = xyz
    return T


@dataclass(frozen=True)
class HeadView:
    """One rendered case: the cloud (m, 3) [m], the true head pose, the camera's eye."""

    cloud: np.ndarray
    T_true: np.ndarray
    eye: np.ndarray
    view: str


class HeadScene:
    """A PyBullet scene (its own DIRECT connection) with the head mesh in it."""

    def __init__(self, camera: PinholeCamera | None = None, samples: int = 60) -> None:
        self.camera = camera or PinholeCamera.from_fov(320, 240, np.radians(55))
        self.cid = pb.connect(pb.DIRECT)
        verts, tris = head_mesh(samples)
        vis = pb.createVisualShape(pb.GEOM_MESH, vertices=verts.tolist(),
                                   indices=tris.astype(int).ravel().tolist(),
                                   rgbaColor=(0.85, 0.7, 0.6, 1), physicsClientId=self.cid)
        self.body = pb.createMultiBody(0, -1, vis, physicsClientId=self.cid)

    def close(self) -> None:
        pb.disconnect(self.cid)

    def __enter__(self) -> HeadScene:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def place(self, T_world_head: np.ndarray) -> None:
        pos, quat = matrix_to_pose(T_world_head)
        pb.resetBasePositionAndOrientation(self.body, pos.tolist(),
                                           wxyz_to_xyzw(quat).tolist(), physicsClientId=self.cid)

    def render(self, T_world_head: np.ndarray, view: str, rng: np.random.Generator,
               noise: float = 0.002) -> HeadView:
        """The head at ``T_world_head`` seen in ``view``, with ``noise`` [m] depth noise."""
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; choose one of {', '.join(VIEWS)}")
        self.place(T_world_head)
        head = T_world_head[:3, 3]
        face = T_world_head[:3, 0]  # the face's direction
        if view == "oblique":
            side = Rotation.from_euler("z", np.radians(35)).apply(face)
            offset = 0.6 * side + np.array([0.0, 0.0, 0.6 * np.sin(np.radians(15))])
        else:
            offset = 0.6 * np.array([face[0], face[1], 0.0]) / np.linalg.norm(face[:2])
        eye = head + offset
        pts = depth_cloud(self.cid, self.camera, look_at(eye, head), self.body)
        pts = pts + rng.normal(0, noise, pts.shape)
        if view == "occluded":  # a spoon or a hand hides the upper face on one side
            side = np.cross([0.0, 0.0, 1.0], face)
            pts = pts[~(((pts - head) @ side > 0) & (pts[:, 2] > head[2]))]
        return HeadView(pts, T_world_head.copy(), eye, view)

    def cases(self, poses: int = 12, seed: int = 0) -> list[HeadView]:
        """``poses`` head poses (yaw within ±0.4 rad, a 20 cm box) in every view."""
        rng = np.random.default_rng(seed)
        out = []
        for _ in range(poses):
            T = facing_pose(rng.uniform(-0.4, 0.4), (0.6 + rng.uniform(-0.1, 0.1),
                                                      rng.uniform(-0.1, 0.1),
                                                      0.35 + rng.uniform(-0.1, 0.1)))
            out += [self.render(T, view, rng) for view in VIEWS]
        return out


def perturbed(T: np.ndarray, rng: np.random.Generator, degrees: float, metres: float
              ) -> np.ndarray:
    """``T`` turned by ``degrees`` about a random axis and moved ``metres`` at random."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    P = np.eye(4)
    P[:3, :3] = Rotation.from_rotvec(np.radians(degrees) * axis).as_matrix()
    out = T @ P
    out[:3, 3] += metres * direction
    return out
