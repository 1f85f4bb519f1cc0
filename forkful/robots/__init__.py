"""Robots: models (URDF + Pinocchio kinematics), the PyBullet world, the robot interface."""

from forkful.errors import ForkfulError, RobotModelError, UnknownRobotError
from forkful.robots.models.registry import load_robot, robot_names, robot_spec
from forkful.robots.models.robot_model import RobotModel

__all__ = [
    "ForkfulError",
    "RobotModel",
    "RobotModelError",
    "UnknownRobotError",
    "load_robot",
    "robot_names",
    "robot_spec",
]
