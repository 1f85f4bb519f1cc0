"""Server-Sent Events: every open page of a session hears when anyone labels it.

Publishing happens in worker threads (the sync endpoints); each subscriber is an
asyncio queue on the server's event loop, fed thread-safely.

One process (SQLite) delivers its own events. Replicas over PostgreSQL give the
broker a relay (:class:`~forkful.server.events.postgres.PostgresRelay`): every event
then goes out as a ``NOTIFY`` and comes back, in commit order, to every replica that
listens to its channel, this one included: one with a stream or a watcher of it. So
all of them deliver the same events of a channel in the same order.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections import defaultdict
from collections.abc import Callable, Hashable
from concurrent.futures import Future
from typing import Any, Protocol

from sqlalchemy import Connection

WATCH_WAIT_S = 30.0  # [s] the longest :meth:`EventBroker.watch` waits for the relay


class Relay(Protocol):
    """Carries formatted events between processes (see :mod:`forkful.server.events.postgres`)."""

    def send(self, channel: Hashable, message: str, conn: Connection | None = None) -> None:
        """Send ``message`` to every process; inside ``conn``'s transaction if given."""

    def notice(self, channel: Hashable, message: str) -> tuple[str, str] | None:
        """``message`` as a notification (its PostgreSQL channel and payload) for a
        writer that sends it in its own statement; None when it does not fit in one."""

    def want(self, channel: Hashable) -> None:
        """Hear ``channel`` from every process (until as many :meth:`drop`)."""

    def drop(self, channel: Hashable) -> None:
        """Give back one :meth:`want` of ``channel``."""

    def listening_to(self, channel: Hashable) -> Future[None]:
        """Done once ``channel``, wanted, is heard."""
        ...

    @property
    def listening(self) -> bool:
        """Whether the relay hears what it wants now (not starting, nor reconnecting)."""
        ...


class EventBroker:
    """Per-channel fan-out of JSON events to SSE subscribers (a session id, or a name
    such as ``"feeding"``)."""

    def __init__(self) -> None:
        self._subscribers: dict[Hashable, set[asyncio.Queue[str]]] = defaultdict(set)
        self._watchers: dict[Hashable, list[Callable[[str, dict[str, Any]], None]]] = (
            defaultdict(list))
        self._lock = threading.Lock()
        self.loop: asyncio.AbstractEventLoop | None = None
        self.relay: Relay | None = None  # set when replicas share a PostgreSQL store

    def subscribe(self, session_id: Hashable) -> asyncio.Queue[str]:
        """A queue that receives every event of ``session_id`` (call from the loop),
        once the relay hears the channel (:meth:`heard`)."""
        self.loop = asyncio.get_running_loop()
        queue: asyncio.Queue[str] = asyncio.Queue(maxsize=100)
        with self._lock:
            queues = self._subscribers[session_id]
            if not queues and self.relay is not None:
                self.relay.want(session_id)
            queues.add(queue)
        return queue

    def unsubscribe(self, session_id: Hashable, queue: asyncio.Queue[str]) -> None:
        with self._lock:
            queues = self._subscribers.get(session_id)
            if queues is not None and queue in queues:
                queues.discard(queue)
                if not queues:  # a channel nobody watches keeps no entry
                    del self._subscribers[session_id]
                    if self.relay is not None:
                        self.relay.drop(session_id)

    def heard(self, channel: Hashable) -> Future[None]:
        """Done once this process hears every event of ``channel``, subscribed or
        watched: at once without a relay; with one, once it listens to the channel."""
        if self.relay is None:
            done = Future[None]()
            done.set_result(None)
            return done
        return self.relay.listening_to(channel)

    def subscriber_count(self, session_id: Hashable) -> int:
        with self._lock:
            return len(self._subscribers.get(session_id, ()))

    def publish(self, session_id: Hashable, event: str, data: dict[str, Any],
                conn: Connection | None = None) -> None:
        """Send ``event`` to every subscriber of the channel (safe from any thread).

        Given ``conn`` (a write transaction), it is heard once that transaction commits:
        with a relay, as part of the commit, so events of one session are heard on every
        replica in the order their changes committed.
        """
        message = format_event(event, data)
        if self.relay is not None:
            self.relay.send(session_id, message, conn)
        elif conn is not None and "after_commit" in conn.info:
            conn.info["after_commit"].append(lambda: self.deliver(session_id, message))
        else:
            self.deliver(session_id, message)

    def notice(self, session_id: Hashable, event: str, data: dict[str, Any]
               ) -> tuple[str, str] | None:
        """``event`` as a notification ``(channel, payload)`` that a write statement sends
        itself (``pg_notify(channel, payload)``, heard with its commit as a published
        event is); None without a relay, or when it is too big for one (then
        :meth:`publish` it with the write's connection)."""
        if self.relay is None:
            return None
        return self.relay.notice(session_id, format_event(event, data))

    def watch(self, channel: Hashable, callback: Callable[[str, dict[str, Any]], None]) -> None:
        """Call ``callback(event, data)`` for every event of ``channel`` this process
        hears (in the thread that delivers it: keep it short and never blocking), for
        good. With a relay that listens already, return once it hears the channel (so
        never call this on the event loop); one that has not started hears it from its
        start."""
        with self._lock:
            if not self._watchers[channel] and self.relay is not None:
                self.relay.want(channel)
            self._watchers[channel].append(callback)
        if self.relay is not None and self.relay.listening:
            self.relay.listening_to(channel).result(timeout=WATCH_WAIT_S)

    def deliver(self, session_id: Hashable, message: str) -> None:
        """Hand a formatted event to this process's subscribers of the channel."""
        with self._lock:
            queues = list(self._subscribers.get(session_id, ()))  # (adds no entry)
            watchers = list(self._watchers.get(session_id, ()))
        if watchers:
            head, _, body = message.partition("\ndata: ")
            event, data = head.removeprefix("event: "), json.loads(body)
            for callback in watchers:
                callback(event, data)
        if not queues or self.loop is None or self.loop.is_closed():
            return
        for queue in queues:
            self.loop.call_soon_threadsafe(self._offer, queue, message)

    @staticmethod
    def _offer(queue: asyncio.Queue[str], message: str) -> None:
        if queue.full():  # a stalled client loses its oldest event, never blocks others
            queue.get_nowait()
        queue.put_nowait(message)


def format_event(event: str, data: dict[str, Any]) -> str:
    """An event as Server-Sent Events' text."""
    return f"event: {event}\ndata: {json.dumps(data, default=str)}\n\n"
