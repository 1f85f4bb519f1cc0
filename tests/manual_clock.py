"""A clock a test moves by hand, a wait for a condition and a test of joints being near,
for code whose threads go by a clock (the safety layer's watchdog, the drivers): what such
a test asserts then holds however busy the machine is, because no time passes between
the test's own steps and nothing is asserted about how long a wait took."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

#: How long a wait for something that must happen may take [s] (wall time: a busy
#: machine only makes the wait longer, never the assertion false).
WAIT_S = 30.0


class ManualClock:
    """Seconds that pass only when :meth:`advance` says so (thread-safe)."""

    def __init__(self, start: float = 1000.0) -> None:
        self._now = start
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            return self._now

    def advance(self, seconds: float) -> float:
        """Move on by ``seconds`` [s]; returns the new time."""
        with self._lock:
            self._now += seconds
            return self._now


def until(condition: Callable[[], bool], what: str, timeout_s: float = WAIT_S,
          every_s: float = 0.002) -> None:
    """Wait until ``condition()`` holds; fail naming ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {timeout_s:g} s")
        time.sleep(every_s)


def near(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    """Whether every element of ``a`` is within ``atol`` of ``b``'s (a condition for
    :func:`until` that implies ``np.testing.assert_allclose(a, b, atol=atol)``)."""
    return bool(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)).max() <= atol)
