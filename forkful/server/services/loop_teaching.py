"""A plain label and its samples on the event loop, their statements awaited (issue 33).

:meth:`TeachingService.label` runs in a worker thread, as every blocking request does.
Its hop there cost a label more than its bookkeeping: the request's objects, made on
the event loop's core, were worked on by a thread on the other core (1.0-1.3 ms of a
5 ms label and its samples, measured in process; nothing once both were pinned to one
core). On PostgreSQL the lean routes (``api/routes/proposals.py``) therefore try the
loop first: the statements are the service's own, awaited on the loop's connections
(:class:`~forkful.server.storage.loop_connections.LoopConnections`), and what is
computed between them is the service's own code (:meth:`TeachingService._label_plan`,
:meth:`TeachingService._labelled`, :meth:`TeachingService.samples_of`), so the two ways
write the same rows and answer the same.

The loop takes only the plain case, and says None for anything else, which the route
then hands to the service in a worker thread, from the start:

- a session, proposal or demonstration that is not there, a proposal already labelled
  (a replay), or one the auto safety mode still checks: the service's answers, and its
  errors, are made in one place;
- a demonstration this process has not loaded yet (the thread's path loads it);
- a demonstration of more than :data:`LOOP_MAX_VALUES` samples x joints, whose PSPS
  step and rendering would hold the loop too long (the thread's numba kernels run
  without the GIL);
- an event too big for one notification;
- the session's lock held by another label of it (the thread waits for it);
- a label taken by another replica between the read and the write (its insert finds
  the label's unique key taken): the thread's path answers it as a replay.

A label reads its token in the same statement as its session, proposal and successes
(one round trip where there were two), and checks it before it makes anything of the
rest: a token that may not label the session is answered as in a thread (401, 403,
429), and a session that is not there is left to the service, which checks the token
first. Nothing is written before the loop's path knows it will finish, so handing over
is always safe. A written label whose next proposal is to be checked in simulation is
handed to the check in a worker thread (that may write to the job queue).
"""

from __future__ import annotations

import asyncio
from datetime import datetime
from typing import cast

import anyio.to_thread
from sqlalchemy import Select, true
from sqlalchemy.exc import IntegrityError

from forkful.server.auth.tokens import TokenCheck, TokenInfo, token_by_hash, token_part
from forkful.server.schemas.core import LabelCreate, LabelResult, ProposalPublic, ProposalSummary
from forkful.server.services.teaching_service import (
    TeachingService,
    _proposal_part,
    _successes_part,
)
from forkful.server.storage.driver_statement import DriverStatement
from forkful.server.storage.loop_connections import LoopConnections
from forkful.teaching.trajectory import Trajectory

#: The largest demonstration (samples x joints) labelled on the loop: a 2000 x 5 one's
#: PSPS step takes about 0.6 ms, its samples' JSON 0.3 ms.
LOOP_MAX_VALUES = 20_000


def _small(demo: Trajectory) -> bool:
    return demo.n * demo.dof <= LOOP_MAX_VALUES


#: A label's one read (session_id, n, token_hash): the session, its proposal ``n`` and
#: its successes, as the service reads them, and beside them the token that labels (the
#: look-up :class:`~forkful.server.auth.tokens.Authenticator` makes, ``t_<name>``), one
#: round trip instead of two. The token is checked before anything is made of the rest.
_TOKEN = token_by_hash()
_TOKEN_SESSION_PROPOSAL_AND_SUCCESSES = DriverStatement(
    cast(Select, TeachingService._SESSION_PROPOSAL_AND_SUCCESSES.statement)
    .add_columns(*_TOKEN.c).outerjoin(_TOKEN, true()))


async def label_on_loop(service: TeachingService, conns: LoopConnections, session_id: int,
                        n: int, body: LabelCreate, token_hash: str, check: TokenCheck
                        ) -> tuple[LabelResult | None, TokenInfo | None]:
    """The teacher's label of proposal ``n``, as :meth:`TeachingService.label` answers
    it, or None when it is not a plain one (see the module's docstring); and the token,
    once ``check`` passed it (None when the session is not there: nothing was checked).
    ``check`` raises for a token that may not label this session, before anything is
    computed or written. Once begun the label finishes, as a worker thread's does, even
    if its request is cancelled: a label written is always handed to its safety check."""
    return await asyncio.shield(_label(service, conns, session_id, n, body, token_hash,
                                       check))


async def _label(service: TeachingService, conns: LoopConnections, session_id: int, n: int,
                 body: LabelCreate, token_hash: str, check: TokenCheck
                 ) -> tuple[LabelResult | None, TokenInfo | None]:
    lock = service._lock(session_id)
    if not lock.acquire(blocking=False):
        return None, None
    try:
        async with conns.connection() as conn:
            rec = await _TOKEN_SESSION_PROPOSAL_AND_SUCCESSES.one_or_none_async(
                conn, conns.dialect, {"session_id": session_id, "n": n,
                                      "token_hash": token_hash})
            if rec is None:  # no such session: the service's answer, its token checked there
                return None, None
            token = check(token_part(rec))
            prop = _proposal_part(rec)
            demo = None if prop is None else service.cached_demo(rec.demonstration_id)
            if (prop is None or prop.success is not None or demo is None or not _small(demo)
                    or service._still_checking(rec, prop, "teacher")):
                return None, token
            plan = service._label_plan(rec, prop, demo, _successes_part(rec), body,
                                       token.id, "teacher", None)
            if plan.notice is None:
                return None, token
            try:
                await service._WRITE_AND_NOTIFY[plan.nxt is not None].all_async(
                    conn, conns.dialect, plan.parameters())
            except IntegrityError:
                return None, token
    finally:
        lock.release()
    if plan.nxt is not None and plan.safety == "checking":
        # Handing the next proposal to its safety check may write to the job queue.
        return await anyio.to_thread.run_sync(service._labelled, plan, demo), token
    return service._labelled(plan, demo), token


async def history_on_loop(service: TeachingService, conns: LoopConnections,
                          session_id: int) -> list[ProposalSummary]:
    """:meth:`TeachingService.history`, its one statement awaited."""
    async with conns.connection() as conn:
        rows = await service._HISTORY.all_async(conn, conns.dialect,
                                                {"session_id": session_id})
    return service.summaries_of(rows)


async def samples_on_loop(service: TeachingService, conns: LoopConnections, session_id: int,
                          n: int) -> tuple[ProposalPublic, datetime] | None:
    """:meth:`TeachingService.samples`, or None when that is not plain (see the module's
    docstring)."""
    async with conns.connection() as conn:
        rec = await service._SAMPLES.one_or_none_async(conn, conns.dialect,
                                                       {"session_id": session_id, "n": n})
    prop = None if rec is None else _proposal_part(rec)
    demo = None if rec is None else service.cached_demo(rec.demonstration_id)
    if rec is None or prop is None or demo is None or not _small(demo):
        return None
    return service.samples_of(rec, prop, demo)
