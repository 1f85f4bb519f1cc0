"""A bounded pool for heavy request work (perception, dataset files), apart from the rest.

Decoding images, segmenting them and registering depth clouds take from milliseconds
to seconds of CPU. Run on the event loop, one such request froze every route, STOP
included; run in the request threads, a burst of them would queue the rest. Here at
most ``PARALLEL`` run at once and ``QUEUED`` wait; past that a request is refused at
once with 503 and ``Retry-After``, instead of piling up.

Two ways to run: :meth:`HeavyWork.run` in threads of this process, for work that needs
its services (a dataset file from the store); :meth:`HeavyWork.run_apart` in worker
processes, for pure work on plain data (images, clouds, scores). numpy's and OpenCV's
loops hold the GIL for seconds at a time (``np.unique(axis=0)`` among them), which in a
thread stalls every other request, STOP's too; in a process of its own it cannot. Such
work is also bounded in time (``timeout_s``): past it, its process is killed and the
request is a 503. A worker process is bounded in memory (``memory_mb`` of address space:
an allocation past it is a 413, whatever library made it) and in the size of any one
file it writes (``FILE_LIMIT``; a decompressed bag, say), so one upload cannot take the
machine's memory or disk; at most ``parallel`` workers exist, which bounds the whole
deployment to ``parallel × memory_mb``.
"""

from __future__ import annotations

import asyncio
import multiprocessing
import os
import resource
import signal
import threading
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any, TypeVar

import anyio
import anyio.to_thread

from forkful.errors import InputTooLargeError, ServerBusyError
from forkful.processes import die_with_parent

T = TypeVar("T")
PARALLEL = 2  # heavy requests computing at once (the machines have 2 cores)
QUEUED = 8  # heavy requests waiting for a place, beyond those
TIMEOUT_S = 60.0  # [s] the longest one request's work may compute in a worker process
MEMORY_MB = 3072  # [MiB] address space of one worker (the worst image request peaks ~1.5 GiB)
FILE_LIMIT = 1 << 30  # [bytes] the largest file a worker may write


def _worker_start(parent_pid: int, memory_bytes: int, file_bytes: int) -> None:
    """First thing in a worker process: end with the server, yield the CPU to it, and
    hold to the memory and file-size bounds (a file past it is an error, not a kill)."""
    die_with_parent(parent_pid)
    os.nice(10)
    resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    resource.setrlimit(resource.RLIMIT_FSIZE, (file_bytes, file_bytes))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


class HeavyWork:
    """Runs blocking functions off the event loop, bounded as the module says."""

    def __init__(self, parallel: int = PARALLEL, queued: int = QUEUED,
                 timeout_s: float = TIMEOUT_S, memory_mb: int = MEMORY_MB,
                 file_bytes: int = FILE_LIMIT) -> None:
        self.capacity = parallel + queued
        self.timeout_s = timeout_s
        self.memory_mb = memory_mb
        self.file_bytes = file_bytes
        self._limiter: anyio.CapacityLimiter | None = None
        self._parallel = parallel
        self._admitted = 0
        self._guard = threading.Lock()
        self._pool: ProcessPoolExecutor | None = None

    @contextmanager
    def _admission(self):
        with self._guard:
            if self._admitted >= self.capacity:
                raise ServerBusyError("the server is busy with other image and point-cloud "
                                      "work; try again in a few seconds", retry_after_s=2)
            self._admitted += 1
        try:
            yield
        finally:
            with self._guard:
                self._admitted -= 1

    def _limit(self) -> anyio.CapacityLimiter:
        if self._limiter is None:  # made inside the loop that uses it
            self._limiter = anyio.CapacityLimiter(self._parallel)
        return self._limiter

    async def run(self, fn: Callable[..., T], *args: object) -> T:
        """``fn(*args)`` in a thread of this process (it may use the process's services)."""
        with self._admission():
            return await anyio.to_thread.run_sync(fn, *args, limiter=self._limit())

    async def run_apart(self, fn: Callable[..., T], *args: Any) -> T:
        """``fn(*args)`` in a worker process: ``fn`` a module-level function, its
        arguments and result plain data. 503 if it computes longer than ``timeout_s``."""
        with self._admission():
            async with self._limit():
                pool = self._workers()
                future = asyncio.wrap_future(pool.submit(fn, *args))
                try:
                    return await asyncio.wait_for(future, self.timeout_s)
                except TimeoutError:
                    self._kill(pool)
                    raise ServerBusyError(f"this request's work took longer than "
                                          f"{self.timeout_s:g} s and was stopped; send "
                                          "smaller images or clouds", retry_after_s=2) from None
                except MemoryError:
                    raise InputTooLargeError(
                        f"this request needs more than the {self.memory_mb} MiB of memory one "
                        "request may use (FORKFUL_WORKER_MEMORY_MB); send smaller images, "
                        "clouds or files") from None
                except BrokenProcessPool:  # its worker was killed (another's overrun)
                    self._kill(pool)
                    raise ServerBusyError("the heavy-work process stopped; try again",
                                          retry_after_s=2) from None

    def _workers(self) -> ProcessPoolExecutor:
        with self._guard:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(
                    self._parallel, mp_context=multiprocessing.get_context("spawn"),
                    initializer=_worker_start,
                    initargs=(os.getpid(), self.memory_mb * 1024 * 1024, self.file_bytes))
            return self._pool

    def _kill(self, pool: ProcessPoolExecutor) -> None:
        """End ``pool`` now, its running work too; the next request starts a new one."""
        with self._guard:
            if self._pool is pool:
                self._pool = None
        for process in list(getattr(pool, "_processes", {}).values()):
            process.kill()
        pool.shutdown(wait=False, cancel_futures=True)

    def close(self) -> None:
        """Stop the worker processes (the server is stopping)."""
        with self._guard:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
