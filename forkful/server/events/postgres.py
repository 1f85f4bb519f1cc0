"""Events between replicas over PostgreSQL ``LISTEN/NOTIFY``.

Every replica's broker sends an event as a ``NOTIFY`` on its channel's own PostgreSQL
channel (:func:`pg_channel`: a session's, ``feeding``'s, a STOP's), and listens, on
one connection, to the channels it has a use for: those with an open stream here
(:meth:`PostgresRelay.want` as a stream's first subscriber comes, :meth:`PostgresRelay.drop`
as its last goes) and those a part of the process watches for good (a STOP, the run
board's calls). So a replica hears only what it delivers, and a label costs the
replicas that nobody watches it on nothing; when every replica heard every event, a
label cost each of N replicas a wake-up (issue 33, ``docs/scaling.md``).

A notification sent inside a write transaction goes out with its commit, and
PostgreSQL delivers a connection's notifications in commit order: every replica hears
the events of a channel in the order their changes committed. A stream is in place
before its page's state is read (:meth:`PostgresRelay.listening_to`), so no event after
that state is missed.

A notification carries at most 8000 bytes. A larger event is stored in
``event_payloads`` and the notification names its row (rows older than an hour are
pruned). Notifications sent while a replica's listener is reconnecting are lost to
that replica, as SSE events are to a client that reconnects: pages re-read the state
they show when their stream opens.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import re
import selectors
import socket
import threading
from collections import Counter
from collections.abc import Hashable
from concurrent.futures import Future
from datetime import timedelta
from typing import LiteralString

import psycopg
from psycopg import sql
from sqlalchemy import Connection, delete, insert, select, text
from sqlalchemy.engine import make_url

from forkful.server.events.broker import EventBroker
from forkful.server.storage.database import Database
from forkful.server.storage.models import EventPayloadRow, utcnow

log = logging.getLogger(__name__)

PREFIX = "forkful:"  # of every PostgreSQL channel the relay uses
INLINE_BYTES = 7900  # [bytes] below PostgreSQL's 8000-byte payload limit, with room
PRUNE_AFTER = timedelta(hours=1)
RECONNECT_S = 1.0  # [s] wait before listening again after the connection dropped
IDLE_S = 0.5  # [s] the listener looks at its stop flag this often when nothing comes
LISTEN_BATCH = 500  # channels a LISTEN or UNLISTEN round trip names at most
_PLAIN = re.compile(r"[a-z0-9_-]{1,40}")


def libpq_url(url: str) -> str:
    """``url`` (a SQLAlchemy URL, any PostgreSQL driver) as a libpq connection string."""
    return make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)


def pg_channel(channel: Hashable) -> str:
    """The PostgreSQL channel of a broker's channel (a session id, or a name such as
    ``"feeding"``): readable for those, a digest for anything else, always under
    PostgreSQL's 63-byte limit on a name."""
    if isinstance(channel, int) and not isinstance(channel, bool):
        return f"{PREFIX}s{channel}"
    if isinstance(channel, str) and _PLAIN.fullmatch(channel):
        return PREFIX + channel
    return PREFIX + "#" + hashlib.sha256(repr(channel).encode()).hexdigest()[:32]


def _payload(channel: Hashable, message: str) -> str:
    """A notification's payload: the broker's channel and the formatted event."""
    return json.dumps({"c": channel, "m": message})


def _fits(payload: str) -> bool:
    """Whether ``payload`` goes inline in a notification (else it is stored)."""
    return len(payload.encode()) <= INLINE_BYTES


def _commands(verb: LiteralString, names: list[str]) -> list[sql.Composed]:
    """``LISTEN`` or ``UNLISTEN`` of ``names``, a few hundred to a round trip."""
    return [sql.SQL("; ").join(sql.SQL(verb + " {}").format(sql.Identifier(n))
                               for n in names[i:i + LISTEN_BATCH])
            for i in range(0, len(names), LISTEN_BATCH)]


class PostgresRelay:
    """Sends a broker's events to every replica and delivers to it those of the channels
    it listens to."""

    def __init__(self, db: Database, broker: EventBroker) -> None:
        if db.is_sqlite:
            raise ValueError("the PostgreSQL relay needs a PostgreSQL store")
        self.db, self.broker = db, broker
        self._conninfo = libpq_url(db.url)
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self._big = 0
        self.received = 0  # notifications heard (for health and tests)
        self.connects = 0  # listening connections made (the first, and each again)
        self._lock = threading.Lock()
        self._wanted: Counter[str] = Counter()  # PostgreSQL channel -> its wants
        self._listened: set[str] = set()  # what the listening connection listens to
        self._waiters: list[tuple[str, Future[None]]] = []
        self._asked = self._synced = 0  # changes asked for, and made (under the lock)
        self._wake_r, self._wake_w = socket.socketpair()
        for end in (self._wake_r, self._wake_w):
            end.setblocking(False)

    # -- sending ------------------------------------------------------------------
    def send(self, channel: Hashable, message: str, conn: Connection | None = None) -> None:
        """NOTIFY every replica that listens to ``channel``; inside ``conn``'s
        transaction (sent at its commit) if given, else in a transaction of its own."""
        if conn is not None:
            self._notify(conn, channel, message)
            return
        with self.db.write_connection() as own:
            self._notify(own, channel, message)

    def notice(self, channel: Hashable, message: str) -> tuple[str, str] | None:
        """The notification of ``message`` (its PostgreSQL channel and payload) when it
        fits in one; None when it must be stored (:meth:`send` does)."""
        payload = _payload(channel, message)
        return (pg_channel(channel), payload) if _fits(payload) else None

    def _notify(self, conn: Connection, channel: Hashable, message: str) -> None:
        payload = _payload(channel, message)
        if not _fits(payload):
            row = conn.execute(insert(EventPayloadRow).values(body=payload, created_at=utcnow())
                               .returning(EventPayloadRow.id)).scalar_one()
            payload = json.dumps({"ref": row})
            self._big += 1
            if self._big % 100 == 0:
                conn.execute(delete(EventPayloadRow).where(
                    EventPayloadRow.created_at < utcnow() - PRUNE_AFTER))
        conn.execute(text("SELECT pg_notify(:channel, :payload)"),
                     {"channel": pg_channel(channel), "payload": payload})

    # -- what this replica listens to ---------------------------------------------
    def want(self, channel: Hashable) -> None:
        """Listen to ``channel`` (each want is dropped once; see :meth:`listening_to`)."""
        name = pg_channel(channel)
        with self._lock:
            self._wanted[name] += 1
            changed = self._wanted[name] == 1
            self._asked += changed
        if changed:
            self._wake()

    def drop(self, channel: Hashable) -> None:
        """Give back one :meth:`want` of ``channel``; the last one stops listening."""
        name = pg_channel(channel)
        with self._lock:
            if self._wanted[name] > 1:
                self._wanted[name] -= 1
                return
            self._wanted.pop(name, None)
            self._asked += 1
        self._wake()

    def listening_to(self, channel: Hashable) -> Future[None]:
        """Done once the listening connection listens to ``channel`` (wanted first):
        from then on no event of it is missed while the connection holds."""
        name, heard = pg_channel(channel), Future[None]()
        with self._lock:
            if self._ready.is_set() and name in self._listened:
                heard.set_result(None)
                return heard
            self._waiters.append((name, heard))
            self._asked += 1
        self._wake()
        return heard

    def _wake(self) -> None:
        # (BlockingIOError: a wake-up is pending already; OSError: closed)
        with contextlib.suppress(BlockingIOError, OSError):
            self._wake_w.send(b"\0")

    # -- listening ----------------------------------------------------------------
    def start(self, timeout_s: float = 30.0) -> None:
        """Listen in a thread; return once it listens to every channel wanted so far,
        so no event of them after this is missed."""
        self._thread = threading.Thread(target=self._listen_forever, name="forkful-listen",
                                        daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError(f"could not LISTEN on {self.db.safe_url} in {timeout_s:g} s")

    def close(self) -> None:
        self._stop.set()
        self._wake()
        if self._thread is not None:
            self._thread.join(timeout=5)
        if self._thread is None or not self._thread.is_alive():  # (else it still selects)
            self._wake_r.close()
            self._wake_w.close()

    @property
    def listening(self) -> bool:
        return self._ready.is_set() and not self._stop.is_set()

    def _listen_forever(self) -> None:
        while not self._stop.is_set():
            try:
                with psycopg.connect(self._conninfo, autocommit=True) as conn, \
                        selectors.DefaultSelector() as selector:
                    # Heard while the connection runs a LISTEN of ours:
                    conn.add_notify_handler(lambda note: self._dispatch(note.payload))
                    selector.register(conn.pgconn.socket, selectors.EVENT_READ)
                    selector.register(self._wake_r, selectors.EVENT_READ)
                    self.connects += 1
                    with self._lock:  # nothing is listened to on a new connection
                        self._listened, self._synced = set(), self._asked - 1
                    self._sync(conn)
                    self._ready.set()
                    while not self._stop.is_set():
                        ready = selector.select(IDLE_S)
                        if any(key.fileobj is self._wake_r for key, _ in ready):
                            with contextlib.suppress(BlockingIOError):  # (all read)
                                while self._wake_r.recv(4096):
                                    pass
                        self._sync(conn)
                        self._hear(conn)
            except psycopg.Error as exc:
                self._ready.clear()
                log.warning("event listener lost its connection (%s); listening again", exc)
                self._stop.wait(RECONNECT_S)

    def _sync(self, conn: psycopg.Connection) -> None:
        """LISTEN to the channels newly wanted, UNLISTEN those no longer, and tell the
        waiters whose channels are listened to."""
        with self._lock:
            if self._synced == self._asked:
                return
            asked, wanted, listened = self._asked, set(self._wanted), self._listened
        for command in (_commands("LISTEN", sorted(wanted - listened))
                        + _commands("UNLISTEN", sorted(listened - wanted))):
            conn.execute(command)
        with self._lock:
            self._listened, self._synced = wanted, asked
            waiting = self._waiters
            # (a waiter that gave up, its future cancelled, is forgotten)
            self._waiters = [(n, f) for n, f in waiting if n not in wanted and not f.done()]
        for name, heard in waiting:
            if name in wanted and not heard.done():
                heard.set_result(None)

    def _hear(self, conn: psycopg.Connection) -> None:
        """The notifications that came (raises when the connection is gone)."""
        pgconn = conn.pgconn
        pgconn.consume_input()
        while (note := pgconn.notifies()) is not None:
            self._dispatch(note.extra.decode())

    def _dispatch(self, payload: str) -> None:
        self.received += 1
        try:
            body = json.loads(payload)
            if "ref" in body:
                with self.db.read_connection() as s:
                    stored = s.scalar(select(EventPayloadRow.body)
                                      .where(EventPayloadRow.id == int(body["ref"])))
                if stored is None:
                    return
                body = json.loads(stored)
            channel, message = body["c"], body["m"]
        except (ValueError, KeyError, TypeError) as exc:  # not ours: say so, go on
            log.warning("ignored a malformed event notification: %s", exc)
            return
        try:
            self.broker.deliver(channel, message)
        except Exception:  # a watcher's fault must not end the listening (a STOP's)
            log.exception("delivering an event of channel %r failed", channel)
