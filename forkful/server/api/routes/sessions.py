"""Teaching sessions: create, read, export, share with a remote labeler, live events."""

from __future__ import annotations

import json
from typing import Literal

from fastapi import APIRouter, Request, Response
from fastapi.responses import PlainTextResponse, StreamingResponse
from starlette.concurrency import run_in_threadpool

from forkful.server.api.deps import AdminDep, ServiceDep, SessionId, SettingsDep, rendered
from forkful.server.api.sse import event_stream
from forkful.server.auth.tokens import share_link
from forkful.server.events.broker import format_event
from forkful.server.schemas.core import (
    ProposalPublic,
    SessionCreate,
    SessionPublic,
    SessionUpdate,
    ShareCreate,
    SharePublic,
)
from forkful.teaching.formats.trajectory_io import dump_trajectory
from forkful.teaching.trajectory import Trajectory

router = APIRouter(prefix="/sessions", tags=["sessions"])


class SessionCreated(SessionPublic):
    proposal: ProposalPublic


@router.post("", response_model=SessionCreated, status_code=201)
def create_session(body: SessionCreate, service: ServiceDep, _admin: AdminDep) -> Response:
    """Start PSPS on a demonstration; the response carries the first proposal (δ0)."""
    session, proposal = service.create_session(body)
    created = SessionCreated.model_construct(**dict(session), proposal=proposal)
    return rendered(created, status_code=201)


@router.get("", response_model=list[SessionPublic])
def list_sessions(service: ServiceDep) -> list[SessionPublic]:
    return service.list_sessions()


@router.get("/{session_id}", response_model=SessionPublic)
def get_session(session_id: SessionId, service: ServiceDep) -> Response:
    """State, iteration, δ bounds, the best proposal and the current one."""
    return rendered(service.get_session(session_id))  # (a page reads it at every event)


@router.patch("/{session_id}", response_model=SessionPublic)
def update_session(session_id: SessionId, body: SessionUpdate, service: ServiceDep,
                   _admin: AdminDep) -> SessionPublic:
    """Rename, or switch the simulation safety check (``auto`` | ``warn`` | ``off``).

    Switching to ``auto`` labels an already-unsafe current proposal failure; switching
    on from ``off`` checks the current proposal first.
    """
    return service.update_session(session_id, body)


@router.get("/{session_id}/export", response_model=None,
            responses={200: {"content": {"text/csv": {}, "application/json": {}}}})
def export_session(session_id: SessionId, service: ServiceDep,
                   format: Literal["json", "csv"] = "json") -> dict | PlainTextResponse:
    """The best trajectory and the whole history (every proposal and its label).

    CSV: the best trajectory with a header row; the history is in ``#`` comment lines
    above it, which Forkful's own CSV reader skips.
    """
    data = service.export(session_id)
    if format == "json":
        return data
    lines = [f"# forkful session {session_id}: {data['session']['name']}",
             "# n,delta,roughness,distance,label,failure_intervals,note"]
    for p in data["history"]:
        label = "" if p["label"] is None else ("success" if p["label"] else "failure")
        lines.append(f"# {p['n']},{p['delta']!r},{p['roughness']!r},{p['distance']!r},{label},"
                     f"{json.dumps(p['failure_intervals'])},{json.dumps(p['note'])}")
    body = "\n".join(lines) + "\n" + dump_trajectory(Trajectory.from_dict(data["best"]), "csv")
    return PlainTextResponse(body, media_type="text/csv", headers={
        "Content-Disposition": f'attachment; filename="session-{session_id}.csv"'})


@router.post("/{session_id}/share", response_model=SharePublic, status_code=201)
def share_session(session_id: SessionId, service: ServiceDep, settings: SettingsDep,
                  _admin: AdminDep, body: ShareCreate | None = None) -> SharePublic:
    """A link for a remote labeler: a labeler token for this session alone, expiring."""
    service.get_session(session_id)  # 404 for an unknown session
    hours = (body.expires_hours if body and body.expires_hours else None) or (
        settings.share_expires_hours)
    url, token, row = share_link(service.db, settings.base_url(), session_id, hours)
    assert row.expires_at is not None
    return SharePublic(url=url, token=token, session_id=session_id, expires_at=row.expires_at)



@router.get("/{session_id}/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}}}})
async def session_events(session_id: SessionId, request: Request,
                         service: ServiceDep) -> StreamingResponse:
    """Server-Sent Events: ``state`` at once, then ``label`` whenever anyone labels."""
    await run_in_threadpool(service.get_session, session_id)  # 404 before anything is kept

    async def first() -> str:  # read once the stream hears the session: nothing missed
        session = await run_in_threadpool(service.get_session, session_id)
        state = session.model_dump(mode="json", exclude={"history"})
        return format_event("state", {"session": state})

    return await event_stream(service.broker, session_id, request, first)
