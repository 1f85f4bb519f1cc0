"""The shared robot interface, through its first implementation: the PyBullet simulation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from forkful.robots import ForkfulError, load_robot
from forkful.robots.robot import RobotConfig, RobotConnectionError, make_robot, robot_types
from forkful.robots.simulation.sim_robot import SimRobot, SimRobotConfig


def test_factory_builds_by_type_and_names_the_choices() -> None:
    assert "sim" in robot_types()
    robot = make_robot(SimRobotConfig(model="niryo_one"))
    assert isinstance(robot, SimRobot) and robot.model.name == "niryo_one"

    @dataclass
    class Mystery(RobotConfig):
        type: ClassVar[str] = "mystery"

    with pytest.raises(ForkfulError, match=r"choose one of: .*sim"):
        make_robot(Mystery())


def test_calls_need_a_connection() -> None:
    robot = make_robot(SimRobotConfig(model="niryo_one"))
    assert not robot.is_connected
    with pytest.raises(RobotConnectionError, match="not connected"):
        robot.send(np.zeros(6))
    with pytest.raises(RobotConnectionError):
        robot.read_state()


def test_context_manager_connects_stops_and_disconnects() -> None:
    robot = make_robot(SimRobotConfig(model="ur5"))
    with robot as r:
        assert r.is_connected
        state = r.read_state()
        np.testing.assert_allclose(state.q, load_robot("ur5").home, atol=1e-9)
        assert state.time == 0.0 and not state.teach_mode
    assert not robot.is_connected
    robot.disconnect()  # twice is fine


def test_send_clips_to_limits_and_speed_and_returns_what_it_sent() -> None:
    config = SimRobotConfig(model="niryo_one", control_period=0.1, velocity_scale=0.5)
    with make_robot(config) as robot:
        model = robot.model
        far = model.upper + 1.0
        sent = robot.send(far)
        step = model.velocity_limits * 0.5 * 0.1
        np.testing.assert_allclose(sent, np.clip(model.home + step, model.lower, model.upper))
        for _ in range(200):
            sent = robot.send(far)
        np.testing.assert_allclose(sent, model.upper)  # never beyond the limits
    with make_robot(config) as robot:  # a fresh arm (the last one was folded into itself)
        model = robot.model
        target = model.home + np.array([0.3, -0.2, 0.2, 0.3, 0.3, 0.3])
        for _ in range(40):  # a free pose: the arm gets there and stays
            robot.send(target)
            robot.step(24)
        np.testing.assert_allclose(robot.read_state().q, target, atol=0.02)


def test_teach_mode_lets_the_hand_move_the_arm() -> None:
    with make_robot(SimRobotConfig(model="kinova_mico")) as robot:
        with pytest.raises(RuntimeError, match="teach_mode"):
            robot.guide(robot.model.home)
        robot.set_teach_mode(True)
        target = robot.model.home + 0.2
        moved = robot.guide(target)
        np.testing.assert_allclose(robot.read_state().q, moved, atol=1e-9)
        assert robot.read_state().teach_mode
        robot.set_teach_mode(False)
        robot.step(240)  # holds where the hand left it
        np.testing.assert_allclose(robot.read_state().q, moved, atol=0.02)
