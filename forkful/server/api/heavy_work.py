"""A bounded pool for heavy request work (perception), apart from everything else.

Decoding images, segmenting them and registering depth clouds take from milliseconds
to seconds of CPU. Run on the event loop, one such request froze every route, STOP
included; run in the request threads, a burst of them would queue the rest. Here they
run in their own threads, at most ``PARALLEL`` at once and ``QUEUED`` waiting; past
that a request is refused at once with 503 and ``Retry-After``, instead of piling up.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TypeVar

import anyio
import anyio.to_thread

from forkful.errors import ServerBusyError

T = TypeVar("T")
PARALLEL = 2  # heavy requests computing at once (the machines have 2 cores)
QUEUED = 8  # heavy requests waiting for a place, beyond those


class HeavyWork:
    """Runs blocking functions off the event loop, bounded as the module says."""

    def __init__(self, parallel: int = PARALLEL, queued: int = QUEUED) -> None:
        self.capacity = parallel + queued
        self._limiter: anyio.CapacityLimiter | None = None
        self._parallel = parallel
        self._admitted = 0
        self._guard = threading.Lock()

    async def run(self, fn: Callable[..., T], *args: object) -> T:
        with self._guard:
            if self._admitted >= self.capacity:
                raise ServerBusyError("the server is busy with other image and point-cloud "
                                      "work; try again in a few seconds", retry_after_s=2)
            self._admitted += 1
        try:
            if self._limiter is None:  # made inside the loop that uses it
                self._limiter = anyio.CapacityLimiter(self._parallel)
            return await anyio.to_thread.run_sync(fn, *args, limiter=self._limiter)
        finally:
            with self._guard:
                self._admitted -= 1
