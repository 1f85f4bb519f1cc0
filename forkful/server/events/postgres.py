"""Events between replicas over PostgreSQL ``LISTEN/NOTIFY``.

Every replica's broker sends its events as ``NOTIFY forkful_events`` and hears them
back, its own included, on one listening connection, so an SSE client on any replica
sees a label taken on any other. A notification sent inside a write transaction goes
out with its commit, and PostgreSQL delivers notifications in commit order: every
replica hears the events of a session in the order their changes committed.

A notification carries at most 8000 bytes. A larger event is stored in
``event_payloads`` and the notification names its row (rows older than an hour are
pruned). Notifications sent while a replica's listener is reconnecting are lost to
that replica, as SSE events are to a client that reconnects: pages re-read the state
they show when their stream opens.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Hashable
from datetime import timedelta

import psycopg
from sqlalchemy import Connection, delete, insert, select, text
from sqlalchemy.engine import make_url

from forkful.server.events.broker import EventBroker
from forkful.server.storage.database import Database
from forkful.server.storage.models import EventPayloadRow, utcnow

log = logging.getLogger(__name__)

CHANNEL = "forkful_events"
INLINE_BYTES = 7900  # [bytes] below PostgreSQL's 8000-byte payload limit, with room
PRUNE_AFTER = timedelta(hours=1)
RECONNECT_S = 1.0  # [s] wait before listening again after the connection dropped


def libpq_url(url: str) -> str:
    """``url`` (a SQLAlchemy URL, any PostgreSQL driver) as a libpq connection string."""
    return make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)


def _payload(channel: Hashable, message: str) -> str:
    """A notification's payload: the broker's channel and the formatted event."""
    return json.dumps({"c": channel, "m": message})


def _fits(payload: str) -> bool:
    """Whether ``payload`` goes inline in a notification (else it is stored)."""
    return len(payload.encode()) <= INLINE_BYTES


class PostgresRelay:
    """Sends a broker's events to every replica and delivers theirs to it."""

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

    # -- sending ------------------------------------------------------------------
    def send(self, channel: Hashable, message: str, conn: Connection | None = None) -> None:
        """NOTIFY every replica; inside ``conn``'s transaction (sent at its commit) if
        given, else in a transaction of its own."""
        if conn is not None:
            self._notify(conn, channel, message)
            return
        with self.db.write_connection() as own:
            self._notify(own, channel, message)

    def notice(self, channel: Hashable, message: str) -> tuple[str, str] | None:
        """The notification of ``message`` (``CHANNEL`` and its payload) when it fits in
        one; None when it must be stored (:meth:`send` does)."""
        payload = _payload(channel, message)
        return (CHANNEL, payload) if _fits(payload) else None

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
                     {"channel": CHANNEL, "payload": payload})

    # -- listening ----------------------------------------------------------------
    def start(self, timeout_s: float = 30.0) -> None:
        """Listen in a thread; return once it listens, so no event after this is missed."""
        self._thread = threading.Thread(target=self._listen_forever, name="forkful-listen",
                                        daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError(f"could not LISTEN on {self.db.safe_url} in {timeout_s:g} s")

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)

    @property
    def listening(self) -> bool:
        return self._ready.is_set() and not self._stop.is_set()

    def _listen_forever(self) -> None:
        while not self._stop.is_set():
            try:
                with psycopg.connect(self._conninfo, autocommit=True) as conn:
                    conn.execute(f"LISTEN {CHANNEL}")
                    self._ready.set()
                    while not self._stop.is_set():
                        for note in conn.notifies(timeout=0.5):
                            self._dispatch(note.payload)
            except psycopg.Error as exc:
                self._ready.clear()
                log.warning("event listener lost its connection (%s); listening again", exc)
                time.sleep(RECONNECT_S)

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
            self.broker.deliver(body["c"], body["m"])
        except (ValueError, KeyError, TypeError) as exc:  # not ours: say so, go on
            log.warning("ignored a malformed event notification: %s", exc)
