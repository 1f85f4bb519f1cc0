"""A label and its samples on the event loop (services/loop_teaching.py) answer and write
what the service answers and writes in a worker thread, and hand every case that is not
plain to it, before writing anything."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator
from datetime import timedelta
from typing import Any

import numpy as np
import pytest
from postgres_fixture import postgres_store
from sqlalchemy import update

from forkful.errors import AuthenticationError, PermissionDeniedError, RateLimitedError
from forkful.server.auth.tokens import Authenticator, create_token, hash_token
from forkful.server.events.broker import EventBroker
from forkful.server.events.postgres import PostgresRelay
from forkful.server.schemas.core import LabelCreate, SessionCreate
from forkful.server.services import loop_teaching
from forkful.server.services.loop_teaching import (
    history_on_loop,
    label_on_loop,
    samples_on_loop,
)
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.loop_connections import LoopConnections
from forkful.server.storage.models import ProposalRow, TokenRow, utcnow
from forkful.teaching.worlds.synthetic import kinesthetic_demo

ANSWERS = [LabelCreate(success=True),
           LabelCreate.model_validate({"success": False, "failure_intervals": [[0.4, 0.9]],
                                       "note": "spilled"}),
           LabelCreate(success=True), LabelCreate(success=False)]


@pytest.fixture(scope="module")
def service() -> Iterator[TeachingService]:
    with postgres_store() as db:
        broker = EventBroker()
        broker.relay = PostgresRelay(db, broker)  # (its notices; nothing listens here)
        yield TeachingService(db, broker)


@pytest.fixture(scope="module")
def admin(service: TeachingService) -> tuple[str, int]:
    """An admin token, and its id."""
    token, row = create_token(service.db, "admin")
    return token, row.id


def _label(service: TeachingService, conns: LoopConnections, session_id: int, n: int,
           body: LabelCreate, token: str, auth: Authenticator | None = None) -> Any:
    """:func:`label_on_loop` with ``token``, checked by ``auth`` as the route checks it."""
    auth = auth or Authenticator(service.db, failures_per_minute=100)
    return label_on_loop(service, conns, session_id, n, body, hash_token(token),
                         auth.session_check("10.0.0.1", session_id))


def _session(service: TeachingService, n: int = 300, safety: str = "off") -> int:
    demo = service.add_demonstration(kinesthetic_demo(n=n, robot="pepper_left_arm", seed=3))
    session, _ = service.create_session(SessionCreate.model_validate(
        {"demonstration_id": demo.id, "delta0": 0.02, "max_iterations": 9,
         "safety_check": safety}))
    return session.id


def _on_loop(service: TeachingService, work: Any) -> Any:
    """``work(conns)`` run on a fresh event loop with its own loop connections."""
    async def run() -> Any:
        conns = LoopConnections(service.db)
        try:
            return await work(conns)
        finally:
            await conns.close()
    return asyncio.run(run())


def _comparable(result: Any) -> dict:
    """A label's result without what differs between two sessions (ids, times), its
    next proposal's samples as lists."""
    nxt = result.next_proposal
    data = result.model_copy(update={"next_proposal": None}).model_dump(mode="json")
    for key in ("id", "name", "demonstration_id", "created_at", "updated_at"):
        data["session"].pop(key)
    if nxt is not None:
        data["next_proposal"] = nxt.model_copy(update={"times": [], "positions": []}
                                               ).model_dump(mode="json")
        data["samples"] = (np.asarray(nxt.times).tolist(), np.asarray(nxt.positions).tolist())
    return data


def _history(service: TeachingService, session_id: int) -> list[dict]:
    return [h.model_dump(exclude={"labelled_at"}) for h in service.history(session_id)]


def test_the_loop_labels_as_the_service_does(service: TeachingService,
                                             admin: tuple[str, int]) -> None:
    """Two paths to one result: the same answers to two sessions of the same
    demonstration, one labelled on the loop and one by the service, give the same
    replies (next proposals to the sample), the same history and the same samples."""
    on_loop, by_service = _session(service), _session(service)
    token, token_id = admin

    async def label_all(conns: LoopConnections) -> list[Any]:
        results = []
        for n, body in enumerate(ANSWERS):
            result, checked = await _label(service, conns, on_loop, n, body, token)
            assert result is not None, f"label {n} was not taken on the loop"
            assert checked is not None and checked.id == token_id
            results.append(result)
        return results

    loop_results = _on_loop(service, label_all)
    thread_results = [service.label(by_service, n, body, token_id=token_id)
                      for n, body in enumerate(ANSWERS)]
    assert [_comparable(r) for r in loop_results] == [_comparable(r) for r in thread_results]
    assert _history(service, on_loop) == _history(service, by_service)
    n = len(ANSWERS)

    async def read(conns: LoopConnections) -> Any:
        return (await samples_on_loop(service, conns, on_loop, n),
                await history_on_loop(service, conns, on_loop))

    (prop, created_at), history = _on_loop(service, read)
    stored, stored_created_at = service.samples(on_loop, n)
    assert created_at == stored_created_at
    np.testing.assert_array_equal(np.asarray(prop.positions), np.asarray(stored.positions))
    assert [h.model_dump() for h in history] == [h.model_dump()
                                                 for h in service.history(on_loop)]


def test_what_is_not_plain_is_left_to_the_service_unwritten(service: TeachingService,
                                                            admin: tuple[str, int],
                                                            monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    """None, and nothing written, for each case the service answers in a thread; the
    token comes back checked wherever the session was read, and None where it was not
    (no such session, or its lock taken): the service then checks it."""
    sid = _session(service)
    service.label(sid, 0, LabelCreate(success=True))
    checking = _session(service, safety="auto")
    big = _session(service)
    cold = _session(service)
    before = {s: _history(service, s) for s in (sid, checking, big, cold)}
    token, token_id = admin

    async def cases(conns: LoopConnections) -> list[Any]:
        out = [await _label(service, conns, sid, 0, LabelCreate(success=True), token),
               await _label(service, conns, sid, 0, LabelCreate(success=False), token),
               await _label(service, conns, sid + 10_000, 0, ANSWERS[0], token),
               await _label(service, conns, sid, 7, ANSWERS[0], token),
               await _label(service, conns, checking, 0, ANSWERS[0], token),
               (await samples_on_loop(service, conns, sid + 10_000, 0), None),
               (await samples_on_loop(service, conns, sid, 7), None)]
        with service._lock(sid):  # another label of the session holds it
            out.append(await _label(service, conns, sid, 1, ANSWERS[0], token))
        monkeypatch.setattr(loop_teaching, "LOOP_MAX_VALUES", 10)
        out += [await _label(service, conns, big, 0, ANSWERS[0], token),
                (await samples_on_loop(service, conns, big, 0), None)]
        monkeypatch.undo()
        service._demos.clear()  # a replica that has not loaded the demonstration yet
        out += [await _label(service, conns, cold, 0, ANSWERS[0], token),
                (await samples_on_loop(service, conns, cold, 0), None)]
        return out

    out = _on_loop(service, cases)
    assert [result for result, _ in out] == [None] * 12
    assert [None if t is None else t.id for _, t in out] == [
        token_id, token_id, None, token_id, token_id, None, None, None, token_id, None,
        token_id, None]
    assert {s: _history(service, s) for s in before} == before
    assert service._lock(sid).acquire(blocking=False)  # every lock given back
    service._lock(sid).release()


def test_the_token_read_beside_the_session_is_checked_first(service: TeachingService) -> None:
    """The token read in the label's one statement gets the answers a look-up of its own
    gets (revoked, expired, unknown, a labeler of another session), each failure counted
    against the address and past the limit answered 429; nothing is written, every lock
    is given back, and a good token after them labels."""
    db = service.db
    sid, other = _session(service), _session(service)
    revoked, row = create_token(db, "admin")
    with db.write() as s:
        s.get(TokenRow, row.id).revoked_at = utcnow()  # type: ignore[union-attr]
    expired, _ = create_token(db, "admin", None, timedelta(seconds=-1))
    labeler, _ = create_token(db, "labeler", other)
    good, _ = create_token(db, "admin")
    bad = [revoked, expired, "fk_unknown"]
    thread = Authenticator(db, failures_per_minute=100)
    expected = []
    for token in bad:
        with pytest.raises(AuthenticationError) as error:
            thread.authenticate(f"Bearer {token}", "10.0.0.2")
        expected.append(str(error.value))
    on_loop = Authenticator(db, failures_per_minute=len(bad))

    async def labels(conns: LoopConnections) -> list[Any]:
        got = []
        for token in bad:
            with pytest.raises(AuthenticationError) as error:
                await _label(service, conns, sid, 0, ANSWERS[0], token, on_loop)
            got.append(str(error.value))
        with pytest.raises(PermissionDeniedError, match=f"for session {other}, not {sid}"):
            await _label(service, conns, sid, 0, ANSWERS[0], labeler, on_loop)
        with pytest.raises(RateLimitedError):  # three failures so far: the limit
            await _label(service, conns, sid, 0, ANSWERS[0], "fk_other", on_loop)
        assert service._lock(sid).acquire(blocking=False)
        service._lock(sid).release()
        assert _history(service, sid)[0]["label"] is None  # nothing written
        result, _ = await _label(service, conns, sid, 0, ANSWERS[0], good, on_loop)
        return [*got, result]

    got = _on_loop(service, labels)
    assert got[:-1] == expected and got[-1] is not None


def test_a_label_taken_meanwhile_is_left_to_the_service(service: TeachingService,
                                                        admin: tuple[str, int],
                                                        monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    """Another replica labels the proposal between the loop's read and its write: the
    write's taken key is no error on the loop, and the service answers it as a replay."""
    sid = _session(service)
    plan = service._label_plan

    def raced(*args: Any) -> Any:
        planned = plan(*args)
        other = TeachingService(service.db, service.broker)  # another replica's
        other.label(sid, 0, LabelCreate(success=True))
        return planned

    monkeypatch.setattr(service, "_label_plan", raced)
    result, token = _on_loop(service, lambda conns: _label(
        service, conns, sid, 0, LabelCreate(success=True), admin[0]))
    assert result is None and token is not None
    monkeypatch.undo()
    assert service.label(sid, 0, LabelCreate(success=True)).replayed
    assert [h["label"] for h in _history(service, sid)] == [True, None]


def test_the_token_on_the_loop_is_the_token_in_a_thread(service: TeachingService) -> None:
    """The same answers for a good, revoked, expired, unknown and malformed token, and
    failures counted against the address as the thread's look-up counts them."""
    db = service.db
    good, _ = create_token(db, "admin")
    revoked, row = create_token(db, "admin")
    with db.write() as s:
        s.get(TokenRow, row.id).revoked_at = utcnow()  # type: ignore[union-attr]
    expired, _ = create_token(db, "admin", None, timedelta(seconds=-1))
    headers = [f"Bearer {good}", f"Bearer {revoked}", f"Bearer {expired}",
               "Bearer fk_unknown", "Basic abc", "Bearer ", None]

    def answer(call: Any) -> Any:
        try:
            return call()
        except AuthenticationError as error:
            return str(error)

    thread = Authenticator(db, failures_per_minute=100)
    expected = [answer(lambda h=h: thread.authenticate(h, "10.0.0.1")) for h in headers]
    on_loop = Authenticator(db, failures_per_minute=len(headers) - 1)

    async def check(conns: LoopConnections) -> list[Any]:
        got = []
        for h in headers:
            try:
                got.append(await on_loop.authenticate_on_loop(h, "10.0.0.1", conns))
            except AuthenticationError as error:
                got.append(str(error))
        with pytest.raises(RateLimitedError):  # six failures so far: the limit
            await on_loop.authenticate_on_loop("Bearer fk_other", "10.0.0.1", conns)
        got.append(await on_loop.authenticate_on_loop(f"Bearer {good}", "10.0.0.1", conns))
        return got

    got = _on_loop(service, check)
    assert got[:-1] == expected and got[-1] == expected[0]
    assert not isinstance(expected[0], str) and all(isinstance(e, str) for e in expected[1:])


def test_the_next_proposal_is_handed_to_its_check_off_the_loop(service: TeachingService,
                                                               admin: tuple[str, int],
                                                               monkeypatch: pytest.MonkeyPatch
                                                               ) -> None:
    """In the auto safety mode, a checked proposal's label is taken on the loop, and the
    next proposal goes to its safety check from a worker thread (that may write to the
    job queue), once."""
    sid = _session(service, safety="auto")
    with service.db.write() as s:
        s.execute(update(ProposalRow).where(ProposalRow.session_id == sid, ProposalRow.n == 0)
                  .values(safety="safe"))
    handed: list[tuple[int, int, bool]] = []
    monkeypatch.setattr(service, "on_proposal", lambda session_id, n: handed.append(
        (session_id, n, threading.current_thread() is threading.main_thread())))
    result, _ = _on_loop(service, lambda conns: _label(
        service, conns, sid, 0, LabelCreate(success=True), admin[0]))
    assert result is not None and result.next_proposal.safety == "checking"
    assert handed == [(sid, 1, False)]


def test_a_label_begun_finishes_though_its_request_is_cancelled(
        service: TeachingService, admin: tuple[str, int],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A request cancelled while its label awaits the store (the server stopping, say):
    the label is still written and its next proposal handed to the safety check, as a
    worker thread's label would be."""
    sid = _session(service, safety="auto")
    with service.db.write() as s:
        s.execute(update(ProposalRow).where(ProposalRow.session_id == sid, ProposalRow.n == 0)
                  .values(safety="safe"))
    handed: list[tuple[int, int]] = []
    monkeypatch.setattr(service, "on_proposal", lambda session_id, n: handed.append(
        (session_id, n)))

    async def cancelled(conns: LoopConnections) -> None:
        request = asyncio.ensure_future(_label(
            service, conns, sid, 0, LabelCreate(success=True), admin[0]))
        await asyncio.sleep(0)  # it has begun: its first statement is on its way
        request.cancel()
        with pytest.raises(asyncio.CancelledError):
            await request
        others = asyncio.all_tasks() - {asyncio.current_task()}
        await asyncio.gather(*others)  # the label itself, still running

    _on_loop(service, cancelled)
    assert [h["label"] for h in _history(service, sid)] == [True, None]
    assert handed == [(sid, 1)]
