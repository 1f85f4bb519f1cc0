"""The big STOP: every connected robot and the feeding run, ahead of anything else."""

from __future__ import annotations

from fastapi import APIRouter

from forkful.server.api.deps import DriversDep, FeedingDep, TokenDep
from forkful.server.api.schemas import StopRequest, StopResult

router = APIRouter(tags=["stop"])


@router.post("/stop", response_model=StopResult)
def stop_everything(drivers: DriversDep, feeding: FeedingDep, _token: TokenDep,
                    body: StopRequest | None = None) -> StopResult:
    """Stop all motion now. Any valid token may (a labeler's too): stopping is always safe."""
    emergency = bool(body and body.emergency)
    status = feeding.stop(emergency=True) if feeding.running else feeding.status()
    return StopResult(stopped=drivers.stop_all(emergency), feeding=status["state"])
