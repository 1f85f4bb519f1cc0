"""Poses and quaternions at Forkful's boundaries.

Forkful's API and store use quaternions in **wxyz** order (as viser does); PyBullet
uses **xyzw**. Convert only here. Transforms are 4x4 arrays named ``T_a_b``: the pose
of frame b expressed in frame a.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """Reorder quaternion(s) from wxyz (API, viser) to xyzw (PyBullet, scipy)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Reorder quaternion(s) from xyzw (PyBullet, scipy) to wxyz (API, viser)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def pose_to_matrix(position: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """4x4 transform(s) from position(s) [m] and wxyz quaternion(s)."""
    position = np.asarray(position, dtype=float)
    rot = Rotation.from_quat(wxyz_to_xyzw(quat_wxyz)).as_matrix()
    T = np.zeros((*position.shape[:-1], 4, 4))
    T[..., :3, :3] = rot
    T[..., :3, 3] = position
    T[..., 3, 3] = 1.0
    return T


def matrix_to_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position(s) [m] and wxyz quaternion(s), with w >= 0, of 4x4 transform(s)."""
    T = np.asarray(T, dtype=float)
    quat = xyzw_to_wxyz(Rotation.from_matrix(T[..., :3, :3]).as_quat())
    quat = np.where(quat[..., :1] < 0, -quat, quat)
    return T[..., :3, 3].copy(), quat
