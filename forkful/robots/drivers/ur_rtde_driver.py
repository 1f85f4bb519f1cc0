"""The UR5 (CB3) over RTDE, with the ``ur_rtde`` library (``pip install 'forkful[ur]'``).

- ``send`` streams ``servoJ`` at the controller's 125 Hz: each call is one period
  (``dt`` = 1/125 s), with the look-ahead time and gain of the config.
- ``set_teach_mode`` is ``teachMode`` / ``endTeachMode`` (free-drive), for kinesthetic
  recording.
- A protective stop, an emergency stop, or any safety mode other than normal stops
  our side too. ``send`` then refuses with the robot's reason, until the robot is
  back in normal mode.

The joint order and zero of Forkful's ``ur5`` model are the controller's. ``signs``
and ``offsets`` exist for arms mounted or calibrated differently: robot joint =
sign × model joint + offset. Tested here: the mapping and the safety handling, against
a stand-in for the two RTDE interfaces. With ``FORKFUL_UR_HOST`` set, the
integration tests run against that robot or URSim.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field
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

SAFETY_NORMAL = 1  # ur_rtde getSafetyMode(): 1 NORMAL, 2 REDUCED, 3 PROTECTIVE_STOP, ...
SAFETY_NAMES = {1: "normal", 2: "reduced", 3: "protective stop", 4: "recovery",
                5: "safeguard stop", 6: "system emergency stop", 7: "robot emergency stop",
                8: "violation", 9: "fault"}


class RobotSafetyStop(RobotConnectionError):
    """The robot's own safety system stopped it."""


@dataclass
class URRTDEConfig(RobotConfig):
    type: ClassVar[str] = "ur_rtde"
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "lookahead_time": (0.03, 0.2), "gain": (100.0, 2000.0)}
    model: str = "ur5"
    host: str = "192.168.1.10"
    control_period: float = 1 / 125  # [s] CB3 servo rate
    lookahead_time: float = 0.1  # [s] servoJ smoothing, 0.03..0.2
    gain: float = 300.0  # servoJ proportional gain, 100..2000
    signs: list[float] = field(default_factory=lambda: [1.0] * 6)
    offsets: list[float] = field(default_factory=lambda: [0.0] * 6)  # [rad]


@register
class URRTDERobot(Robot):
    config_class = URRTDEConfig
    config: URRTDEConfig

    def __init__(self, config: URRTDEConfig, interfaces: tuple[Any, Any] | None = None) -> None:
        """``interfaces``: (control, receive) objects to use instead of ur_rtde's (tests)."""
        super().__init__(config)
        self._given = interfaces
        self.control: Any = None
        self.receive: Any = None
        self.teach_mode = False
        self.fault = ""
        self._signs = np.asarray(config.signs, dtype=float)
        self._offsets = np.asarray(config.offsets, dtype=float)

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(velocities=True, timestamps=True, teach_mode=True,
                            streaming_hz=1.0 / self.config.control_period)

    @property
    def is_connected(self) -> bool:
        return self.control is not None

    def connect(self) -> None:
        if self.control is not None:
            return
        if self._given is not None:
            self.control, self.receive = self._given
            return
        control = require("rtde_control", "ur", "ur_rtde")
        receive = require("rtde_receive", "ur", "ur_rtde")
        hz = 1.0 / self.config.control_period
        try:
            self.receive = receive.RTDEReceiveInterface(self.config.host, hz)
            self.control = control.RTDEControlInterface(self.config.host, hz)
        except RuntimeError as exc:
            raise RobotConnectionError(f"cannot reach the UR5 at {self.config.host} over "
                                       f"RTDE: {exc}") from None

    def disconnect(self) -> None:
        if self.control is not None:
            for interface in (self.control, self.receive):
                with contextlib.suppress(RuntimeError):
                    interface.disconnect()
        self.control = self.receive = None

    # -- mapping ----------------------------------------------------------------------
    def to_robot(self, q: np.ndarray) -> list[float]:
        """Model joints [rad] -> the controller's joints [rad]."""
        return (self._signs * np.asarray(q, dtype=float) + self._offsets).tolist()

    def from_robot(self, q: list[float]) -> np.ndarray:
        return (np.asarray(q, dtype=float) - self._offsets) / self._signs

    # -- safety -----------------------------------------------------------------------
    def check_safety(self) -> None:
        """Raise (and stop our side) when the robot's safety system has stopped it."""
        mode = int(self.receive.getSafetyMode())
        stopped = bool(self.receive.isProtectiveStopped()) or bool(
            self.receive.isEmergencyStopped())
        if mode == SAFETY_NORMAL and not stopped:
            self.fault = ""
            return
        self.fault = f"the UR5 reports {SAFETY_NAMES.get(mode, f'safety mode {mode}')}"
        with contextlib.suppress(RuntimeError):
            self.control.servoStop(2.0)
        self._last_sent = None
        raise RobotSafetyStop(f"{self.fault}: stopped; clear it on the teach pendant")

    # -- the interface ----------------------------------------------------------------
    def read_state(self) -> RobotState:
        self._require_connection()
        return RobotState(float(self.receive.getTimestamp()),
                          self.from_robot(self.receive.getActualQ()),
                          np.asarray(self.receive.getActualQd(), dtype=float) / self._signs,
                          self.teach_mode)

    def _command(self, q: np.ndarray) -> None:
        self.check_safety()
        start = self.control.initPeriod()
        self.control.servoJ(self.to_robot(q), 0.0, 0.0, self.config.control_period,
                            self.config.lookahead_time, self.config.gain)
        self.control.waitPeriod(start)

    def stop(self) -> None:
        self._require_connection()
        self.control.servoStop(2.0)  # [rad/s²] deceleration
        self._last_sent = None

    def set_teach_mode(self, enabled: bool) -> None:
        self._require_connection()
        if enabled:
            self.check_safety()
            self.control.teachMode()
        else:
            self.control.endTeachMode()
            time.sleep(self.config.control_period)
        self.teach_mode = enabled
        self._last_sent = None
