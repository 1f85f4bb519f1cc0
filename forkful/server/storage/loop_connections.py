"""A few PostgreSQL connections of the event loop's own, for the two hot routes (issue 33).

A label and its samples used to hop to a worker thread for their statements, which
block. The hop cost more than its bookkeeping: the request's objects, made on the
event loop's core, were worked on by a thread on the other core. Measured in process
(two apps over one PostgreSQL, a label and its samples GET), the hop cost 1.0-1.3 ms of
a 5 ms label; pinned to one core, it cost nothing. So a plain label runs on the loop
and awaits its statements on these connections (psycopg's ``AsyncConnection``, in
autocommit as the store's reads are), while the loop serves other requests.

Each connection serves one request at a time and goes back to the pool after it; one
whose request failed in the middle of a statement, or that broke, is closed instead. A
connection idle for :data:`~forkful.server.storage.database.PING_AFTER_S` is pinged
before use, as the store's pooled ones are, so a restarted server costs no request.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import psycopg
from psycopg import AsyncConnection
from sqlalchemy.engine import Dialect, make_url

from forkful.server.storage.database import PING_AFTER_S, Database

#: Connections a replica's event loop keeps (beside the store's 30; see ``database``).
LOOP_CONNECTIONS = 6


def conninfo(url: str) -> str:
    """libpq's connection string for a SQLAlchemy PostgreSQL URL."""
    return make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)


class LoopConnections:
    """At most ``size`` connections to ``db``'s PostgreSQL, for coroutines of one event
    loop; :meth:`connection` lends one."""

    def __init__(self, db: Database, size: int = LOOP_CONNECTIONS) -> None:
        if db.is_sqlite:
            raise ValueError("LoopConnections is for PostgreSQL; SQLite's statements run "
                             "in worker threads")
        self.dialect: Dialect = db.engine.dialect
        self._conninfo = conninfo(db.engine.url.render_as_string(hide_password=False))
        self._idle: list[tuple[AsyncConnection, float]] = []  # (connection, idle since [s])
        self._slots = asyncio.Semaphore(size)
        self._closed = False

    async def _take(self) -> AsyncConnection:
        while self._idle:
            conn, since = self._idle.pop()  # the most recently used: its pages are warm
            if conn.closed:
                continue
            if time.monotonic() - since < PING_AFTER_S:
                return conn
            try:
                await conn.execute("SELECT 1")
                return conn
            except psycopg.Error:
                await conn.close()
        return await AsyncConnection.connect(self._conninfo, autocommit=True)

    @asynccontextmanager
    async def connection(self) -> AsyncIterator[AsyncConnection]:
        """A connection for the caller's statements, back in the pool afterwards."""
        if self._closed:
            raise RuntimeError("these loop connections are closed")
        async with self._slots:
            conn = await self._take()
            try:
                yield conn
            except BaseException:
                # A statement may be half sent (a cancelled request): never lend it again.
                await conn.close()
                raise
            if (self._closed or conn.closed
                    or conn.info.transaction_status != psycopg.pq.TransactionStatus.IDLE):
                await conn.close()
            else:
                self._idle.append((conn, time.monotonic()))

    async def close(self) -> None:
        """Close every idle connection (and each lent one as it comes back); the pool
        lends no more."""
        self._closed = True
        while self._idle:
            await self._idle.pop()[0].close()
