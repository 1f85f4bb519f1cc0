"""The LISTEN/NOTIFY relay on a real PostgreSQL: order, large events, transactions."""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import func, select, text

sys.path.insert(0, str(Path(__file__).resolve().parent))
from postgres_fixture import postgres_server

from forkful.server.events.broker import EventBroker
from forkful.server.events.postgres import INLINE_BYTES, PostgresRelay
from forkful.server.storage.database import Database
from forkful.server.storage.models import EventPayloadRow


class Heard:
    """Stands in for a replica's broker: records what its relay delivers."""

    def __init__(self, expect: int) -> None:
        self.events: list[tuple[object, str]] = []
        self.expect, self.done = expect, threading.Event()

    def deliver(self, channel: object, message: str) -> None:
        self.events.append((channel, message))
        if len(self.events) >= self.expect:
            self.done.set()


@pytest.fixture(scope="module")
def db() -> Iterator[Database]:
    try:
        with postgres_server() as url:
            database = Database(url)
            database.create_all()
            yield database
            database.dispose()
    except RuntimeError as exc:
        pytest.skip(f"PostgreSQL could not be started here: {exc}")


def _relays(db: Database, expect: int) -> tuple[list[PostgresRelay], list[Heard]]:
    heard = [Heard(expect), Heard(expect)]
    relays = [PostgresRelay(db, h) for h in heard]  # type: ignore[arg-type]
    for relay in relays:
        relay.start()
    return relays, heard


def test_every_replica_hears_every_event_in_order(db: Database) -> None:
    relays, heard = _relays(db, 40)
    try:
        for i in range(40):
            relays[i % 2].send(7 if i % 3 else "feeding", f"event: e\ndata: {i}\n\n")
        for h in heard:
            assert h.done.wait(20)
        assert heard[0].events == heard[1].events
        assert [m for _, m in heard[0].events] == [f"event: e\ndata: {i}\n\n" for i in range(40)]
        assert {c for c, _ in heard[0].events} == {7, "feeding"}  # channel types survive
    finally:
        for relay in relays:
            relay.close()


def test_a_large_event_goes_through_the_table(db: Database) -> None:
    relays, heard = _relays(db, 1)
    big = "event: frame\ndata: " + "x" * (3 * INLINE_BYTES) + "\n\n"
    try:
        relays[0].send(3, big)
        assert heard[1].done.wait(20)
        assert heard[1].events == [(3, big)]
        with db.read_connection() as s:
            assert s.scalar(select(func.count()).select_from(EventPayloadRow)) >= 1
    finally:
        for relay in relays:
            relay.close()


def test_an_event_in_a_rolled_back_transaction_is_never_heard(db: Database) -> None:
    relays, heard = _relays(db, 1)
    try:
        with pytest.raises(RuntimeError), db.write_connection() as s:
            relays[0].send(1, "event: lost\ndata: {}\n\n", conn=s)
            raise RuntimeError("roll back")
        with db.write_connection() as s:
            relays[0].send(1, "event: kept\ndata: {}\n\n", conn=s)
            s.execute(text("SELECT 1"))
        assert heard[1].done.wait(20)
        assert [m for _, m in heard[1].events] == ["event: kept\ndata: {}\n\n"]
    finally:
        for relay in relays:
            relay.close()


def test_without_a_relay_an_event_is_delivered_after_its_commit(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'x.db'}")
    db.create_all()
    broker = EventBroker()
    seen: list[str] = []
    broker.deliver = lambda channel, message: seen.append(message)  # type: ignore[method-assign]
    with db.write_connection() as s:
        broker.publish(1, "label", {"n": 0}, conn=s)
        assert seen == []  # not before the commit: a reader would not see the change yet
    assert seen == ['event: label\ndata: {"n": 0}\n\n']
    with pytest.raises(RuntimeError), db.write_connection() as s:
        broker.publish(1, "label", {"n": 1}, conn=s)
        raise RuntimeError("roll back")
    assert len(seen) == 1


def test_the_relay_refuses_sqlite(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="PostgreSQL"):
        PostgresRelay(Database(f"sqlite:///{tmp_path / 'y.db'}"), EventBroker())
