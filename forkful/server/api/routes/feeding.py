"""The feeding loop: start, stop (or e-stop), move the mouth, watch it over SSE."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from forkful.feeding.feeding_loop import FeedingConfig
from forkful.server.api.deps import AdminDep, FeedingDep, StopTokenDep
from forkful.server.api.sse import event_stream
from forkful.server.events.broker import format_event
from forkful.server.schemas.core import FeedingPublic, FeedingStart, FeedingStop, MouthUpdate
from forkful.server.services.feeding_service import CHANNEL

router = APIRouter(prefix="/feeding", tags=["feeding"])


@router.get("", response_model=FeedingPublic)
def feeding_status(feeding: FeedingDep) -> dict:
    """The current (or last) run: state, bite, grams, target, mouth and the log."""
    return feeding.status()


@router.post("/start", response_model=FeedingPublic, status_code=201)
def start_feeding(body: FeedingStart, feeding: FeedingDep, _admin: AdminDep) -> dict:
    """Start a run (409 while another is going)."""
    config = FeedingConfig(
        food=body.food, bites=body.bites, location=body.location, seed=body.seed,
        feedback=body.feedback, required_grams=body.required_grams, speed=body.speed,
        mouth=tuple(body.mouth) if body.mouth else None,  # type: ignore[arg-type]
        realtime=body.realtime)
    return feeding.start(body.robot, config, body.scoop_version)


@router.post("/stop", response_model=FeedingPublic)
async def stop_feeding(feeding: FeedingDep, _token: StopTokenDep,
                       body: FeedingStop | None = None) -> dict:
    """Stop the run and hold the arm; any valid token may stop (a labeler too). Like
    STOP it runs on the event loop and is never rate limited."""
    emergency = bool(body and body.emergency)
    feeding.stop(emergency=emergency, wait=False)  # this process's run, now
    # off the loop: the final state, or the run of another process stopped there
    return await asyncio.to_thread(feeding.wait_stopped, emergency=emergency)


@router.post("/mouth", response_model=FeedingPublic)
def move_mouth(body: MouthUpdate, feeding: FeedingDep, _admin: AdminDep) -> dict:
    """Where the mouth is now (from the mouth locator); tracked from the next cycle.

    Admin only: the slow zone follows the mouth. It must be within the arm's reach and
    move no faster than a head does (422 otherwise)."""
    return feeding.set_mouth(body.position)


@router.get("/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}}}})
async def feeding_events(request: Request, feeding: FeedingDep) -> StreamingResponse:
    """``status`` at once, then ``state`` per transition and ``tick`` at 10 Hz."""
    async def first() -> str:
        return format_event("status", await run_in_threadpool(feeding.status))

    return await event_stream(feeding.broker, CHANNEL, request, first)
