"""The ROS-bridge driver against a rosbridge-protocol WebSocket peer (a MICO's joints)."""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest
from manual_clock import near, until
from rosbridge_peer import RosbridgePeer
from server_process import free_port

from forkful.robots.drivers.ros_bridge import RosBridgeConfig, RosBridgeRobot
from forkful.robots.robot import RobotConnectionError, make_robot

ROS_NAMES = [f"m1n6s200_joint_{i}" for i in range(1, 7)]  # as kinova-ros names them


@pytest.fixture
def ros() -> Iterator[tuple[RosbridgePeer, RosBridgeRobot]]:
    pytest.importorskip("roslibpy", reason="the [ros] extra (roslibpy) is not installed")
    peer = RosbridgePeer(ROS_NAMES).start()
    robot = make_robot(RosBridgeConfig(port=peer.port, ros_joint_names=ROS_NAMES,
                                       teach_service="/arm/free_drive", velocity_scale=1.0))
    assert isinstance(robot, RosBridgeRobot)
    robot.connect()
    yield peer, robot
    robot.disconnect()
    peer.stop()


def test_joint_states_are_read_in_the_model_order(ros) -> None:
    peer, robot = ros
    peer._to = np.arange(6) * 0.1  # the arm stands somewhere
    until(lambda: near(robot.read_state().q, np.arange(6) * 0.1, 1e-12), "its joint states")
    state = robot.read_state()
    np.testing.assert_allclose(state.q, np.arange(6) * 0.1)
    assert state.time > 1e9  # the ROS stamp (epoch seconds)
    assert any(m["op"] == "subscribe" and m["topic"] == "/joint_states" for m in peer.received)


def test_send_publishes_a_trajectory_goal_and_the_arm_follows(ros) -> None:
    peer, robot = ros
    target = np.array([0.2, 1.0, 1.5, -0.3, 0.4, 0.0])
    for _ in range(60):
        robot.send(target)
        time.sleep(robot.config.control_period / 2)  # the control loop's pace, not asserted
    until(lambda: near(robot.read_state().q, target, 1e-6), "the arm at the goal")
    goal = peer.trajectories[-1]
    assert goal["joint_names"] == ROS_NAMES and len(goal["points"]) == 1
    np.testing.assert_allclose(robot.read_state().q, target, atol=1e-6)


def test_stop_sends_an_empty_trajectory_and_the_arm_holds(ros) -> None:
    peer, robot = ros
    robot.send(np.full(6, 0.01))
    robot.stop()
    until(lambda: bool(peer.trajectories) and peer.trajectories[-1]["points"] == [],
          "the empty trajectory")
    held = peer._to.copy()  # where the arm holds
    until(lambda: near(robot.read_state().q, held, 1e-9), "the held joints read")
    time.sleep(0.15)  # and they stay (a busy machine only makes this check weaker)
    np.testing.assert_allclose(robot.read_state().q, held, atol=1e-9)


def test_teach_mode_calls_the_free_drive_service(ros) -> None:
    peer, robot = ros
    robot.set_teach_mode(True)
    assert peer.free_drive and robot.read_state().teach_mode
    robot.set_teach_mode(False)
    assert not peer.free_drive


def test_no_bridge_is_a_clear_error() -> None:
    pytest.importorskip("roslibpy", reason="the [ros] extra (roslibpy) is not installed")
    robot = RosBridgeRobot(RosBridgeConfig(port=free_port(), timeout=1.0))
    with pytest.raises(RobotConnectionError, match="cannot reach rosbridge at ws://localhost"):
        robot.connect()
