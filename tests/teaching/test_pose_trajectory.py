from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from forkful.errors import TrajectoryError
from forkful.robots.transforms import xyzw_to_wxyz
from forkful.teaching.pose_trajectory import PoseTrajectory


def _pose(n: int = 6, quats=None) -> PoseTrajectory:
    q = xyzw_to_wxyz(Rotation.random(n, random_state=0).as_quat()) if quats is None else quats
    return PoseTrajectory(np.arange(n) * 0.1, np.random.default_rng(0).normal(size=(n, 3)), q,
                          frame="spoon_link", robot="niryo_one")


def test_matrices_roundtrip() -> None:
    p = _pose()
    back = PoseTrajectory.from_matrices(p.times, p.matrices(), frame="spoon_link")
    np.testing.assert_allclose(back.matrices(), p.matrices(), atol=1e-12)
    assert p.position_trajectory().names == ("x", "y", "z")


def test_quaternions_are_normalised_but_bad_norms_rejected() -> None:
    q = np.tile([1.001, 0.0, 0.0, 0.0], (6, 1))
    np.testing.assert_allclose(_pose(quats=q).quaternions[:, 0], 1.0)
    q[2] = [2.0, 0, 0, 0]
    with pytest.raises(TrajectoryError, match=r"quaternions\[2\] has norm 2"):
        _pose(quats=q)
    with pytest.raises(TrajectoryError, match="4 columns"):
        _pose(quats=np.ones((6, 3)))


def test_dict_roundtrip() -> None:
    p = _pose()
    back = PoseTrajectory.from_dict(p.to_dict())
    np.testing.assert_allclose(back.quaternions, p.quaternions)
    assert back.frame == "spoon_link" and back.robot == "niryo_one"
