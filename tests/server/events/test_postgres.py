"""The LISTEN/NOTIFY relay on a real PostgreSQL: order, large events, transactions, and
each replica hearing only the channels it listens to."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from sqlalchemy import func, select, text

sys.path.insert(0, str(Path(__file__).resolve().parent))
from postgres_fixture import postgres_server

from forkful.server.events.broker import EventBroker
from forkful.server.events.postgres import INLINE_BYTES, PostgresRelay, pg_channel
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


@contextmanager
def _relays(db: Database, expect: int, channels: tuple[object, ...] = (1, 3, 7, "feeding")
            ) -> Iterator[tuple[list[PostgresRelay], list[Heard]]]:
    """Two relays (as two replicas) that listen to ``channels`` from their start, closed
    after the block."""
    heard = [Heard(expect), Heard(expect)]
    relays = [PostgresRelay(db, h) for h in heard]  # type: ignore[arg-type]
    try:
        for relay in relays:
            for channel in channels:
                relay.want(channel)
            relay.start()
        yield relays, heard
    finally:
        for relay in relays:
            relay.close()


def test_every_replica_hears_every_event_in_order(db: Database) -> None:
    with _relays(db, 40) as (relays, heard):
        for i in range(40):
            relays[i % 2].send(7 if i % 3 else "feeding", f"event: e\ndata: {i}\n\n")
        for h in heard:
            assert h.done.wait(20)
        assert heard[0].events == heard[1].events
        assert [m for _, m in heard[0].events] == [f"event: e\ndata: {i}\n\n" for i in range(40)]
        assert {c for c, _ in heard[0].events} == {7, "feeding"}  # channel types survive


def test_a_large_event_goes_through_the_table(db: Database) -> None:
    with _relays(db, 1) as (relays, heard):
        big = "event: frame\ndata: " + "x" * (3 * INLINE_BYTES) + "\n\n"
        relays[0].send(3, big)
        assert heard[1].done.wait(20)
        assert heard[1].events == [(3, big)]
        with db.read_connection() as s:
            assert s.scalar(select(func.count()).select_from(EventPayloadRow)) >= 1


def test_an_event_in_a_rolled_back_transaction_is_never_heard(db: Database) -> None:
    with _relays(db, 1) as (relays, heard):
        with pytest.raises(RuntimeError), db.write_connection() as s:
            relays[0].send(1, "event: lost\ndata: {}\n\n", conn=s)
            raise RuntimeError("roll back")
        with db.write_connection() as s:
            relays[0].send(1, "event: kept\ndata: {}\n\n", conn=s)
            s.execute(text("SELECT 1"))
        assert heard[1].done.wait(20)
        assert [m for _, m in heard[1].events] == ["event: kept\ndata: {}\n\n"]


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


def test_a_replica_hears_only_the_channels_it_listens_to(db: Database) -> None:
    """A channel is heard from the moment ``listening_to`` says so, and only where it is
    wanted: a replica that wants nothing is woken by nothing, and a channel dropped as
    often as it was wanted is heard no more."""
    with _relays(db, 3, channels=()) as (relays, heard):
        watcher, idle = relays
        watcher.want(7)
        watcher.want(7)  # two streams of one session
        watcher.listening_to(7).result(timeout=20)
        relays[1].send(7, "event: e\ndata: 0\n\n")
        relays[1].send(8, "event: e\ndata: unwatched\n\n")
        watcher.drop(7)  # one stream left: still heard
        watcher.listening_to(7).result(timeout=20)
        relays[1].send(7, "event: e\ndata: 1\n\n")
        watcher.drop(7)
        watcher.want(9)  # (applied after the drop: its wait follows the UNLISTEN)
        watcher.listening_to(9).result(timeout=20)
        relays[1].send(7, "event: e\ndata: dropped\n\n")
        relays[1].send(9, "event: e\ndata: 2\n\n")
        assert heard[0].done.wait(20)
        assert heard[0].events == [(7, "event: e\ndata: 0\n\n"), (7, "event: e\ndata: 1\n\n"),
                                   (9, "event: e\ndata: 2\n\n")]
        assert idle.received == 0 and heard[1].events == []
        assert watcher.received == 3


def test_a_listener_that_lost_its_connection_listens_again_to_what_it_wants(
        db: Database) -> None:
    with _relays(db, 1, channels=(5,)) as (relays, heard):
        with db.write_connection() as s:
            killed = s.execute(text(
                "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE query LIKE "
                "'LISTEN %' AND pid <> pg_backend_pid()")).scalars().all()
        assert len(killed) == 2 and all(killed)
        deadline = time.monotonic() + 30
        while not all(r.connects == 2 for r in relays):  # (each waits RECONNECT_S first)
            assert time.monotonic() < deadline, [r.connects for r in relays]
            time.sleep(0.05)
        # Listening again: once it says so, an event sent is heard.
        relays[0].listening_to(5).result(timeout=30)
        relays[1].listening_to(5).result(timeout=30)
        relays[0].send(5, "event: e\ndata: after\n\n")
        assert heard[1].done.wait(20) and heard[0].done.wait(20)
        assert heard[1].events == [(5, "event: e\ndata: after\n\n")]


@pytest.mark.parametrize("channel", [12, "feeding", "run-calls", "Ünïcode name", "x" * 200])
def test_every_channel_has_a_postgresql_name_it_can_be_heard_by(
        db: Database, channel: object) -> None:
    name = pg_channel(channel)
    assert len(name.encode()) <= 63 and name.startswith("forkful:")
    with _relays(db, 1, channels=(channel,)) as (relays, heard):
        relays[0].send(channel, "event: e\ndata: {}\n\n")
        assert heard[1].done.wait(20)
        assert heard[1].events == [(channel, "event: e\ndata: {}\n\n")]


def test_a_delivery_that_fails_does_not_end_the_listening(db: Database) -> None:
    """A watcher that raises (its own fault) is logged; the listener hears on, so a STOP
    sent after it still gets through."""
    with _relays(db, 1, channels=("control",)) as (relays, heard):
        faulty = relays[1].broker

        def deliver(channel: object, message: str) -> None:
            faulty.deliver = Heard.deliver.__get__(heard[1])  # type: ignore[method-assign]
            raise RuntimeError("a watcher's fault")

        faulty.deliver = deliver  # type: ignore[method-assign]
        relays[0].send("control", "event: first\ndata: {}\n\n")
        relays[0].send("control", "event: stop\ndata: {}\n\n")
        assert heard[1].done.wait(20)
        assert heard[1].events == [("control", "event: stop\ndata: {}\n\n")]
        assert relays[1].listening


def test_a_wait_given_up_is_forgotten(db: Database) -> None:
    """A stream that stopped waiting for an unwanted channel (its future cancelled)
    leaves nothing in the relay once it syncs again."""
    with _relays(db, 1, channels=()) as (relays, _):
        gave_up = relays[0].listening_to(11)  # never wanted: would wait forever
        assert gave_up.cancel()
        relays[0].want(12)
        relays[0].listening_to(12).result(timeout=20)
        assert relays[0]._waiters == []
