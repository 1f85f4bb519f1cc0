"""One Server-Sent Events response for any broker channel (sessions, feeding).

Reading is open by design (a tablet on the ward watches without a token), so the
streams are capped instead: at most ``settings.sse_per_address`` open streams per
client address (429 past that) and ``settings.sse_total`` in all (503), each with
``Retry-After``. A stream's place is given back when its client goes away.
"""

from __future__ import annotations

import asyncio
import threading
from collections import Counter
from collections.abc import AsyncIterator, Awaitable, Callable, Hashable

from fastapi import Request
from fastapi.responses import StreamingResponse

from forkful.errors import RateLimitedError, ServerBusyError
from forkful.server.api.client_address import client_address
from forkful.server.events.broker import EventBroker

HEARTBEAT_S = 15.0  # [s] a comment line keeps proxies from closing an idle stream
HEARD_WITHIN_S = 10.0  # [s] the longest a stream waits for the relay to hear its channel


class StreamSlots:
    """Counts open event streams, per address and in all."""

    def __init__(self, per_address: int, total: int) -> None:
        self.per_address, self.total = per_address, total
        self._open: Counter[str] = Counter()
        self._lock = threading.Lock()

    def take(self, address: str) -> None:
        with self._lock:
            if sum(self._open.values()) >= self.total:
                raise ServerBusyError(f"{self.total} event streams are open, the most this "
                                      "server serves; try again shortly", retry_after_s=5)
            if self._open[address] >= self.per_address:
                raise RateLimitedError(f"{self.per_address} event streams are already open "
                                       "from this address; close one first", 5)
            self._open[address] += 1

    def give_back(self, address: str) -> None:
        with self._lock:
            self._open[address] -= 1
            if self._open[address] <= 0:
                del self._open[address]

    @property
    def open(self) -> int:
        with self._lock:
            return sum(self._open.values())


async def event_stream(broker: EventBroker, channel: Hashable, request: Request,
                       first: Callable[[], Awaitable[str]]) -> StreamingResponse:
    """The event ``first()`` makes (formatted: the state the page shows) at once, then
    every event of ``channel``. ``first`` is read once the channel is heard, so no event
    after it is missed; 503 when the relay does not hear it in ``HEARD_WITHIN_S``."""
    slots: StreamSlots = request.app.state.streams
    address = client_address(request, request.app.state.settings)
    slots.take(address)
    queue = broker.subscribe(channel)
    try:
        try:
            await asyncio.wait_for(asyncio.wrap_future(broker.heard(channel)),
                                   HEARD_WITHIN_S)
        except TimeoutError:
            raise ServerBusyError("the server's event listener is reconnecting; try again "
                                  "shortly", retry_after_s=2) from None
        head = await first()
    except BaseException:
        broker.unsubscribe(channel, queue)
        slots.give_back(address)
        raise

    async def stream() -> AsyncIterator[str]:
        try:
            yield head
            while not await request.is_disconnected():
                try:
                    yield await asyncio.wait_for(queue.get(), timeout=HEARTBEAT_S)
                except TimeoutError:
                    yield ": keep-alive\n\n"
        finally:
            broker.unsubscribe(channel, queue)
            slots.give_back(address)

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
