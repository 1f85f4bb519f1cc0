"""TeachingService: what a label answers is what the store then says."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from postgres_fixture import postgres_server

from forkful.server.events.postgres import PostgresRelay
from forkful.server.schemas.core import LabelCreate, SessionCreate
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.database import Database
from forkful.teaching.worlds.synthetic import kinesthetic_demo

Services = Callable[[], TeachingService]


@pytest.fixture(params=["sqlite", "postgresql", "postgresql-relay"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Services]:
    """Services over a fresh store of each kind. Without a relay a label's writes are
    statements of one transaction that also sends its event; with a relay (as replicas
    on PostgreSQL have, listening here) they and the event are one statement, in
    autocommit."""
    if request.param == "sqlite":
        db = Database(f"sqlite:///{tmp_path / 'store.db'}")
        db.create_all()
        yield lambda: TeachingService(db)
        return
    relays: list[PostgresRelay] = []

    def service() -> TeachingService:
        made = TeachingService(db)
        if request.param == "postgresql-relay":
            relays.append(PostgresRelay(db, made.broker))
            made.broker.relay = relays[-1]
            relays[-1].start()
        return made

    with postgres_server() as url:
        db = Database(url)
        db.create_all()
        yield service
        for relay in relays:
            relay.close()
        db.dispose()


@pytest.mark.parametrize("search", ["algorithm1", "robust"])
def test_a_labels_session_is_the_stored_one(store: Services, search: str) -> None:
    """Two paths to one result: the session a label answers with is built without reading
    the history back (issue 33), and must equal what ``get_session`` then reads, history
    apart: iteration, bounds, best proposal, current proposal, state."""
    service = store()
    demo = service.add_demonstration(kinesthetic_demo(n=300, robot="pepper_left_arm"))
    session, _ = service.create_session(SessionCreate.model_validate(
        {"demonstration_id": demo.id, "delta0": 0.02, "max_iterations": 9,
         "safety_check": "off", "search": search}))
    answers = iter([True, True, False, True, False, False, True, True, False])
    results = []
    while (current := service.get_session(session.id).current_proposal) is not None:
        result = service.label(session.id, current.n, LabelCreate(success=next(answers)))
        stored = service.get_session(session.id)
        assert result.session.history == []
        assert result.session == stored.model_copy(update={"history": []}), current.n
        results.append(result)
    assert len(results) == 9 and results[-1].done and results[-1].session.state == "done"
    assert results[-1].session.best_proposal_id is not None  # a success was kept


def test_each_label_is_heard_once_in_order_with_the_session_it_answers(
        store: Services) -> None:
    """A label's event goes with its write (with a relay, in the write's own statement):
    heard once per label, in order, carrying the session the label answered with."""
    service = store()
    demo = service.add_demonstration(kinesthetic_demo(n=300, robot="pepper_left_arm"))
    session, _ = service.create_session(SessionCreate.model_validate(
        {"demonstration_id": demo.id, "delta0": 0.02, "max_iterations": 4,
         "safety_check": "off"}))
    heard: list[dict] = []
    all_heard = threading.Event()

    def hear(event: str, data: dict) -> None:
        heard.append(data)
        if len(heard) == 4:
            all_heard.set()

    service.broker.watch(session.id, hear)
    answered = [service.label(session.id, n, LabelCreate(success=n % 2 == 0))
                for n in range(4)]
    assert all_heard.wait(30)
    assert [e["labelled"] for e in heard] == [0, 1, 2, 3]
    assert [e["session"] for e in heard] == [
        r.session.model_dump(mode="json", exclude={"history"}) for r in answered]


@pytest.mark.parametrize("same_answer", [True, False])
def test_a_label_taken_meanwhile_by_another_process_is_replayed(
        store: Services, monkeypatch: pytest.MonkeyPatch,
        same_answer: bool) -> None:
    """Two services over one store, as two server processes: while the first computes
    the next proposal, the second labels the same proposal. The first's write fails on
    the proposal's one label: the same answer is replayed (one label, one step), a
    different one is 409."""
    from forkful.errors import ConflictError
    from forkful.server.services import teaching_service

    first, second = store(), store()
    demo = first.add_demonstration(kinesthetic_demo(n=300, robot="pepper_left_arm"))
    session, _ = first.create_session(SessionCreate.model_validate(
        {"demonstration_id": demo.id, "delta0": 0.02, "safety_check": "off"}))
    propose = teaching_service.propose
    calls = []

    def meanwhile(*args, **kwargs):  # the first's next proposal; the second labels first
        calls.append(1)
        if len(calls) == 1:
            second.label(session.id, 0, LabelCreate(success=True))
        return propose(*args, **kwargs)

    monkeypatch.setattr(teaching_service, "propose", meanwhile)
    if same_answer:
        result = first.label(session.id, 0, LabelCreate(success=True))
        assert result.replayed and result.next_proposal is not None
        assert result.next_proposal.n == 1
    else:
        with pytest.raises(ConflictError, match="already labelled success"):
            first.label(session.id, 0, LabelCreate(success=False))
    stored = first.get_session(session.id)
    assert stored.iteration == 1 and [p.label for p in stored.history] == [True, None]
