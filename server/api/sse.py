"""One Server-Sent Events response for any broker channel (sessions, feeding)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator, Hashable

from fastapi import Request
from fastapi.responses import StreamingResponse

from forkful.server.events import EventBroker

HEARTBEAT_S = 15.0  # [s] a comment line keeps proxies from closing an idle stream


def event_stream(broker: EventBroker, channel: Hashable, request: Request,
                 first: str) -> StreamingResponse:
    """``first`` (an already formatted event) at once, then every event of ``channel``."""
    queue = broker.subscribe(channel)

    async def stream() -> AsyncIterator[str]:
        try:
            yield first
            while not await request.is_disconnected():
                try:
                    yield await asyncio.wait_for(queue.get(), timeout=HEARTBEAT_S)
                except TimeoutError:
                    yield ": keep-alive\n\n"
        finally:
            broker.unsubscribe(channel, queue)

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
