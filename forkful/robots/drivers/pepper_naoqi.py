"""Pepper's left arm over NAOqi, with the ``qi`` library (``pip install 'forkful[pepper]'``).

- ``send`` is ``ALMotion.setAngles`` on the left-arm joints, at ``speed_fraction`` of
  the maximum speed (non-blocking; NAOqi interpolates).
- ``read_state`` is ``ALMotion.getAngles(names, True)``: the joint sensors.
- ``set_teach_mode(True)`` turns the arm's stiffness off for kinesthetic teaching. It
  warns first, by a Python warning, the ``on_warning`` callback and Pepper's own voice,
  then waits ``warning_s`` so someone can hold the arm before it goes limp.
- ``stop`` re-sends the sensed angles at full stiffness, which holds the arm.

Tested here: the calls and their order, against a stand-in for ``ALMotion``. With
``FORKFUL_PEPPER_HOST`` set, the integration tests run against that robot.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from forkful.robots.drivers.extras import require
from forkful.robots.robot import (
    Capabilities,
    Robot,
    RobotConfig,
    RobotConnectionError,
    RobotState,
    register,
)

CHAIN = "LArm"
TEACH_WARNING = "Pepper's left arm goes limp for teaching: hold it now"


@dataclass
class PepperConfig(RobotConfig):
    type: ClassVar[str] = "pepper_naoqi"
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "speed_fraction": (1e-3, 1.0), "warning_s": (0.0, 60.0)}
    model: str = "pepper_left_arm"
    host: str = "pepper.local"
    port: int = 9559
    control_period: float = 0.05  # [s]
    speed_fraction: float = 0.2  # of each joint's maximum speed, 0..1
    warning_s: float = 2.0  # [s] between the warning and the stiffness going off


@register
class PepperRobot(Robot):
    config_class = PepperConfig
    config: PepperConfig

    def __init__(self, config: PepperConfig, motion: Any = None, speech: Any = None,
                 on_warning: Callable[[str], None] | None = None) -> None:
        """``motion``/``speech``: ALMotion/ALTextToSpeech stand-ins (tests)."""
        super().__init__(config)
        if not 0 < config.speed_fraction <= 1:
            raise RobotConnectionError(f"speed_fraction is a share of the maximum speed in "
                                       f"(0, 1], got {config.speed_fraction}")
        self._given = (motion, speech)
        self.motion: Any = None
        self.speech: Any = None
        self.session: Any = None
        self.on_warning = on_warning
        self.teach_mode = False

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(velocities=False, timestamps=False, teach_mode=True,
                            streaming_hz=1.0 / self.config.control_period)

    @property
    def is_connected(self) -> bool:
        return self.motion is not None

    def connect(self) -> None:
        if self.motion is not None:
            return
        if self._given[0] is not None:
            self.motion, self.speech = self._given
        else:
            qi = require("qi", "pepper")
            self.session = qi.Session()
            url = f"tcp://{self.config.host}:{self.config.port}"
            try:
                self.session.connect(url)
            except RuntimeError as exc:
                raise RobotConnectionError(f"cannot reach Pepper at {url}: {exc}") from None
            self.motion = self.session.service("ALMotion")
            self.speech = self.session.service("ALTextToSpeech")
        self.motion.setStiffnesses(CHAIN, 1.0)

    def disconnect(self) -> None:
        if self.session is not None:
            self.session.close()
        self.motion = self.speech = self.session = None

    def read_state(self) -> RobotState:
        self._require_connection()
        q = np.asarray(self.motion.getAngles(self.model.joint_names, True), dtype=float)
        return RobotState(time.monotonic(), q, np.full(self.model.dof, np.nan), self.teach_mode)

    def _command(self, q: np.ndarray) -> None:
        if self.teach_mode:
            return  # limp: a person moves the arm
        self.motion.setAngles(self.model.joint_names, [float(v) for v in q],
                              self.config.speed_fraction)

    def stop(self) -> None:
        self._require_connection()
        q = self.motion.getAngles(self.model.joint_names, True)
        self.motion.setStiffnesses(CHAIN, 1.0)
        self.teach_mode = False
        self.motion.setAngles(self.model.joint_names, list(q), 1.0)
        self._last_sent = None

    def set_teach_mode(self, enabled: bool) -> None:
        self._require_connection()
        if enabled and not self.teach_mode:
            warnings.warn(TEACH_WARNING, stacklevel=2)
            if self.on_warning is not None:
                self.on_warning(TEACH_WARNING)
            if self.speech is not None:
                self.speech.say("I will relax my left arm. Please hold it.")
            time.sleep(self.config.warning_s)
            self.motion.setStiffnesses(CHAIN, 0.0)
        elif not enabled and self.teach_mode:
            q = self.motion.getAngles(self.model.joint_names, True)
            self.motion.setAngles(self.model.joint_names, list(q), 1.0)  # hold, then stiffen
            self.motion.setStiffnesses(CHAIN, 1.0)
        self.teach_mode = enabled
        self._last_sent = None
