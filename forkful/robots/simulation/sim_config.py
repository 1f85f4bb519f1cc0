"""The simulated arm's settings: the ``sim`` kind of :func:`forkful.robots.robot.make_config`.

Its own module so a process can name a simulation (the API builds one per feeding or
plating run) without loading PyBullet until the arm is made
(:mod:`forkful.robots.simulation.sim_robot`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from forkful.robots.robot import RobotConfig


@dataclass
class SimRobotConfig(RobotConfig):
    type: ClassVar[str] = "sim"
    time_step: float = 1 / 240  # [s] physics step
    control_period: float = 1 / 240  # [s] one command per physics step
    velocity_scale: float = 1.0
    with_scene: bool = True  # the table, bowl and plate of the model's layout
