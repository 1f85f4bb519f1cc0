"""Heavy work apart from the server: perception runs in worker processes, bounded in
time (security round two, finding 3)."""

from __future__ import annotations

import asyncio
import os
import time

import pytest

from forkful.errors import ServerBusyError
from forkful.server.api.heavy_work import HeavyWork


def _pid() -> int:
    return os.getpid()


def _forever() -> None:
    time.sleep(3600)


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
