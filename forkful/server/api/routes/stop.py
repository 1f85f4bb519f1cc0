"""The big STOP: every connected robot and the feeding and plating runs, ahead of
anything else.

It stops this process's runs and drivers first, then tells every other process of
the deployment (replicas, a studio of its own) to stop theirs
(:mod:`forkful.server.services.stop_everywhere`).

STOP runs on the event loop itself, not in the worker threads that other requests
queue for, and its token is never rate limited: however busy the server is, and
however many bad tokens came from the same address, a valid token stops the arm.
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter

from forkful.server.api.deps import DriversDep, FeedingDep, PlatingDep, StopTokenDep
from forkful.server.schemas.core import StopRequest, StopResult
from forkful.server.services.stop_everywhere import announce, stop_here

router = APIRouter(tags=["stop"])


@router.post("/stop", response_model=StopResult)
async def stop_everything(drivers: DriversDep, feeding: FeedingDep, plating: PlatingDep,
                          _token: StopTokenDep, body: StopRequest | None = None) -> StopResult:
    """Stop all motion now. Any valid token may (a labeler's too): stopping is always safe."""
    emergency = bool(body and body.emergency)
    tasks = [t for t in (feeding, plating) if t.running]
    stopped = [s for s in stop_here(drivers, tasks, emergency)  # all stop now, on the loop
               if s not in ("feeding", "plating")]
    # ... then every other process of the deployment is told, and the reply waits for
    # the runs to end, in threads: STOP has acted.
    await asyncio.to_thread(announce, feeding.broker, emergency)
    for task in tasks:
        await asyncio.to_thread(task.wait_stopped)
    # a run of another process is read from the store's run board: off the loop too
    states = await asyncio.to_thread(lambda: [t.status()["state"] for t in (feeding, plating)])
    return StopResult(stopped=stopped, feeding=states[0], plating=states[1])

