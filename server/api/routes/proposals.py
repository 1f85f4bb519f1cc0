"""A session's proposals and the labels the teacher gives them."""

from __future__ import annotations

from fastapi import APIRouter, Response

from forkful.server.api.deps import (
    AdminDep,
    DriversDep,
    ProposalN,
    ServiceDep,
    SessionId,
    TokenDep,
    rendered,
)
from forkful.server.api.schemas import (
    DriverPublic,
    ExecuteRequest,
    LabelCreate,
    LabelResult,
    ProposalPublic,
    ProposalSummary,
)

router = APIRouter(prefix="/sessions/{session_id}/proposals", tags=["proposals"])


@router.get("", response_model=list[ProposalSummary])
def list_proposals(session_id: SessionId, service: ServiceDep) -> list[ProposalSummary]:
    return service.list_proposals(session_id)


@router.get("/{n}", response_model=ProposalPublic)
def get_proposal(session_id: SessionId, n: ProposalN, service: ServiceDep) -> Response:
    """One proposal with its trajectory, δ, roughness and distance."""
    return rendered(service.get_proposal(session_id, n))


@router.post("/{n}/label", response_model=LabelResult)
def label_proposal(session_id: SessionId, n: ProposalN, body: LabelCreate, service: ServiceDep,
                   token: TokenDep) -> Response:
    """Success or failure for proposal ``n``; returns the next proposal, or ``done``.

    The same answer twice is a replay (200, ``replayed: true``); a different answer
    for a labelled proposal is 409.
    """
    token.require_session(session_id)
    return rendered(service.label(session_id, n, body, token_id=token.id))


@router.post("/{n}/execute", response_model=DriverPublic, status_code=202)
def execute_proposal(session_id: SessionId, n: ProposalN, body: ExecuteRequest,
                     service: ServiceDep, drivers: DriversDep, admin: AdminDep) -> dict:
    """Run proposal ``n`` on the connected robot (202: the motion has started).

    Only a proposal that passed the simulation check (``safety: safe``) runs, and only
    with ``"confirm": true``. One motion at a time (409 while one runs).
    """
    robot = body.robot or service.get_session(session_id).robot or ""
    return drivers.execute(session_id, n, robot, body.confirm, body.hold_to_run, admin.id)
