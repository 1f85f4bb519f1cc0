"""What a δ-step of the smoothing computes before its λ search, kept for the next step.

A session's steps smooth one demonstration again and again under the same weights
(they change only when the teacher marks where a motion failed): the spline's banded
matrices, the demonstration's columns, their second differences and the least-squares
line are the same each time. Made again at every label they cost about 90 µs of a
0.9 ms step (2000 × 5 samples, measured alone). :class:`StepCache` keeps them for a few
demonstrations, least recently used first out.

Only arrays nothing can change are kept by (read-only, and every array they are views
of too): a :class:`~forkful.teaching.trajectory.Trajectory`'s times and positions cannot
change in place, so an entry found for them, with equal weights, is theirs. Anything
else is computed afresh.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, TypeVar

import numpy as np

T = TypeVar("T")


def _frozen(a: object) -> bool:
    """Whether ``a`` is an array nothing can change: read-only, and so is every array it
    is a view of, down to memory of its own or an immutable ``bytes``."""
    if not isinstance(a, np.ndarray):
        return False
    base: object = a
    while isinstance(base, np.ndarray):
        if base.flags.writeable:
            return False
        base = base.base
    return base is None or isinstance(base, bytes)


class StepCache(Generic[T]):
    """At most ``size`` values, each made by ``make(times, values, weights)`` and found
    again for the same read-only ``times`` and ``values`` and equal ``weights``."""

    def __init__(self, size: int = 8) -> None:
        self.size = size
        self._items: OrderedDict[tuple[int, int], tuple[np.ndarray, np.ndarray,
                                                         np.ndarray | None, T]] = OrderedDict()
        self._lock = threading.Lock()
        self.made = 0  # values made (for tests)

    def get(self, times: np.ndarray, values: np.ndarray, weights: np.ndarray | None,
            make: Callable[[np.ndarray, np.ndarray, np.ndarray | None], T]) -> T:
        if not (_frozen(times) and _frozen(values)):
            return make(times, values, weights)
        key = (id(times), id(values))  # (the entry holds both: their ids stay theirs)
        with self._lock:
            entry = self._items.get(key)
            if entry is not None and _same(entry[2], weights):
                self._items.move_to_end(key)
                return entry[3]
        value = make(times, values, weights)
        kept = None if weights is None else np.array(weights, dtype=float)
        with self._lock:
            self.made += 1
            self._items[key] = (times, values, kept, value)
            self._items.move_to_end(key)
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        return value


def _same(kept: np.ndarray | None, weights: np.ndarray | None) -> bool:
    if kept is None or weights is None:
        return kept is None and weights is None
    w = np.asarray(weights)
    return w.shape == kept.shape and bool(np.array_equal(w, kept))
