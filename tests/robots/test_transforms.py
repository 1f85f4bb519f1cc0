from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from forkful.robots.transforms import matrix_to_pose, pose_to_matrix, wxyz_to_xyzw, xyzw_to_wxyz


def test_quaternion_orders_roundtrip() -> None:
    q_wxyz = np.array([0.5, 0.5, -0.5, 0.5])
    np.testing.assert_array_equal(wxyz_to_xyzw(q_wxyz), [0.5, -0.5, 0.5, 0.5])
    np.testing.assert_array_equal(xyzw_to_wxyz(wxyz_to_xyzw(q_wxyz)), q_wxyz)


def test_pose_matrix_roundtrip_batch() -> None:
    rots = Rotation.random(20, random_state=4)
    pos = np.random.default_rng(0).normal(size=(20, 3))
    T = pose_to_matrix(pos, xyzw_to_wxyz(rots.as_quat()))
    np.testing.assert_allclose(T[:, :3, :3], rots.as_matrix(), atol=1e-12)
    p, q = matrix_to_pose(T)
    np.testing.assert_allclose(p, pos)
    assert np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(pose_to_matrix(p, q), T, atol=1e-12)


def test_identity_quaternion_is_w_first() -> None:
    T = pose_to_matrix(np.zeros(3), np.array([1.0, 0, 0, 0]))
    np.testing.assert_allclose(T, np.eye(4))
