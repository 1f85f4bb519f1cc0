"""The project's error hierarchy.

Every error Forkful raises on purpose derives from :class:`ForkfulError`, so a caller
(the CLI, the REST API) can catch one type and show its message. The base lives in
``robots`` because that is the lowest layer; ``server`` and ``web`` import it from
here (or through :mod:`forkful.server.errors`).
"""

from __future__ import annotations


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
