"""Reads and writes on a real PostgreSQL: reads in autocommit, writes still transactions,
on the same pooled connections."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from postgres_fixture import postgres_server
from sqlalchemy import select, text

from forkful.server.storage.database import Database
from forkful.server.storage.models import EventPayloadRow


@pytest.fixture(scope="module")
def db() -> Iterator[Database]:
    try:
        cm = postgres_server()
        url = cm.__enter__()
    except RuntimeError as exc:
        pytest.skip(f"PostgreSQL could not be started here: {exc}")
    database = Database(url)
    database.create_all()
    yield database
    database.dispose()
    cm.__exit__(None, None, None)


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
    """The pool hands the same connections to reads and writes: autocommit must not
    follow a connection from a read into a write."""
    for _ in range(3):  # every pooled connection has served a read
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


def test_a_connection_is_pinged_only_after_idling(db: Database, monkeypatch) -> None:
    """Issue 33: no ``SELECT 1`` before each use of a connection that was in use a moment
    ago (``pool_pre_ping`` sent one at every checkout, several a label), and one that
    idled is pinged, so a connection the server dropped meanwhile is replaced unseen."""
    from forkful.server.storage import database

    pings: list[int] = []
    ping = db.engine.dialect.do_ping
    monkeypatch.setattr(db.engine.dialect, "do_ping", lambda c: (pings.append(1), ping(c))[1])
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
