"""Errors raised by the server layer: trajectories, the PSPS engine, storage.

All derive from :class:`robots.errors.ForkfulError`.
"""

from __future__ import annotations

from robots.errors import ForkfulError, RobotModelError, UnknownRobotError

__all__ = [
    "ForkfulError",
    "RobotModelError",
    "SmoothingError",
    "TrajectoryError",
    "TrajectoryFormatError",
    "UnknownRobotError",
]


class TrajectoryError(ForkfulError, ValueError):
    """A trajectory's content is invalid (NaN, non-increasing times, too few samples...)."""


class TrajectoryFormatError(TrajectoryError):
    """A trajectory file or payload could not be parsed. The message names the format."""


class SmoothingError(ForkfulError, ValueError):
    """The exact PSPS smoothing step was given inputs it cannot solve."""
