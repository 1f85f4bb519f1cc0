"""Mouth localisation by ICP on PyBullet depth renders of a head-like mesh."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from forkful.perception import icp_step
from forkful.perception.head_scene import (
    HeadScene,
    depth_cloud,
    facing_pose,
    look_at,
    perturbed,
)
from forkful.perception.registration import (
    HeadTracker,
    coarse_start,
    locate,
    make_head_model,
    register,
)
from forkful.perception.segmentation import PerceptionError

T_TRUE = facing_pose(0.3, (0.6, 0.05, 0.35))


@pytest.fixture(scope="module")
def scene() -> Iterator[HeadScene]:
    with HeadScene() as s:
        yield s


def _mouth(model, T: np.ndarray) -> np.ndarray:
    return T[:3, :3] @ model.mouth + T[:3, 3]


@pytest.mark.parametrize("view", ["front", "occluded", "oblique"])
def test_mouth_within_1cm_from_20_degrees_and_5cm(scene, view: str) -> None:
    model = make_head_model()
    rng = np.random.default_rng(4)
    errors = []
    for _ in range(8):
        case = scene.render(T_TRUE, view, rng)
        result = locate(model, case.cloud, perturbed(T_TRUE, rng, 20.0, 0.05), case.eye)
        errors.append(np.linalg.norm(result.mouth - _mouth(model, T_TRUE)))
        assert result.rmse < 0.004 and result.fitness > 0.8
    assert max(errors) <= 0.01, [f"{e * 1000:.1f} mm" for e in errors]


@pytest.mark.parametrize("view", ["front", "occluded", "oblique"])
def test_refines_from_a_near_start_within_2mm(scene, view: str) -> None:
    """From 10° and 2 cm (where tracking starts each frame), one ICP run suffices."""
    model = make_head_model()
    rng = np.random.default_rng(6)
    for _ in range(6):
        case = scene.render(T_TRUE, view, rng)
        start = coarse_start(model, case.cloud, perturbed(T_TRUE, rng, 10.0, 0.02), case.eye)
        result = register(model, case.cloud, start)
        assert np.linalg.norm(result.mouth - _mouth(model, T_TRUE)) <= 0.004
        assert result.rmse < 0.004 and result.fitness > 0.8


def test_from_a_raw_guess_30_degrees_off(scene) -> None:
    """No coarse start given: :func:`locate` tries turns of the guess itself."""
    model = make_head_model()
    rng = np.random.default_rng(9)
    cases = scene.cases(poses=8, seed=3)
    ok = 0
    for case in cases:
        result = locate(model, case.cloud, perturbed(case.T_true, rng, 30.0, 0.06), case.eye)
        ok += np.linalg.norm(result.mouth - _mouth(model, case.T_true)) <= 0.01
    assert ok >= 0.9 * len(cases), f"{ok} of {len(cases)}"


def test_tracking_a_moving_head_at_15_hz(scene) -> None:
    model = make_head_model()
    rng = np.random.default_rng(7)
    poses = [facing_pose(0.3 + 0.02 * k, (0.6 + 0.004 * k, 0.05, 0.35)) for k in range(15)]
    first = scene.render(poses[0], "front", rng)
    clouds = []
    for T in poses:  # the camera stays where it was for the first frame
        scene.place(T)
        pts = depth_cloud(scene.cid, scene.camera, look_at(first.eye, poses[0][:3, 3]),
                          scene.body)
        clouds.append((pts + rng.normal(0, 0.002, pts.shape))[::2])
    tracker = HeadTracker(model, perturbed(poses[0], rng, 10.0, 0.03), first.eye)
    for T, cloud in zip(poses, clouds, strict=True):
        result = tracker.update(cloud)
        assert np.linalg.norm(result.mouth - _mouth(model, T)) <= 0.01
        assert result.iterations <= max(tracker.iterations, 30)


def test_the_compiled_step_is_weighted_least_squares() -> None:
    """Two paths to one result: the compiled normal equations and numpy's lstsq on the
    same Tukey-weighted rows."""
    rng = np.random.default_rng(0)
    model_points = rng.normal(size=(300, 3))
    normals = rng.normal(size=(300, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    src = model_points + rng.normal(0, 0.01, (300, 3))
    idx = np.arange(300)
    dist = np.linalg.norm(src - model_points, axis=1)
    dist[:20] = np.inf  # unmatched
    c, keep = 0.02, float(np.quantile(dist[20:], 0.9))
    delta = np.zeros(6)
    rmse, used = icp_step.step(src, dist, idx, model_points, normals, keep, c, delta)
    r = np.sum((src - model_points) * normals, axis=1)
    sel = (dist <= keep) & (np.abs(r) < c)
    w = (1 - (r[sel] / c) ** 2) ** 2
    A = np.hstack([np.cross(src[sel], normals[sel]), normals[sel]])
    want = np.linalg.lstsq(A * np.sqrt(w)[:, None], -r[sel] * np.sqrt(w), rcond=None)[0]
    np.testing.assert_allclose(delta, want, atol=1e-9)
    assert used == sel.sum() and np.isclose(rmse, np.sqrt(np.mean(r[sel] ** 2)))
    T = np.empty((4, 4))
    icp_step.motion(np.array([0.0, 0.0, np.pi / 2, 1.0, 2.0, 3.0]), T)
    np.testing.assert_allclose(T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3])


def test_bad_clouds() -> None:
    model = make_head_model(40)
    with pytest.raises(PerceptionError, match="at least 50 points"):
        register(model, np.zeros((10, 3)), np.eye(4))
    cloud = np.random.default_rng(0).normal(size=(200, 3))
    with pytest.raises(PerceptionError, match="rigid"):
        register(model, cloud, np.zeros((4, 4)))
    with pytest.raises(PerceptionError, match="NaN"):
        register(model, np.vstack([cloud, [[np.nan, 0, 0]]]), np.eye(4))
    far = cloud + 10.0
    with pytest.raises(PerceptionError, match="does not overlap"):
        register(model, far, np.eye(4))
    with pytest.raises(PerceptionError, match="does not overlap"):
        locate(model, far, np.eye(4), np.zeros(3))


def test_a_raw_guess_with_too_few_points_says_so() -> None:
    with pytest.raises(PerceptionError, match="at least 50 points"):
        locate(make_head_model(40), np.zeros((10, 3)), np.eye(4), np.zeros(3))
