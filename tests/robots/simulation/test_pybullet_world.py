from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from forkful.robots import ForkfulError, load_robot
from forkful.robots.simulation.pybullet_world import PyBulletWorld


def test_world_closes_its_client() -> None:
    with PyBulletWorld() as world:
        client = world.client
        assert pb.isConnected(physicsClientId=client)
        world.add_robot(load_robot("niryo_one"))
    assert not pb.isConnected(physicsClientId=client)
    world.close()  # idempotent


def test_robot_starts_at_home_and_reports_links() -> None:
    robot = load_robot("kinova_mico")
    with PyBulletWorld() as world:
        arm = world.add_robot(robot)
        np.testing.assert_allclose(arm.joint_positions(), robot.home, atol=1e-12)
        with pytest.raises(ForkfulError, match="no link 'gripper'"):
            arm.link_pose("gripper")
