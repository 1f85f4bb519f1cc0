"""Optional libraries of the drivers, imported on demand with an error that says what
to install."""

from __future__ import annotations

import importlib
from types import ModuleType

from forkful.robots.robot import RobotConnectionError


class MissingExtraError(RobotConnectionError):
    """A driver's optional library is not installed."""


def require(module: str, extra: str, package: str | None = None) -> ModuleType:
    """Import ``module``, or raise naming the extra: ``pip install 'forkful[extra]'``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtraError(
            f"this driver needs the Python package {package or module!r} ({exc}); install "
            f"it with: pip install 'forkful[{extra}]'") from None
