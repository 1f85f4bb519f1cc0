"""The compiled chain: Pinocchio's forward kinematics, DLS that converges, free roll."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from forkful.errors import RobotModelError
from forkful.robots import load_robot
from forkful.robots.kinematics.chain_ik import Chain, SeedAtlas
from forkful.robots.models.utensils import default_utensil

ARMS = ["kinova_mico", "niryo_one", "niryo_one_v2", "pepper_left_arm", "ur5"]


@pytest.mark.parametrize("name", ARMS)
def test_forward_kinematics_is_pinocchios(name: str) -> None:
    robot = load_robot(name)
    utensil = default_utensil(name)
    chain = Chain.from_robot(robot, utensil)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = robot.random_configuration(rng)
        expected = robot.fk(q) @ (np.eye(4) if utensil is None else utensil)
        np.testing.assert_allclose(chain.fk(q), expected, atol=1e-12)
    assert chain.free_roll == (robot.dof < 6)
    tips = np.array([chain.fk(robot.random_configuration(rng))[:3, 3] for _ in range(500)])
    assert np.linalg.norm(tips - chain.placements[0][:3, 3], axis=1).max() <= chain.reach


@pytest.mark.parametrize("name", ARMS)
def test_solves_reachable_poses_within_the_limits(name: str) -> None:
    robot = load_robot(name)
    chain = Chain.from_robot(robot, default_utensil(name))
    rng = np.random.default_rng(5)
    converged = 0
    for _ in range(40):
        q_true = robot.random_configuration(rng)
        T = chain.fk(q_true)
        if chain.free_roll:  # any roll about the utensil will do
            T[:3, :3] = T[:3, :3] @ Rotation.from_rotvec([rng.uniform(-3, 3), 0, 0]).as_matrix()
        q, ok, _ = chain.solve(T, robot.clip(q_true + rng.normal(0, 0.3, robot.dof)))
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
        if ok:
            converged += 1
            got = chain.fk(q)
            np.testing.assert_allclose(got[:3, 3], T[:3, 3], atol=1e-6)
            if chain.free_roll:
                assert got[:3, 0] @ T[:3, 0] > 1 - 1e-10
            else:
                np.testing.assert_allclose(got[:3, :3], T[:3, :3], atol=1e-6)
    assert converged >= 38


def test_an_unreachable_pose_does_not_converge() -> None:
    chain = Chain.from_robot(load_robot("kinova_mico"))
    T = np.eye(4)
    T[0, 3] = 3.0
    _, ok, err = chain.solve(T, np.zeros(6) + 1.0)
    assert not ok and err > 1.0


def test_the_atlas_gives_seeds_that_solve_far_starts() -> None:
    robot = load_robot("pepper_left_arm")
    chain = Chain.from_robot(robot, default_utensil("pepper_left_arm"))
    atlas = SeedAtlas(chain)
    rng = np.random.default_rng(11)
    targets = np.array([chain.fk(robot.random_configuration(rng)) for _ in range(30)])
    near = atlas.near(targets, k=4)
    assert near.shape == (30, 4, 5)
    by_atlas = sum(any(chain.solve(T, s)[1] for s in seeds)
                   for T, seeds in zip(targets, near, strict=True))
    by_random = sum(any(chain.solve(T, robot.random_configuration(rng))[1] for _ in range(4))
                    for T in targets)
    assert by_atlas >= 27 and by_atlas >= by_random


def test_refuses_a_tool_that_is_not_a_rigid_transform() -> None:
    with pytest.raises(RobotModelError, match="disagrees"):  # its own check against Pinocchio
        Chain.from_robot(load_robot("ur5"), np.diag([1.0, 1.0, 1.0, 2.0]))
