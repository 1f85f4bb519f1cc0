"""The event loop's own PostgreSQL connections (storage/loop_connections.py)."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator

import pytest
from postgres_fixture import postgres_store
from sqlalchemy.exc import DBAPIError

from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.database import Database
from forkful.server.storage.loop_connections import LoopConnections, conninfo


@pytest.fixture(scope="module")
def db() -> Iterator[Database]:
    with postgres_store() as store:
        yield store


def test_the_connection_string_is_the_stores(db: Database) -> None:
    """libpq's string names the store's server, user and database, and SQLite has none."""
    url = db.engine.url
    info = conninfo(url.render_as_string(hide_password=False))
    assert info.startswith("postgresql://") and f":{url.port}/{url.database}" in info
    with pytest.raises(ValueError, match="PostgreSQL"):
        LoopConnections(Database("sqlite://"))


def test_a_connection_that_failed_is_never_lent_again(db: Database) -> None:
    """A statement's error on a loop connection is SQLAlchemy's error, as the driver's
    is in a thread; the connection goes back only when it is clean, and a closed pool
    closes what comes back and lends nothing."""
    async def check(conns: LoopConnections) -> None:
        async with conns.connection() as conn:
            first = conn
            await conn.execute("SELECT 1")
        async with conns.connection() as conn:
            assert conn is first  # clean: lent again
        with pytest.raises(DBAPIError):
            async with conns.connection() as conn:
                await TeachingService._HISTORY.all_async(conn, conns.dialect,
                                                         {"session_id": "not a number"})
        assert first.closed  # failed in its statement: closed, not lent again
        async with conns.connection() as conn:
            assert conn is not first and not conn.closed
            await conns.close()  # (a server shutting down while a request is in flight)
        assert conn.closed  # closed as it came back
        with pytest.raises(RuntimeError, match="closed"):
            async with conns.connection():
                pass

    async def run() -> None:
        await check(LoopConnections(db))

    asyncio.run(run())


def test_an_idle_connection_the_server_dropped_costs_no_request(
        db: Database, monkeypatch: pytest.MonkeyPatch) -> None:
    """An idle connection is pinged before it is lent: one the server ended (a restart,
    an idle timeout) is replaced, and the caller's statement runs."""
    from forkful.server.storage import loop_connections

    monkeypatch.setattr(loop_connections, "PING_AFTER_S", 0.0)

    async def check(conns: LoopConnections) -> None:
        async with conns.connection() as conn:
            first = conn
            pid = conn.info.backend_pid
        async with await type(first).connect(loop_connections.conninfo(
                db.engine.url.render_as_string(hide_password=False)), autocommit=True) as other:
            # (with a timeout it returns once the backend is gone: no race with the ping)
            await other.execute("SELECT pg_terminate_backend(%s, 30000)", (pid,))
        async with conns.connection() as conn:
            assert conn is not first and conn.info.backend_pid != pid
            assert await (await conn.execute("SELECT 41 + 1")).fetchone() == (42,)
        await conns.close()

    asyncio.run(check(LoopConnections(db)))
