from __future__ import annotations

import numpy as np
import pytest

from forkful.robots import load_robot, robot_names
from forkful.robots.kinematics.dls import DLSIK


@pytest.mark.parametrize("name", robot_names())
def test_dls_reaches_poses_from_nearby_seeds(name: str) -> None:
    robot = load_robot(name)
    ik = DLSIK(robot)
    rng = np.random.default_rng(7)
    converged = 0
    for _ in range(30):
        q = robot.random_configuration(rng)
        T = robot.fk(q)
        res = ik.solve(T, robot.clip(q + rng.normal(0, 0.15, robot.dof)))
        assert robot.within_limits(res.q)
        if res.converged:
            converged += 1
            np.testing.assert_allclose(robot.fk(res.q), T, atol=1e-5)
    assert converged >= 27


def test_unreachable_target_does_not_converge() -> None:
    robot = load_robot("niryo_one")
    T = np.eye(4)
    T[0, 3] = 5.0
    res = DLSIK(robot, max_iterations=30).solve(T, robot.home)
    assert not res.converged and res.error > 1.0
