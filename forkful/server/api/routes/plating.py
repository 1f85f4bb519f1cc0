"""The plating task: start, stop (or e-stop), its state, the camera frame, SSE."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Request, Response
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from forkful.errors import NotFoundError
from forkful.plating.layout import Pattern
from forkful.plating.plating_config import PlatingConfig
from forkful.server.api.deps import AdminDep, PlatingDep, StopTokenDep
from forkful.server.api.sse import event_stream
from forkful.server.events.broker import format_event
from forkful.server.schemas.plating import PlatingPublic, PlatingStart, PlatingStop
from forkful.server.services.plating_service import CHANNEL

router = APIRouter(prefix="/plating", tags=["plating"])


@router.get("", response_model=PlatingPublic)
def plating_status(plating: PlatingDep) -> dict:
    """The current (or last) run: state, slices placed and skipped, the plan, the log."""
    return plating.status()


@router.post("/start", response_model=PlatingPublic, status_code=201)
def start_plating(body: PlatingStart, plating: PlatingDep, _admin: AdminDep) -> dict:
    """Start a run (409 while another is going; 422 for a pattern past the plate's rim)."""
    pattern = Pattern(kind=body.pattern, radius=body.ring_radius, spacing=body.row_spacing)
    config = PlatingConfig(slices=body.slices, pattern=pattern, seed=body.seed,
                           rotation=body.rotation, realtime=body.realtime)
    return plating.start(config)


@router.post("/stop", response_model=PlatingPublic)
async def stop_plating(plating: PlatingDep, _token: StopTokenDep,
                       body: PlatingStop | None = None) -> dict:
    """Stop the run and hold the arm; any valid token may stop. Like STOP it runs on the
    event loop and is never rate limited."""
    emergency = bool(body and body.emergency)
    plating.stop(emergency=emergency, wait=False)  # this process's run, now
    # off the loop: the final state, or the run of another process stopped there
    return await asyncio.to_thread(plating.wait_stopped, emergency=emergency)


@router.get("/frame", response_class=Response,
            responses={200: {"content": {"image/png": {}}}, 404: {}})
def plating_frame(plating: PlatingDep) -> Response:
    """The last wrist-camera frame (PNG), each slice found on the board circled."""
    png = plating.frame_png()
    if png is None:
        raise NotFoundError("no camera frame yet: start a plating run")
    return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})


@router.get("/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}}}})
async def plating_events(request: Request, plating: PlatingDep) -> StreamingResponse:
    """``status`` at once, then ``state`` per transition, ``frame`` per camera frame and
    ``tick`` at 10 Hz."""
    async def first() -> str:
        return format_event("status", await run_in_threadpool(plating.status))

    return await event_stream(plating.broker, CHANNEL, request, first)
