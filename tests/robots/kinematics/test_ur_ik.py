from __future__ import annotations

import numpy as np
import ur_analytic_ik

from forkful.robots import load_robot
from forkful.robots.kinematics import ur_ik


def _same_angles(a: np.ndarray, b: np.ndarray, tol: float = 1e-7) -> bool:
    return bool(np.all(np.abs((a - b + np.pi) % (2 * np.pi) - np.pi) < tol))


def test_forward_matches_ur_analytic_ik_and_pinocchio() -> None:
    rng = np.random.default_rng(0)
    robot = load_robot("ur5")
    for q in rng.uniform(-np.pi, np.pi, (50, 6)):
        T = ur_ik.forward(q)
        np.testing.assert_allclose(T, ur_analytic_ik.ur5.forward_kinematics(*q), atol=1e-12)
        np.testing.assert_allclose(ur_ik.FLIP @ T, robot.fk(q), atol=1e-9)


def test_inverse_finds_every_solution_ur_analytic_ik_finds() -> None:
    rng = np.random.default_rng(1)
    qs = rng.uniform(-np.pi, np.pi, (300, 6))
    T = ur_ik.forward(qs)
    ours = ur_ik.inverse(T)
    fast = ur_ik.inverse_fast(T)
    assert np.array_equal(np.isnan(ours), np.isnan(fast))
    valid = np.isfinite(ours[..., 0])
    assert _same_angles(np.nan_to_num(ours)[valid], np.nan_to_num(fast)[valid], 1e-9)
    np.testing.assert_allclose(ur_ik.forward(ours[valid]), np.repeat(T, 8, 0)[valid.ravel()],
                               atol=1e-9)
    for i in range(len(T)):
        assert any(_same_angles(s, qs[i]) for s in ours[i][valid[i]])  # q itself
        for ref in ur_analytic_ik.ur5.inverse_kinematics(T[i]):
            assert any(_same_angles(s, np.asarray(ref)) for s in ours[i][valid[i]])


def test_unreachable_pose_has_no_solution() -> None:
    T = np.eye(4)
    T[0, 3] = 2.0  # two metres away
    assert np.all(np.isnan(ur_ik.inverse_fast(T)))


def test_follow_recovers_a_smooth_joint_path() -> None:
    t = np.linspace(0, 1, 80)[:, None]
    q = np.array([0.2, -1.2, 1.5, -1.8, -1.4, 0.3]) + np.array([2.5, 0.4, -0.3, 0.5, 0.4, 2.8]) * t
    sols = ur_ik.inverse_fast(ur_ik.forward(q))[None]
    paths, status, _ = ur_ik.follow(sols, q[:1], np.array([0]), max_step=0.5)
    assert status[0] == ur_ik.FOLLOW_OK
    np.testing.assert_allclose(paths[0], q, atol=1e-8)  # unwrapped across ±pi, no jumps
    jumpy = q.copy()
    jumpy[40:, 0] += 1.0
    sols = ur_ik.inverse_fast(ur_ik.forward(jumpy))[None]
    _, status, where = ur_ik.follow(sols, q[:1], np.array([0]), max_step=0.5)
    assert status[0] == ur_ik.FOLLOW_JUMP and where[0] == 40
    far = ur_ik.forward(q)
    far[50:, 0, 3] += 3.0
    _, status, where = ur_ik.follow(ur_ik.inverse_fast(far)[None], q[:1], np.array([0]), 0.5)
    assert status[0] == ur_ik.FOLLOW_UNREACHABLE and where[0] == 50
