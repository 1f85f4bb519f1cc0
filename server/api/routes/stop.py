"""The big STOP: every connected robot and the feeding run, ahead of anything else.

STOP runs on the event loop itself, not in the worker threads that other requests
queue for, and its token is never rate limited: however busy the server is, and
however many bad tokens came from the same address, a valid token stops the arm.
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter

from forkful.server.api.deps import DriversDep, FeedingDep, StopTokenDep
from forkful.server.api.schemas import StopRequest, StopResult

router = APIRouter(tags=["stop"])


@router.post("/stop", response_model=StopResult)
async def stop_everything(drivers: DriversDep, feeding: FeedingDep, _token: StopTokenDep,
                          body: StopRequest | None = None) -> StopResult:
    """Stop all motion now. Any valid token may (a labeler's too): stopping is always safe."""
    emergency = bool(body and body.emergency)
    feeding_ran = feeding.running
    if feeding_ran:
        feeding.stop(emergency=True, wait=False)  # both stop now, on the loop ...
    stopped = drivers.stop_all(emergency)
    # ... and the reply waits for the feeding run to end, in a thread: STOP has acted.
    status = await asyncio.to_thread(feeding.wait_stopped) if feeding_ran else feeding.status()
    return StopResult(stopped=stopped, feeding=status["state"])

