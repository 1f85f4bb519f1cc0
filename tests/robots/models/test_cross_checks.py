"""Kinematics cross-checks: Pinocchio against PyBullet, ur_analytic_ik and a real recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import ur_analytic_ik

from forkful.robots import load_robot, robot_names
from forkful.robots.simulation.pybullet_world import PyBulletWorld
from forkful.robots.transforms import pose_to_matrix, xyzw_to_wxyz


@pytest.mark.parametrize("name", robot_names())
def test_pinocchio_fk_equals_pybullet_fk(name: str) -> None:
    robot = load_robot(name)
    rng = np.random.default_rng(2024)
    worst_pos = worst_rot = 0.0
    with PyBulletWorld() as world:
        arm = world.add_robot(robot)
        for _ in range(200):
            q = robot.random_configuration(rng)
            arm.reset(q)
            np.testing.assert_allclose(arm.joint_positions(), q, atol=1e-12)
            T_pb, T_pin = arm.tool_pose(), robot.fk(q)
            worst_pos = max(worst_pos, float(np.linalg.norm(T_pb[:3, 3] - T_pin[:3, 3])))
            worst_rot = max(worst_rot, float(np.abs(T_pb[:3, :3] - T_pin[:3, :3]).max()))
    assert worst_pos <= 1e-6, f"{name}: PyBullet and Pinocchio differ by {worst_pos} m"
    assert worst_rot <= 1e-5  # PyBullet stores link frames in float32


def test_ur5_pinocchio_equals_ur_analytic_ik() -> None:
    """Pinocchio's world is base_link; UR's ``base`` is base_link turned by pi about z."""
    robot = load_robot("ur5")
    flip = np.diag([-1.0, -1.0, 1.0, 1.0])
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = robot.random_configuration(rng)
        T_ur = np.asarray(ur_analytic_ik.ur5.forward_kinematics(*q))
        np.testing.assert_allclose(robot.fk(q), flip @ T_ur, atol=1e-9)
    # And the analytic IK of a Pinocchio pose brings back a configuration with that pose.
    q = np.array([0.3, -1.2, 1.4, -1.7, -1.5, 0.4])
    solutions = ur_analytic_ik.ur5.inverse_kinematics(flip @ robot.fk(q))
    assert len(solutions) > 0
    for sol in solutions:
        np.testing.assert_allclose(robot.fk(np.asarray(sol).ravel()), robot.fk(q), atol=1e-8)


def _load(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",")


def test_niryo_fk_reproduces_the_recorded_spoon_poses(shared_data: Path) -> None:
    """FK of scoop_yogurt.txt matches scoop_yogurt_poses.txt as the data README says."""
    folder = shared_data / "demonstrations" / "niryo_one"
    joints = _load(folder / "scoop_yogurt.txt")
    poses = _load(folder / "scoop_yogurt_poses.txt")
    robot = load_robot("niryo_one")
    T = np.array([robot.fk(q) for q in joints[:, 1:]])
    recorded = pose_to_matrix(poses[:, 1:4], xyzw_to_wxyz(poses[:, 4:8]))
    np.testing.assert_allclose(T[:, :3, :3], recorded[:, :3, :3], atol=1e-8)
    offset = (recorded[:, :3, 3] - T[:, :3, 3]).mean(axis=0)
    # The recording's base frame sits 5.7 mm lower; x and y within a millimetre.
    np.testing.assert_allclose(offset, [-0.0007, 0.0002, -0.0057], atol=0.0005)
    residual = recorded[:, :3, 3] - T[:, :3, 3] - offset
    assert np.linalg.norm(residual, axis=1).max() < 0.0015
