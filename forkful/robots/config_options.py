"""Check a robot config's options before they reach a driver: names, types, ranges.

Options arrive from people and programs (the API's ``connect``, the CLI). A wrong one
must be a clear error naming what is allowed, never a crash inside a driver thread:
``control_period: "abc"`` or ``0`` used to take a server thread down. Each option
must be one of the config's fields (``model`` is fixed by the robot chosen), of the
field's type (an int is a float; a bool is neither), finite, and within the field's
range: the config class's ``RANGES`` where it names the field, else ``DEFAULT_RANGE``.
"""

from __future__ import annotations

import math
import types
import typing
from dataclasses import fields
from typing import Any

from forkful.errors import ForkfulError

DEFAULT_RANGE = (1e-6, 3600.0)  # any other number: a positive duration or rate
MAX_TEXT = 1000  # [characters] a host, a port path, a topic
MAX_ITEM = 1000.0  # largest number in a list option (signs, offsets [rad])


def _ranges(config_class: type) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for cls in reversed(config_class.__mro__):
        out.update(getattr(cls, "RANGES", {}))
    return out


def _type_ok(value: Any, hint: Any) -> bool:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_type_ok(value, h) for h in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if origin in (list, tuple):
        (item, *_) = typing.get_args(hint) or (Any,)
        return isinstance(value, list | tuple) and len(value) <= 100 and all(
            _type_ok(v, item) for v in value)
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str) and len(value) <= MAX_TEXT and "\x00" not in value
    return hint is Any


def check_options(config_class: type, options: dict[str, Any]) -> None:
    """Raise :class:`ForkfulError` naming the problem unless every option is valid."""
    kind = getattr(config_class, "type", "") or config_class.__name__
    hints = typing.get_type_hints(config_class)
    valid = sorted(f.name for f in fields(config_class) if f.name != "model")
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ForkfulError(f"{kind} has no option {', '.join(map(repr, unknown))}; its "
                           f"options are: {', '.join(valid)}")
    ranges = _ranges(config_class)
    for name, value in options.items():
        hint = hints[name]
        if not _type_ok(value, hint):
            shown = getattr(hint, "__name__", str(hint))
            raise ForkfulError(f"{kind} option {name!r} must be of type {shown}, "
                               f"got {value!r:.60}")
        items = value if isinstance(value, list | tuple) else []
        for v in items:
            if isinstance(v, int | float) and not (math.isfinite(v) and abs(v) <= MAX_ITEM):
                raise ForkfulError(f"{kind} option {name!r}: every number must be finite "
                                   f"and within ±{MAX_ITEM:g}, got {v:g}")
        if isinstance(value, int | float) and not isinstance(value, bool):
            lo, hi = ranges.get(name, DEFAULT_RANGE)
            if not math.isfinite(value) or not lo <= value <= hi:
                raise ForkfulError(f"{kind} option {name!r} must lie in [{lo:g}, {hi:g}], "
                                   f"got {value:g}")
