"""Reads and writes on a real PostgreSQL: reads in autocommit on a pool of their own, writes
still transactions on theirs."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from postgres_fixture import postgres_store
from sqlalchemy import select, text

from forkful.server.storage.database import Database
from forkful.server.storage.models import EventPayloadRow


@pytest.fixture(scope="module")
def db() -> Iterator[Database]:
    with postgres_store() as database:
        yield database


def _in_transaction(conn) -> bool:
    return conn.execute(text("SELECT now() = statement_timestamp()")).scalar() is False


def test_a_read_opens_no_transaction_and_a_write_does(db: Database) -> None:
    with db.read_connection() as conn:
        assert conn.connection.dbapi_connection.autocommit
        assert not _in_transaction(conn)  # now() is this statement's own time
    with db.read() as s:
        assert s.connection().connection.dbapi_connection.autocommit
    with db.write_connection() as conn:
        assert not conn.connection.dbapi_connection.autocommit
        conn.execute(text("SELECT pg_sleep(0.01)"))
        assert _in_transaction(conn)  # now() is the transaction's start, before the sleep


def test_a_connection_back_from_a_read_still_rolls_a_failed_write_back(db: Database) -> None:
    """Autocommit never follows a connection from a read into a write."""
    for _ in range(3):  # reads first
        with db.read_connection() as conn:
            conn.execute(select(EventPayloadRow.id)).all()
    with pytest.raises(RuntimeError, match="the write fails"), db.write_connection() as conn:
        conn.execute(EventPayloadRow.__table__.insert().values(body="never kept"))
        raise RuntimeError("the write fails")
    with pytest.raises(RuntimeError, match="the write fails"), db.write() as s:
        s.add(EventPayloadRow(body="never kept either"))
        s.flush()
        raise RuntimeError("the write fails")
    with db.read_connection() as conn:
        kept = conn.execute(select(EventPayloadRow.body)).scalars().all()
    assert "never kept" not in kept and "never kept either" not in kept


def test_a_read_sets_no_isolation_level_at_checkout(db: Database, monkeypatch) -> None:
    """The read pool's connections are in autocommit from the start, so a read does not
    switch a connection's mode when it takes it and back when it returns it (as one pool
    shared with the writes did: 12 µs of CPU a read)."""
    dialect = type(db.engine.dialect)
    switched: list[object] = []
    setter = dialect.set_isolation_level
    monkeypatch.setattr(dialect, "set_isolation_level",
                        lambda self, c, level: (switched.append(level), setter(self, c, level))[1])
    reset = dialect.reset_isolation_level
    monkeypatch.setattr(dialect, "reset_isolation_level",
                        lambda self, c: (switched.append("reset"), reset(self, c))[1])
    for _ in range(3):
        with db.read_connection() as conn:
            assert conn.execute(text("SELECT 7")).scalar() == 7
        with db.read() as s:
            assert s.execute(text("SELECT 8")).scalar() == 8
    assert switched == []


def test_a_connection_is_pinged_only_after_idling(db: Database, monkeypatch) -> None:
    """Issue 33: no ``SELECT 1`` before each use of a connection that was in use a moment
    ago (``pool_pre_ping`` sent one at every checkout, several a label), and one that
    idled is pinged, so a connection the server dropped meanwhile is replaced unseen."""
    from forkful.server.storage import database

    pings: list[int] = []
    dialect = type(db.engine.dialect)  # (the read and write pools' dialects alike)
    ping = dialect.do_ping
    monkeypatch.setattr(dialect, "do_ping", lambda self, c: (pings.append(1), ping(self, c))[1])
    monkeypatch.setattr(database, "PING_AFTER_S", 1e9)  # never idle long enough
    for _ in range(5):
        with db.read_connection() as conn:
            conn.execute(text("SELECT 1"))
    assert pings == []
    monkeypatch.setattr(database, "PING_AFTER_S", 0.0)  # every pooled connection is old
    with db.write_connection() as conn:  # the server drops every other connection
        conn.execute(text("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE "
                          "pid <> pg_backend_pid() AND usename = current_user"))
    for _ in range(3):  # each checkout pings; a dead connection is replaced, not handed out
        with db.read_connection() as conn:
            assert conn.execute(text("SELECT 42")).scalar() == 42
    assert len(pings) >= 3
