"""Mouth localisation by ICP on PyBullet depth renders of a head-like mesh."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parent))
from render import add_mesh, depth_cloud, look_at

from forkful.server.perception.camera import PinholeCamera
from forkful.server.perception.registration import (
    HeadTracker,
    coarse_start,
    head_surface,
    make_head_model,
    register,
)
from forkful.server.perception.segmentation import PerceptionError

CAMERA = PinholeCamera.from_fov(320, 240, np.radians(55))
EYE = np.array([0.0, 0.0, 0.35])  # the depth camera, 0.6 m in front of the face


def _mesh(samples: int = 60) -> tuple[np.ndarray, np.ndarray]:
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


def _head_pose(yaw: float, xyz: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    # Face (head +x) towards the camera (world -x... the camera sits at -x of the head).
    T[:3, :3] = Rotation.from_euler("z", np.pi + yaw).as_matrix()
    T[:3, 3] = xyz
    return T


@pytest.fixture(scope="module")
def scene() -> Iterator[tuple[int, int, np.ndarray]]:
    cid = pb.connect(pb.DIRECT)
    verts, tris = _mesh()
    T_true = _head_pose(0.3, (0.6, 0.05, 0.35))
    body = add_mesh(cid, verts, tris, T_true)
    yield cid, body, T_true
    pb.disconnect(cid)


def _cloud(scene, rng: np.random.Generator, occlude: bool = False) -> np.ndarray:
    cid, body, T_true = scene
    T_cam = look_at(EYE, T_true[:3, 3])
    pts = depth_cloud(cid, CAMERA, T_cam, body)
    pts += rng.normal(0, 0.002, pts.shape)  # 2 mm depth noise
    if occlude:  # a spoon or a hand hides the upper left of the face
        pts = pts[~((pts[:, 1] > T_true[1, 3]) & (pts[:, 2] > T_true[2, 3]))]
    return pts


def _perturbed(T: np.ndarray, rng: np.random.Generator, degrees: float, metres: float
               ) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    P = np.eye(4)
    P[:3, :3] = Rotation.from_rotvec(np.radians(degrees) * axis).as_matrix()
    out = T @ P
    out[:3, 3] += metres * direction
    return out


@pytest.mark.parametrize("occlude", [False, True], ids=["front view", "occluded"])
def test_mouth_within_1cm_from_20_degrees_and_5cm(scene, occlude: bool) -> None:
    model = make_head_model()
    T_true = scene[2]
    truth = T_true[:3, :3] @ model.mouth + T_true[:3, 3]
    rng = np.random.default_rng(4)
    errors = []
    for _ in range(8):
        cloud = _cloud(scene, rng, occlude)
        start = coarse_start(model, cloud, _perturbed(T_true, rng, 20.0, 0.05), EYE)
        result = register(model, cloud, start)
        errors.append(np.linalg.norm(result.mouth - truth))
        assert result.rmse < 0.004 and result.fitness > 0.8
    assert max(errors) <= 0.01, [f"{e * 1000:.1f} mm" for e in errors]


def test_tracking_a_moving_head_at_15_hz(scene) -> None:
    cid, body, _ = scene
    model = make_head_model()
    rng = np.random.default_rng(7)
    poses = [_head_pose(0.3 + 0.02 * k, (0.6 + 0.004 * k, 0.05, 0.35)) for k in range(15)]
    clouds = []
    for T in poses:
        pos, quat = T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_quat()
        pb.resetBasePositionAndOrientation(body, pos.tolist(), quat.tolist(),
                                           physicsClientId=cid)
        pts = depth_cloud(cid, CAMERA, look_at(EYE, poses[0][:3, 3]), body)
        clouds.append((pts + rng.normal(0, 0.002, pts.shape))[::2])
    tracker = HeadTracker(model, _perturbed(poses[0], rng, 10.0, 0.03), EYE)
    for T, cloud in zip(poses, clouds, strict=True):
        result = tracker.update(cloud)
        truth = T[:3, :3] @ model.mouth + T[:3, 3]
        assert np.linalg.norm(result.mouth - truth) <= 0.01
        assert result.iterations <= tracker.iterations
    pb.resetBasePositionAndOrientation(body, poses[0][:3, 3].tolist(),
                                       Rotation.from_matrix(poses[0][:3, :3]).as_quat().tolist(),
                                       physicsClientId=cid)


def test_bad_clouds() -> None:
    model = make_head_model(40)
    with pytest.raises(PerceptionError, match="at least 50 points"):
        register(model, np.zeros((10, 3)), np.eye(4))
    cloud = np.random.default_rng(0).normal(size=(200, 3))
    with pytest.raises(PerceptionError, match="rigid"):
        register(model, cloud, np.zeros((4, 4)))
    far = cloud + 10.0
    with pytest.raises(PerceptionError, match="does not overlap"):
        register(model, far, np.eye(4))
