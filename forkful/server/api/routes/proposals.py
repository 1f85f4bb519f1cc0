"""A session's proposals and the labels the teacher gives them."""

from __future__ import annotations

import hashlib
import json
import re
from datetime import datetime
from typing import Annotated, Any, Literal, cast

import numpy as np
import orjson
from fastapi import APIRouter, FastAPI, Header, Query, Request, Response
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from forkful.server.api.deps import (
    MAX_ID,
    MAX_PROPOSAL_N,
    AdminDep,
    DriversDep,
    ProposalN,
    SamplesCacheDep,
    ServiceDep,
    SessionId,
    TokenDep,
    authenticate,
    authenticate_on_loop,
    bearer,
    rendered,
    session_token_check,
)
from forkful.server.api.lean_route import lean_route, plain_int, plain_query
from forkful.server.api.samples_cache import Samples, SamplesCache
from forkful.server.auth.tokens import TokenInfo
from forkful.server.schemas.core import (
    DriverPublic,
    ExecuteRequest,
    LabelCreate,
    LabelResult,
    ProposalNext,
    ProposalPublic,
    ProposalSamples,
    ProposalSummary,
)
from forkful.server.services.loop_teaching import (
    LOOP_MAX_VALUES,
    history_on_loop,
    label_on_loop,
    samples_on_loop,
)
from forkful.server.storage.loop_connections import LoopConnections

router = APIRouter(prefix="/sessions/{session_id}/proposals", tags=["proposals"])


@router.get("", response_model=list[ProposalSummary])
def list_proposals(session_id: SessionId, service: ServiceDep) -> list[ProposalSummary]:
    return service.list_proposals(session_id)


@router.get("/{n}", response_model=ProposalPublic)
def get_proposal(session_id: SessionId, n: ProposalN, service: ServiceDep) -> Response:
    """One proposal with its trajectory, δ, roughness and distance."""
    return _proposal_json(service.get_proposal(session_id, n, arrays=True))


#: Samples never change once a proposal exists: cache them for a year.
IMMUTABLE = "public, max-age=31536000, immutable"
SamplesMode = Literal["url", "inline"]


def samples_version(session_id: int, created_at: str, n: int, delta: float) -> str:
    """A tag naming one proposal's samples for good (its session's creation time makes
    it differ from a later session given the same id)."""
    key = f"{session_id}:{created_at}:{n}:{delta!r}".encode()
    return hashlib.sha256(key).hexdigest()[:16]


def _samples(p: ProposalPublic) -> Samples:
    """The samples of a proposal whose samples are numpy arrays."""
    return Samples(p.joint_names, np.asarray(p.times), np.asarray(p.positions))


def _samples_reply(samples: Samples, version: str, if_none_match: str | None,
                   versioned: bool) -> Response:
    """The samples, or 304 when ``If-None-Match`` names them (RFC 9110's weak comparison:
    ``W/"tag"`` matches ``"tag"``, and ``*`` matches any). Cached for a year only under
    the URL that names their version (``?v=``); without it, revalidated each time."""
    etag = f'"{version}"'
    headers = {"ETag": etag, "Cache-Control": IMMUTABLE if versioned else "no-cache"}
    if if_none_match is not None:
        tags = [t.strip().removeprefix("W/") for t in if_none_match.split(",")]
        if "*" in tags or etag in tags:
            return Response(status_code=304, headers=headers)
    return Response(samples.json(), media_type="application/json", headers=headers)


VERSION_PATTERN = "^[0-9a-f]{16}$"
Version = Annotated[str | None, Query(pattern=VERSION_PATTERN, description=(
    "the version tag of samples_url: with it the reply may be cached for a year"))]
MAX_IF_NONE_MATCH = 200  # [characters]
_VERSION = re.compile(VERSION_PATTERN)


def _ids(request: Request) -> tuple[int, int] | None:
    """The session id and proposal number of a plain request (see lean_route)."""
    session_id = plain_int(request.path_params["session_id"], 1, MAX_ID)
    n = plain_int(request.path_params["n"], 0, MAX_PROPOSAL_N)
    return None if session_id is None or n is None else (session_id, n)


async def _plain_samples(request: Request) -> Response | None:
    """GET samples without FastAPI's dependency solver, for a plain request: on
    PostgreSQL on the event loop when they are plain (services/loop_teaching.py), else
    in a worker thread."""
    ids = _ids(request)
    query = plain_query(request, {"v": lambda v: _VERSION.match(v) is not None})
    tags = request.headers.getlist("if-none-match")
    if ids is None or query is None or len(tags) > 1 or (tags and
                                                          len(tags[0]) > MAX_IF_NONE_MATCH):
        return None
    state = request.app.state
    version, tag = query.get("v"), tags[0] if tags else None
    conns: LoopConnections | None = state.loop_connections
    if conns is not None:
        kept = _cached(state.samples, *ids, version)
        if kept is not None and kept.positions.size <= LOOP_MAX_VALUES:
            return _samples_reply(kept, cast(str, version), tag, versioned=True)
        if kept is None and (found := await samples_on_loop(state.service, conns, *ids)):
            return _stored_reply(*ids, *found, version, tag)
    return await run_in_threadpool(get_samples, *ids, state.service, state.samples,
                                   version, tag)


def _cached(cache: SamplesCache, session_id: int, n: int, v: str | None) -> Samples | None:
    """The samples the label route kept under version ``v``, if it did."""
    return None if v is None else cache.get((session_id, n, v))


def _stored_reply(session_id: int, n: int, prop: ProposalPublic, created_at: datetime,
                  v: str | None, if_none_match: str | None) -> Response:
    """The samples of ``prop`` as the store has them (``created_at``: its session's)."""
    version = samples_version(session_id, created_at.isoformat(), n, prop.delta)
    return _samples_reply(_samples(prop), version, if_none_match, versioned=v == version)


def get_samples(session_id: SessionId, n: ProposalN, service: ServiceDep,
                cache: SamplesCacheDep, v: Version = None,
                if_none_match: Annotated[str | None, Header(max_length=MAX_IF_NONE_MATCH)] = None
                ) -> Response:
    """Proposal ``n``'s joint names, times [s] and positions [rad]. They never change:
    the reply carries an ETag and may be cached for a year (304 for a matching
    ``If-None-Match``). Just after a label, on the replica that took it, they come from
    memory; either way they are rendered here, and a 304 renders nothing."""
    if (kept := _cached(cache, session_id, n, v)) is not None:
        return _samples_reply(kept, cast(str, v), if_none_match, versioned=True)
    return _stored_reply(session_id, n, *service.samples(session_id, n), v, if_none_match)


async def _plain_label(request: Request) -> Response | None:
    """POST a label without FastAPI's dependency solver, for a plain request: the token
    is checked first, as the dependency does, and a body that is not a valid label is
    left to FastAPI (which checks the token again, and names what is wrong). On
    PostgreSQL a plain label is taken on the event loop when it can be
    (services/loop_teaching.py), else in a worker thread."""
    ids = _ids(request)
    query = plain_query(request, {"samples": lambda v: v in ("url", "inline")})
    if ids is None or query is None or request.headers.get("content-type") != "application/json":
        return None
    try:
        data = json.loads(await request.body())  # as FastAPI reads it
    except ValueError:
        return None
    credentials = await bearer(request)
    state = request.app.state
    mode = cast(SamplesMode, query.get("samples", "url"))  # checked by plain_query
    conns: LoopConnections | None = state.loop_connections
    checked: TokenInfo | None = None  # the token, once checked on the loop
    if conns is not None:  # PostgreSQL: on the event loop, when the label is plain
        body = _label_body(data)
        if body is None:  # the token first, as FastAPI's answer would check it
            await authenticate_on_loop(request, credentials, conns)
            return None
        token_hash, check = session_token_check(request, credentials, ids[0])
        result, checked = await label_on_loop(state.service, conns, *ids, body, token_hash,
                                              check)
        if result is not None:
            history = (await history_on_loop(state.service, conns, ids[0])
                       if mode == "inline" else None)
            return _label_reply(ids[0], result, state.samples, history)

    def label() -> Response | None:
        token = checked or authenticate(request, credentials, limited=True)
        body = _label_body(data)
        if body is None:
            return None
        return label_proposal(*ids, body, state.service, token, state.samples, mode)

    return await run_in_threadpool(label)


def _label_body(data: Any) -> LabelCreate | None:
    """The label of a plain request's JSON, or None when it is not a valid one (FastAPI
    then answers, naming what is wrong)."""
    try:
        return LabelCreate.model_validate(data)
    except ValidationError:
        return None


def _summary(p: ProposalPublic) -> dict:
    """The fields of ``p`` that are its :class:`ProposalSummary`'s."""
    return {k: getattr(p, k) for k in ProposalSummary.model_fields}


def _proposal_fields(p: ProposalPublic) -> dict:
    """``p``, its samples numpy arrays, as the fields of its JSON: the samples for orjson
    to render from their arrays, as the samples route does (as lists through pydantic
    they took 1 ms more)."""
    summary = ProposalSummary.model_construct(**_summary(p))
    return summary.model_dump(mode="json") | _samples(p).fields()


def _numpy_json(content: dict) -> Response:
    """``content``, its numpy arrays among its values, as a JSON reply (orjson)."""
    return Response(orjson.dumps(content, option=orjson.OPT_SERIALIZE_NUMPY),
                    media_type="application/json")


def _proposal_json(p: ProposalPublic) -> Response:
    """``p``, its samples numpy arrays, as :class:`ProposalPublic`'s JSON."""
    return _numpy_json(_proposal_fields(p))


def _inline_reply(result: LabelResult, nxt: ProposalPublic | None,
                  history: list[ProposalSummary]) -> Response:
    """A label's reply with the session's ``history`` and the next proposal's samples
    (the tablet asks for them at every label)."""
    session = result.session.model_copy(update={"history": history})
    reply = result.model_copy(update={"session": session, "next_proposal": None}
                              ).model_dump(mode="json")
    if nxt is not None:
        reply["next_proposal"] = _proposal_fields(nxt)
    return _numpy_json(reply)


def label_proposal(session_id: SessionId, n: ProposalN, body: LabelCreate, service: ServiceDep,
                   token: TokenDep, cache: SamplesCacheDep,
                   samples: Annotated[SamplesMode, Query(description=(
                       "url (default): the next proposal's samples at its samples_url; "
                       "inline: in the reply, with the session's history"))] = "url",
                   ) -> Response:
    """Success or failure for proposal ``n``; returns the next proposal, or ``done``.

    The reply is small: the next proposal's metadata and the URL of its samples (which
    never change and may be cached), unless ``samples=inline`` asks for them here.
    The same answer twice is a replay (200, ``replayed: true``); a different answer
    for a labelled proposal is 409.
    """
    token.require_session(session_id)
    result = service.label(session_id, n, body, token_id=token.id)
    return _label_reply(session_id, result, cache,
                        service.history(session_id) if samples == "inline" else None)


def _label_reply(session_id: int, result: LabelResult, cache: SamplesCache,
                 history: list[ProposalSummary] | None) -> Response:
    """A label's reply: small, naming the next proposal's samples by URL (kept in
    ``cache``: the client asks next), or with the session's ``history`` and the samples
    inline when it is given."""
    # The service's next proposal is a ProposalPublic, its samples numpy arrays.
    nxt = cast(ProposalPublic | None, result.next_proposal)
    if history is not None:
        return _inline_reply(result, nxt, history)
    small: dict[str, Any] = {"session": result.session.model_copy(update={"history": []})}
    if nxt is not None:
        version = samples_version(session_id, result.session.created_at.isoformat(), nxt.n,
                                  nxt.delta)
        cache.put((session_id, nxt.n, version), _samples(nxt))
        small["next_proposal"] = ProposalNext.model_construct(
            **_summary(nxt),
            samples_url=f"/api/sessions/{session_id}/proposals/{nxt.n}/samples?v={version}")
    return rendered(result.model_copy(update=small))


def add_hot_routes(app: FastAPI, prefix: str) -> None:
    """Add the samples and the label, the two hot routes (issue 33), to ``app`` itself at
    ``prefix`` + this router's prefix, tagged as its routes are. Call it before the app
    includes its routers: FastAPI then finds them with one pattern match each, ahead of
    the included routers, whose tree it walks for every request that reaches one (about
    25-35 µs a request, measured in process)."""
    base, tags, add = prefix + router.prefix, list(router.tags), app.router.add_api_route
    add(base + "/{n}/samples", get_samples, methods=["GET"], tags=tags,
        response_model=ProposalSamples,
        responses={304: {"description": "the samples you have are current"}},
        route_class_override=lean_route(_plain_samples))
    add(base + "/{n}/label", label_proposal, methods=["POST"], tags=tags,
        response_model=LabelResult, route_class_override=lean_route(_plain_label))


@router.post("/{n}/execute", response_model=DriverPublic, status_code=202)
def execute_proposal(session_id: SessionId, n: ProposalN, body: ExecuteRequest,
                     service: ServiceDep, drivers: DriversDep, admin: AdminDep) -> dict:
    """Run proposal ``n`` on the connected robot (202: the motion has started).

    Only a proposal that passed the simulation check (``safety: safe``) runs, and only
    with ``"confirm": true``. One motion at a time (409 while one runs).
    """
    robot = body.robot or service.get_session(session_id).robot or ""
    return drivers.execute(session_id, n, robot, body.confirm, body.hold_to_run, admin.id)
