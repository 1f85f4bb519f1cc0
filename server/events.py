"""Server-Sent Events: every open page of a session hears when anyone labels it.

Publishing happens in worker threads (the sync endpoints); each subscriber is an
asyncio queue on the server's event loop, fed thread-safely.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections import defaultdict
from collections.abc import Hashable
from typing import Any


class EventBroker:
    """Per-channel fan-out of JSON events to SSE subscribers (a session id, or a name
    such as ``"feeding"``)."""

    def __init__(self) -> None:
        self._subscribers: dict[Hashable, set[asyncio.Queue[str]]] = defaultdict(set)
        self._lock = threading.Lock()
        self.loop: asyncio.AbstractEventLoop | None = None

    def subscribe(self, session_id: Hashable) -> asyncio.Queue[str]:
        """A queue that receives every event of ``session_id`` (call from the loop)."""
        self.loop = asyncio.get_running_loop()
        queue: asyncio.Queue[str] = asyncio.Queue(maxsize=100)
        with self._lock:
            self._subscribers[session_id].add(queue)
        return queue

    def unsubscribe(self, session_id: Hashable, queue: asyncio.Queue[str]) -> None:
        with self._lock:
            self._subscribers[session_id].discard(queue)

    def subscriber_count(self, session_id: Hashable) -> int:
        with self._lock:
            return len(self._subscribers[session_id])

    def publish(self, session_id: Hashable, event: str, data: dict[str, Any]) -> None:
        """Send ``event`` to every subscriber of the session (safe from any thread)."""
        message = f"event: {event}\ndata: {json.dumps(data, default=str)}\n\n"
        with self._lock:
            queues = list(self._subscribers[session_id])
        if not queues or self.loop is None or self.loop.is_closed():
            return
        for queue in queues:
            self.loop.call_soon_threadsafe(self._offer, queue, message)

    @staticmethod
    def _offer(queue: asyncio.Queue[str], message: str) -> None:
        if queue.full():  # a stalled client loses its oldest event, never blocks others
            queue.get_nowait()
        queue.put_nowait(message)
