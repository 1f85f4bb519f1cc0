"""Table-plane localisation on PyBullet renders with known intrinsics and pose."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from render import add_disc, add_sphere, add_table, look_at, render

from forkful.perception.camera import (
    FixedMount,
    PinholeCamera,
    WristMount,
    locate_on_table,
    table_roi_mask,
)
from forkful.perception.segmentation import PerceptionError
from forkful.robots import load_robot

CAMERA = PinholeCamera.from_fov(640, 480, np.radians(50))
DISCS = [(0.05, 0.03), (-0.06, -0.04), (0.0, 0.08)]
SPHERES = [(0.07, -0.07), (-0.08, 0.06)]


@pytest.fixture(scope="module")
def world() -> Iterator[tuple[int, dict[int, tuple[str, tuple[float, float]]]]]:
    cid = pb.connect(pb.DIRECT)
    add_table(cid)
    bodies = {add_disc(cid, xy): ("disc", xy) for xy in DISCS}
    bodies |= {add_sphere(cid, xy): ("sphere", xy) for xy in SPHERES}
    yield cid, bodies
    pb.disconnect(cid)


@pytest.mark.parametrize("eye", [(0.0, 0.0, 0.5), (-0.30, -0.2, 0.33)],
                         ids=["overhead", "oblique"])
def test_discs_and_spheres_come_back_within_3mm(world, eye) -> None:
    cid, bodies = world
    T = look_at(np.array(eye), np.array([0.0, 0.0, 0.0]))
    assert np.linalg.norm(T[:3, 3]) == pytest.approx(0.5, abs=0.05)  # 0.5 m range
    _, seg = render(cid, CAMERA, T)
    for body, (kind, xy) in bodies.items():
        vs, us = np.nonzero(seg == body)
        assert us.size > 50, f"{kind} at {xy} not visible"
        uv = np.array([[us.mean(), vs.mean()]])
        height = 0.03 if kind == "sphere" else 0.001
        found = locate_on_table(CAMERA, T, uv, table_z=0.0, height=height)[0]
        err = np.linalg.norm(found[:2] - np.array(xy))
        assert err < 0.003, f"{kind} at {xy}: {err * 1000:.1f} mm off"
        assert found[2] == pytest.approx(height)


def test_height_offset_moves_x_and_y_for_an_oblique_camera(world) -> None:
    cid, bodies = world
    T = look_at(np.array([-0.30, -0.2, 0.33]), np.zeros(3))
    _, seg = render(cid, CAMERA, T)
    body = next(b for b, (kind, _) in bodies.items() if kind == "sphere")
    vs, us = np.nonzero(seg == body)
    uv = np.array([[us.mean(), vs.mean()]])
    naive = locate_on_table(CAMERA, T, uv, height=0.0)[0]
    right = locate_on_table(CAMERA, T, uv, height=0.03)[0]
    truth = np.array(bodies[body][1])
    assert np.linalg.norm(naive[:2] - truth) > 0.01  # on the table *behind* the ball
    assert np.linalg.norm(right[:2] - truth) < 0.003


def test_roi_polygon_on_the_table_becomes_an_image_mask() -> None:
    T = look_at(np.array([0.0, 0.0, 0.5]), np.zeros(3))
    square = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    mask = table_roi_mask(CAMERA, T, square)
    f = CAMERA.K[0, 0]
    side = 0.2 * f / 0.5  # pixels
    assert mask.sum() / 255 == pytest.approx(side * side, rel=0.03)
    centre = locate_on_table(CAMERA, T, np.array([[CAMERA.K[0, 2], CAMERA.K[1, 2]]]))[0]
    np.testing.assert_allclose(centre, [0, 0, 0], atol=1e-9)


def test_rays_undistort_and_mounts() -> None:
    cam = PinholeCamera(CAMERA.K, 640, 480, np.array([-0.2, 0.05, 0.001, 0.0, 0.0]))
    pts = np.array([[0.1, -0.05, 0.6], [-0.2, 0.1, 0.8]])
    rays = cam.rays(cam.project(pts))
    np.testing.assert_allclose(rays, pts / np.linalg.norm(pts, axis=1, keepdims=True),
                               atol=1e-6)
    robot = load_robot("ur5")
    offset = np.eye(4)
    offset[2, 3] = 0.05
    wrist = WristMount(robot, "tool0", offset)
    np.testing.assert_allclose(wrist.pose(robot.home), robot.frame_pose(robot.home, "tool0")
                               @ offset)
    with pytest.raises(PerceptionError, match="joint angles"):
        wrist.pose()
    assert FixedMount(np.eye(4)).pose().shape == (4, 4)
    up = look_at(np.array([0, 0, 0.5]), np.array([0, 0, 1.0]))
    with pytest.raises(PerceptionError, match="never meets the table"):
        locate_on_table(CAMERA, up, np.array([[320.0, 240.0]]))
