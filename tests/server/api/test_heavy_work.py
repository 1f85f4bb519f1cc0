"""Heavy work apart from the server: perception runs in worker processes, bounded in
time (security round two, finding 3)."""

from __future__ import annotations

import asyncio
import errno
import os
import tempfile
import time

import pytest

from forkful.errors import InputTooLargeError, ServerBusyError
from forkful.server.api.heavy_work import HeavyWork


def _pid() -> int:
    return os.getpid()


def _forever() -> None:
    time.sleep(3600)


def _allocate(mb: int) -> int:
    return len(bytearray(mb * 1024 * 1024))


def _write(size: int) -> int:
    """Write ``size`` bytes to a temporary file; the errno of a refusal, or 0."""
    with tempfile.TemporaryFile() as f:
        try:
            f.write(bytes(size))
            f.flush()
        except OSError as exc:
            return exc.errno or -1
    return 0


def test_work_apart_runs_in_another_process_and_overruns_are_stopped() -> None:
    heavy = HeavyWork(parallel=1, queued=0, timeout_s=600)  # a worker starts in far less

    async def go() -> tuple[int, str, int]:
        worker = await heavy.run_apart(_pid)  # the worker is up after this
        heavy.timeout_s = 5
        with pytest.raises(ServerBusyError) as over:
            await heavy.run_apart(_forever)  # an hour's work, stopped at 5 s
        heavy.timeout_s = 600
        again = await heavy.run_apart(_pid)  # a new worker takes the next request
        return worker, str(over.value), again

    try:
        worker, said, again = asyncio.run(go())
    finally:
        heavy.close()
    assert worker != os.getpid() and again != os.getpid()  # not this process: no GIL
    assert again != worker  # the overrun's process was killed
    assert "longer than 5 s" in said


def test_a_worker_is_bounded_in_memory_and_in_the_files_it_writes() -> None:
    """Whatever library inflates an upload (a bag's zstd, an image codec), a worker
    cannot take more than its bound: past it the request is a 413, not a machine out of
    memory or disk (security round two, finding 5)."""
    heavy = HeavyWork(parallel=1, queued=0, timeout_s=600, memory_mb=768,
                      file_bytes=1 << 20)

    async def go() -> tuple[int, str, int, int, int]:
        small = await heavy.run_apart(_allocate, 64)
        with pytest.raises(InputTooLargeError) as big:
            await heavy.run_apart(_allocate, 2048)
        after = await heavy.run_apart(_allocate, 64)  # the same worker goes on
        return (small, str(big.value), after, await heavy.run_apart(_write, 1 << 19),
                await heavy.run_apart(_write, 2 << 20))

    try:
        small, said, after, fits, too_big = asyncio.run(go())
    finally:
        heavy.close()
    assert small == after == 64 << 20
    assert "more than the 768 MiB" in said and "FORKFUL_WORKER_MEMORY_MB" in said
    assert fits == 0 and too_big == errno.EFBIG
