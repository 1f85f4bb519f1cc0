"""The one interface every robot speaks: the PyBullet simulation and the real drivers.

Modelled on lerobot's ``Robot`` ABC: ``connect`` / ``disconnect`` / ``read_state`` /
``send`` / ``stop``, a context manager, a config dataclass per kind, and a factory
keyed by the config's ``type``. Unlike lerobot, the simulation implements the same
interface, so recording, replay and safety code cannot tell a simulated arm from a
real one.

``send`` never forwards a command unchecked. It clips the target to the joint limits
and to the distance each joint may travel in one control period at its velocity limit
(scaled), then returns what it actually sent.
"""

from __future__ import annotations

import importlib
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from types import TracebackType
from typing import Any, ClassVar

import numpy as np

from forkful.errors import ForkfulError
from forkful.robots.config_options import check_options
from forkful.robots.models.registry import load_robot
from forkful.robots.models.robot_model import RobotModel


class RobotConnectionError(ForkfulError):
    """The robot is not connected, or the connection failed."""


@dataclass
class RobotConfig:
    """What every robot needs: its model name (a ``load_robot`` name) and control limits."""

    type: ClassVar[str] = ""
    #: Allowed values of numeric options (:mod:`forkful.robots.config_options`).
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "control_period": (1e-4, 1.0), "velocity_scale": (1e-3, 1.0),
        "port": (1, 65535), "baudrate": (300, 4_000_000), "time_step": (1e-4, 0.1)}
    model: str = "ur5"
    control_period: float = 1 / 50  # [s] time between two ``send`` calls
    velocity_scale: float = 0.5  # fraction of the velocity limits ``send`` allows


@dataclass(frozen=True)
class RobotState:
    """A snapshot: time [s], joint positions [rad] and velocities [rad/s], teach mode."""

    time: float
    q: np.ndarray
    dq: np.ndarray
    teach_mode: bool = False


@dataclass(frozen=True)
class Capabilities:
    """What a robot can report and do beyond the basic interface."""

    velocities: bool = True  # read_state().dq is measured (else NaN)
    timestamps: bool = True  # read_state().time is the robot's own clock (else the host's)
    teach_mode: bool = True  # set_teach_mode(True) frees the arm for kinesthetic teaching
    streaming_hz: float = 50.0  # [Hz] the highest rate send() is meant to be called at


class Robot(ABC):
    """A robot arm behind the shared interface. Use as a context manager."""

    config_class: ClassVar[type[RobotConfig]] = RobotConfig

    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        self.model: RobotModel = load_robot(config.model)
        self._last_sent: np.ndarray | None = None

    # -- what each kind implements --------------------------------------------------
    @property
    @abstractmethod
    def is_connected(self) -> bool: ...

    @abstractmethod
    def connect(self) -> None:
        """Open the connection (start the simulation, open the port)."""

    @abstractmethod
    def disconnect(self) -> None:
        """Close the connection; safe to call twice."""

    @abstractmethod
    def read_state(self) -> RobotState:
        """The current joint state."""

    @abstractmethod
    def _command(self, q: np.ndarray) -> None:
        """Command joint positions [rad] that ``send`` has already made safe."""

    @abstractmethod
    def stop(self) -> None:
        """Hold still where the arm is now."""

    @abstractmethod
    def set_teach_mode(self, enabled: bool) -> None:
        """Let a person move the arm by hand (motors compliant) or take control back."""

    @property
    def last_command(self) -> np.ndarray | None:
        """What ``send`` last commanded [rad] (None before the first, or after a stop)."""
        return self._last_sent

    @property
    def capabilities(self) -> Capabilities:
        """What this kind of robot reports and supports (defaults: everything, 50 Hz)."""
        return Capabilities(streaming_hz=1.0 / self.config.control_period)

    def clock(self) -> float:
        """The time the safety layer's watchdog and overrun limit go by [s]: the wall clock
        for a real arm. A simulation answers with its own clock, so a busy machine that
        slows the simulation down never looks like a stalled controller."""
        return time.monotonic()

    # -- shared behaviour -------------------------------------------------------------
    def _require_connection(self) -> None:
        if not self.is_connected:
            raise RobotConnectionError(f"{type(self).__name__} ({self.config.model}) is not "
                                       "connected; call connect() or use it in a with-block")

    def safe_target(self, q: np.ndarray) -> np.ndarray:
        """``q`` [rad] clipped to the joint limits and to one period's travel at the
        scaled velocity limits from the last command (or the current state)."""
        q = self.model.clip(np.asarray(q, dtype=float))
        previous = self._last_sent if self._last_sent is not None else self.read_state().q
        reach = self.model.velocity_limits * self.config.velocity_scale * self.config.control_period
        return np.clip(q, previous - reach, previous + reach)

    def send(self, q: np.ndarray) -> np.ndarray:
        """Command joint positions [rad]; returns what was actually sent after clipping."""
        self._require_connection()
        target = self.safe_target(q)
        self._command(target)
        self._last_sent = target
        return target

    def __enter__(self) -> Robot:
        self.connect()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            if self.is_connected:
                self.stop()
        finally:
            self.disconnect()


_KINDS: dict[str, type[Robot]] = {}
#: Kinds whose module is imported when one is first configured or made: the simulation loads
#: PyBullet, which a process that only teaches (an API replica) never needs.
_ON_FIRST_USE: dict[str, str] = {"sim": "forkful.robots.simulation.sim_robot"}


def register(cls: type[Robot]) -> type[Robot]:
    """Class decorator: make ``cls`` buildable by :func:`make_robot` under its config type."""
    kind = cls.config_class.type
    if not kind:
        raise ForkfulError(f"{cls.__name__}.config_class needs a type name")
    _KINDS[kind] = cls
    return cls


def robot_types() -> list[str]:
    """The registered kinds (``sim`` and the drivers), sorted."""
    import forkful.robots.drivers  # noqa: F401 - registers the real-arm drivers

    return sorted(set(_KINDS) | set(_ON_FIRST_USE))


def _robot_class(kind: str) -> type[Robot] | None:
    """The class of ``kind``, importing its module on first use; None if unknown."""
    if kind not in _KINDS and kind in _ON_FIRST_USE:
        importlib.import_module(_ON_FIRST_USE[kind])  # registers it
    return _KINDS.get(kind)


def make_config(kind: str, model: str, /, **options: Any) -> RobotConfig:
    """The config of kind ``kind`` for ``model``; errors name the valid kinds and options."""
    kinds = robot_types()
    robot_class = _robot_class(kind)
    if robot_class is None:
        raise ForkfulError(f"unknown robot type {kind!r}; choose one of: {', '.join(kinds)}")
    config_class = robot_class.config_class
    check_options(config_class, options)
    try:
        return config_class(model=model, **options)
    except TypeError as exc:
        raise ForkfulError(f"bad {kind} options: {exc}") from None


def make_robot(config: RobotConfig) -> Robot:
    """The robot for ``config``, by its ``type``; the error names the valid kinds."""
    kinds = robot_types()
    robot_class = _robot_class(config.type)
    if robot_class is None:
        raise ForkfulError(f"unknown robot type {config.type!r}; choose one of: "
                           f"{', '.join(kinds)}")
    return robot_class(config)
