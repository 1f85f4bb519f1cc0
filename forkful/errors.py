"""Forkful's one error hierarchy, the lowest floor of the package.

Every error Forkful raises on purpose derives from :class:`ForkfulError`, so a caller
(the CLI, the REST API) can catch one type and show its message. The robot errors
(unknown robot, model, motion) and those of teaching, storage and the service
(trajectory, smoothing, not found, conflict, tokens, rate limits) are its subclasses.
"""

from __future__ import annotations

__all__ = [
    "AuthenticationError",
    "BagTooLargeError",
    "ConflictError",
    "ForkfulError",
    "InputTooLargeError",
    "MotionAbortedError",
    "MotionConflictError",
    "MotionError",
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


class ForkfulError(Exception):
    """Base of every error Forkful raises on purpose. The message is meant for a person."""


class UnknownRobotError(ForkfulError, KeyError):
    """A robot name that is not in the registry. The message lists the valid names."""

    def __init__(self, name: object, valid: list[str]) -> None:
        self.name = name
        self.valid = list(valid)
        super().__init__(f"unknown robot {name!r}; choose one of: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would otherwise quote the whole message
        return str(self.args[0])


class RobotModelError(ForkfulError):
    """A robot model could not be built or used (missing file, wrong joint count...)."""


class MotionError(ForkfulError):
    """A motion on a robot was refused or ended early; the message says why."""


class MotionConflictError(MotionError):
    """A second motion was started while one runs (one motion at a time)."""


class MotionAbortedError(MotionError):
    """The running motion was stopped: by a person, the watchdog, or an overrun."""


class TrajectoryError(ForkfulError, ValueError):
    """A trajectory's content is invalid (NaN, non-increasing times, too few samples...)."""


class TrajectoryFormatError(TrajectoryError):
    """A trajectory file or payload could not be parsed. The message names the format."""


class InputTooLargeError(ForkfulError):
    """An input that would take more than its bound to read: pixels, messages, inflated
    bytes, memory (HTTP 413). The message names the bound."""


class BagTooLargeError(TrajectoryFormatError, InputTooLargeError):
    """A bag or MCAP file past a bound: a chunk inflating beyond what it declares or
    beyond the chunk limit, more messages on a topic than the limit (HTTP 413)."""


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
