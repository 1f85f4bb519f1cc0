"""A hot statement, compiled once and run straight on PostgreSQL's driver.

SQLAlchemy's execution of a compiled, cached statement still builds an execution
context and a result for every call, and asks psycopg for the cursor's description,
which makes a column object for every column of every row set: 35 µs a statement
here, three times psycopg's own 12 µs for the round trip. A label runs five such
statements (its token, its session and proposal, the session's successes, its write,
and the samples the client fetches next), so that was 0.2 ms of a label's CPU for no
work (issue 33).

:class:`DriverStatement` keeps the statement a SQLAlchemy Core construct, so it is
defined, typed and checked as every other, and compiles it once per dialect. On
PostgreSQL it runs the compiled SQL on the connection's own psycopg cursor, with
SQLAlchemy's bind processors for the values that have one (JSON) and psycopg's types
for the rows (the same as SQLAlchemy returns there: its PostgreSQL types leave result
values to psycopg). A driver error is raised as SQLAlchemy's own exception
(:class:`~sqlalchemy.exc.IntegrityError` for a taken unique key), and a lost
connection is invalidated, as SQLAlchemy's execution does. On SQLite it is
SQLAlchemy's ``Connection.execute``.

``binary=True`` asks PostgreSQL for the rows in its binary format. For a row with a
proposal's 80 kB of positions that spares the server their hex encoding and the client
its decoding: 0.43 → 0.13 ms of wall time a read, 0.30 → 0.08 ms of the server's CPU and
0.18 → 0.06 ms of the client's (measured alone with psycopg).

Rows answer by attribute and ``_asdict()`` on both stores; the tests compare them with
SQLAlchemy's rows for every hot statement. :meth:`DriverStatement.all_async` runs the
same SQL on one of the event loop's own connections (``loop_connections``), awaited.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any, LiteralString, cast

import psycopg
from psycopg import AsyncConnection, pq
from psycopg.rows import namedtuple_row
from sqlalchemy import Connection
from sqlalchemy.engine import Dialect
from sqlalchemy.exc import DBAPIError
from sqlalchemy.sql import ClauseElement, Executable
from sqlalchemy.sql.compiler import SQLCompiler

#: The SQL, and each parameter's name with its bind processor (or None).
_Compiled = tuple[str, tuple[tuple[str, Any], ...]]


class DriverStatement:
    """``statement`` (a Core construct with named ``bindparam`` s), run on the driver's
    cursor on PostgreSQL (its rows in the binary format with ``binary``) and by
    SQLAlchemy elsewhere."""

    def __init__(self, statement: Executable, binary: bool = False) -> None:
        self.statement = statement
        self.binary = binary
        self._compiled: dict[str, _Compiled] = {}  # by dialect name
        self._lock = threading.Lock()

    def _compile(self, dialect: Dialect) -> _Compiled:
        compiled = self._compiled.get(dialect.name)
        if compiled is None:
            with self._lock:
                sql = cast(SQLCompiler, cast(ClauseElement, self.statement).compile(
                    dialect=dialect))
                processors = sql._bind_processors  # SQLAlchemy's own, by parameter name
                compiled = (sql.string, tuple((name, processors.get(name))
                                              for name in sql.bind_names.values()))
                self._compiled[dialect.name] = compiled
        return compiled

    def _values(self, dialect: Dialect, params: Mapping[str, Any]) -> tuple[str, dict]:
        """The compiled SQL and its parameters, bind-processed."""
        sql, binds = self._compile(dialect)
        return sql, {name: params[name] if proc is None else proc(params[name])
                     for name, proc in binds}

    @staticmethod
    def _rows_of(cursor: Any) -> bool:
        """Whether the cursor's statement returned rows (asked of its result: its
        description would make an object a column)."""
        result = cursor.pgresult
        return result is not None and result.status == pq.ExecStatus.TUPLES_OK

    def all(self, conn: Connection, params: Mapping[str, Any]) -> list[Any]:
        """Every row (an empty list for a statement that returns none)."""
        if conn.dialect.name != "postgresql":
            result = conn.execute(self.statement, dict(params))
            return list(result.all()) if result.returns_rows else []
        sql, values = self._values(conn.dialect, params)
        fairy = conn.connection  # the pooled connection SQLAlchemy checked out
        driver = fairy.driver_connection
        assert driver is not None
        error_class = conn.dialect.loaded_dbapi.Error
        try:
            with driver.cursor(row_factory=namedtuple_row) as cursor:
                cursor.execute(sql, values, binary=self.binary)
                return cursor.fetchall() if self._rows_of(cursor) else []
        except error_class as error:
            if conn.dialect.is_disconnect(error, fairy.dbapi_connection, None):
                conn.invalidate(error)
            raise DBAPIError.instance(sql, values, error, error_class,
                                      dialect=conn.dialect) from error

    async def all_async(self, conn: AsyncConnection, dialect: Dialect,
                        params: Mapping[str, Any]) -> list[Any]:
        """:meth:`all` on one of the event loop's own PostgreSQL connections
        (:mod:`forkful.server.storage.loop_connections`), compiled for ``dialect`` (the
        store's): the same SQL, values and rows, and the same errors as SQLAlchemy's."""
        sql, values = self._values(dialect, params)
        try:
            async with conn.cursor(row_factory=namedtuple_row) as cursor:
                # (SQLAlchemy's compiled SQL: no text from a request is in it)
                await cursor.execute(cast(LiteralString, sql), values, binary=self.binary)
                return await cursor.fetchall() if self._rows_of(cursor) else []
        except psycopg.Error as error:
            raise DBAPIError.instance(sql, values, error, psycopg.Error,
                                      dialect=dialect) from error

    def first(self, conn: Connection, params: Mapping[str, Any]) -> Any:
        """The first row, or None."""
        rows = self.all(conn, params)
        return rows[0] if rows else None

    def one_or_none(self, conn: Connection, params: Mapping[str, Any]) -> Any:
        """The one row, or None; more than one is an error (as SQLAlchemy's)."""
        return _one_or_none(self.all(conn, params))

    async def first_async(self, conn: AsyncConnection, dialect: Dialect,
                          params: Mapping[str, Any]) -> Any:
        """:meth:`first`, awaited (see :meth:`all_async`)."""
        rows = await self.all_async(conn, dialect, params)
        return rows[0] if rows else None

    async def one_or_none_async(self, conn: AsyncConnection, dialect: Dialect,
                                params: Mapping[str, Any]) -> Any:
        """:meth:`one_or_none`, awaited (see :meth:`all_async`)."""
        return _one_or_none(await self.all_async(conn, dialect, params))


def _one_or_none(rows: list[Any]) -> Any:
    if len(rows) > 1:
        raise LookupError(f"{len(rows)} rows where one at most was expected")
    return rows[0] if rows else None
