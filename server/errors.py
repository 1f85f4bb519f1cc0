"""Errors raised by the server layer: trajectories, the PSPS engine, storage.

All derive from :class:`forkful.robots.errors.ForkfulError`.
"""

from __future__ import annotations

from forkful.robots.errors import ForkfulError, RobotModelError, UnknownRobotError

__all__ = [
    "AuthenticationError",
    "ConflictError",
    "ForkfulError",
    "NotFoundError",
    "PermissionDeniedError",
    "RateLimitedError",
    "RobotModelError",
    "ServerBusyError",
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


class NotFoundError(ForkfulError, LookupError):
    """The named demonstration, session, proposal or token does not exist (HTTP 404)."""


class ConflictError(ForkfulError):
    """The request contradicts what is already recorded (HTTP 409): a different label for a
    labelled proposal, a label for a proposal that is not current, a finished session."""


class AuthenticationError(ForkfulError):
    """No token, an unknown, revoked or expired token (HTTP 401)."""


class PermissionDeniedError(ForkfulError):
    """A valid token without the right to do this (HTTP 403)."""


class RateLimitedError(ForkfulError):
    """Too many requests of one kind: failed tokens, event streams, jobs (HTTP 429)."""

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


class ServerBusyError(ForkfulError):
    """Too much heavy work is already queued (HTTP 503, with Retry-After)."""

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s
