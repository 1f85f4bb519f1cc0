"""Engines and transactions for SQLite (embedded default) and PostgreSQL, one code path.

SQLite runs in WAL mode with ``synchronous=FULL``, so a label is on disk when the
request that gave it returns, even if the process is killed right after. Write
transactions on SQLite start with ``BEGIN IMMEDIATE`` so two writers never deadlock
on a lock upgrade; on PostgreSQL a label's unique key orders racing labellers.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path

from sqlalchemy import Connection, Engine, create_engine, event, text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import DisconnectionError
from sqlalchemy.orm import Session, sessionmaker

from forkful.errors import ForkfulError
from forkful.server.storage.migrations import migrate

STARTUP_LOCK = 7_311_001  # advisory lock key: creating tables and first-start seeding
PING_AFTER_S = 5.0  # [s] a pooled PostgreSQL connection idle this long is pinged before use
#: A replica's PostgreSQL connections, (pooled, overflow): 30 at most in all, with the
#: reads (a request's token and session, a label's one-statement write, the samples) in
#: autocommit, and the write transactions; and 6 more of its event loop's
#: (``loop_connections``), for the plain labels and samples.
READ_POOL = (6, 14)
WRITE_POOL = (4, 6)


class Database:
    """An engine plus read and write session factories."""

    def __init__(self, url: str) -> None:
        try:
            parsed = make_url(url)
        except Exception as exc:
            raise ForkfulError(f"cannot parse database URL {url!r}: {exc}") from None
        self.url = url
        #: The URL with any password masked, for logs and banners.
        self.safe_url = parsed.render_as_string(hide_password=True)
        self.is_sqlite = parsed.get_backend_name() == "sqlite"
        if self.is_sqlite:
            if parsed.database and parsed.database != ":memory:":
                Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
            self.engine = create_engine(url, connect_args={"check_same_thread": False,
                                                           "timeout": 30})
            self._sqlite_pragmas(self.engine)
            self._reader = self.engine
        else:
            if parsed.drivername == "postgresql":  # use psycopg 3, which Forkful depends on
                url = parsed.set(drivername="postgresql+psycopg").render_as_string(False)
            self.engine = create_engine(url, pool_size=WRITE_POOL[0], max_overflow=WRITE_POOL[1])
            # Reads run in autocommit. At READ COMMITTED each statement is its own
            # snapshot, in a transaction or not, so this changes nothing a read sees. It
            # drops a BEGIN and a ROLLBACK round trip from every read (a request's token,
            # its session). Writes are transactions as before. The reads have a pool of
            # their own, whose connections are in autocommit from the start: one pool for
            # both would switch a connection's mode at every checkout and back at every
            # return, 12 µs of CPU a read (21 µs a checkout against 9).
            self._reader = create_engine(url, isolation_level="AUTOCOMMIT",
                                         pool_size=READ_POOL[0], max_overflow=READ_POOL[1])
            for engine in (self.engine, self._reader):
                self._ping_when_idle(engine)
        # SQLite has one writer at a time; queueing writers here, rather than in SQLite's
        # sleeping busy handler, keeps the wait short and fair under many clients.
        self._write_lock = threading.Lock() if self.is_sqlite else None
        self._held = threading.local()  # the advisory locks this thread holds
        self._read = sessionmaker(self._reader, expire_on_commit=False)
        self._write = sessionmaker(self.engine.execution_options(forkful_write=True),
                                   expire_on_commit=False)

    @staticmethod
    def _ping_when_idle(engine: Engine) -> None:
        """Check a pooled connection before use only when it has been idle a while.

        SQLAlchemy's ``pool_pre_ping`` sends ``SELECT 1`` at every checkout: a round trip
        and a statement on both ends, three or four times a label. A connection back in
        the pool within ``PING_AFTER_S`` was in use a moment ago; an older one (the
        server may have restarted since) is pinged, and a dead one is replaced before
        anyone uses it. One found closed locally is replaced without a round trip."""

        @event.listens_for(engine, "checkin")
        def _checkin(_dbapi_conn, record) -> None:  # type: ignore[no-untyped-def]
            record.info["returned_at"] = time.monotonic()

        @event.listens_for(engine, "checkout")
        def _checkout(dbapi_conn, record, _proxy) -> None:  # type: ignore[no-untyped-def]
            if getattr(dbapi_conn, "closed", False) or getattr(dbapi_conn, "broken", False):
                raise DisconnectionError("the connection was closed")
            returned = record.info.get("returned_at")
            if returned is None or time.monotonic() - returned < PING_AFTER_S:
                return  # new, or in use a moment ago
            try:
                engine.dialect.do_ping(dbapi_conn)  # what pool_pre_ping does, in autocommit
            except Exception as error:  # the pool replaces it and checks out another
                raise DisconnectionError(str(error)) from error

    @staticmethod
    def _sqlite_pragmas(engine: Engine) -> None:
        @event.listens_for(engine, "connect")
        def _connect(dbapi_conn, _record) -> None:  # type: ignore[no-untyped-def]
            dbapi_conn.isolation_level = None  # we issue BEGIN ourselves
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA synchronous=FULL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

        @event.listens_for(engine, "begin")
        def _begin(conn) -> None:  # type: ignore[no-untyped-def]
            write = conn.get_execution_options().get("forkful_write", False)
            conn.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")

    def create_all(self) -> list[int]:
        """Create any missing tables and migrate old ones; returns migrations applied.
        Replicas starting together take turns (:meth:`exclusive`)."""
        with self.exclusive():
            return migrate(self.engine)

    @contextmanager
    def exclusive(self, key: int = STARTUP_LOCK) -> Iterator[None]:
        """One process at a time in the block: a PostgreSQL advisory lock, held on a
        connection of its own (SQLite has one process, so nothing to take)."""
        held: set[int] = self._held.__dict__.setdefault("keys", set())
        if self.is_sqlite or key in held:  # (re-entered by the thread holding it)
            yield
            return
        with self.engine.connect() as conn:
            conn.execute(text("SELECT pg_advisory_lock(:key)"), {"key": key})
            conn.commit()
            held.add(key)
            try:
                yield
            finally:
                held.discard(key)
                conn.execute(text("SELECT pg_advisory_unlock(:key)"), {"key": key})
                conn.commit()

    @contextmanager
    def read(self) -> Iterator[Session]:
        """A session for reading (rolled back at the end; autocommit on PostgreSQL)."""
        with self._read() as session:
            yield session

    @contextmanager
    def write(self) -> Iterator[Session]:
        """A write transaction, committed on success and rolled back on any error."""
        if self._write_lock is None:
            with self._write() as session, session.begin():
                yield session
            return
        with self._write_lock, self._write() as session, session.begin():
            yield session

    @contextmanager
    def read_connection(self) -> Iterator[Connection]:
        """A Core connection for reading (no ORM), closed at the end."""
        with self._reader.connect() as conn:
            yield conn

    @contextmanager
    def statement_connection(self) -> Iterator[Connection]:
        """A Core connection on PostgreSQL in autocommit: each statement commits on its
        own, so a write made of one statement (its parts in data-modifying CTEs) costs
        no BEGIN and no COMMIT round trip. SQLite's writes take :meth:`write_connection`."""
        if self.is_sqlite:
            raise ForkfulError("statement_connection is for PostgreSQL; SQLite writes take "
                               "write_connection")
        with self._reader.connect() as conn:
            yield conn

    @contextmanager
    def write_connection(self) -> Iterator[Connection]:
        """A Core write transaction: committed on success, rolled back on any error.

        Callables appended to ``conn.info["after_commit"]`` run once it has committed
        (the event broker delivers there what the transaction changed).
        """
        engine = self._write.kw["bind"]
        after: list[Callable[[], None]] = []
        with self._write_lock or nullcontext(), engine.begin() as conn:
            conn.info["after_commit"] = after
            try:
                yield conn
            finally:
                conn.info.pop("after_commit", None)
        for callback in after:
            callback()

    def dispose(self) -> None:
        """Close every pooled connection."""
        self.engine.dispose()
        if self._reader is not self.engine:
            self._reader.dispose()
