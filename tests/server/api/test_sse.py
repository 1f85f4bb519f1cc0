"""api/sse.py: a stream's first event is read only once its channel is heard, and a
stream that cannot be heard gives back what it took."""

from __future__ import annotations

import asyncio
from types import SimpleNamespace

import pytest
from relay_stand_in import HeldRelay
from starlette.requests import Request

from forkful.errors import NotFoundError, ServerBusyError
from forkful.server.api import sse
from forkful.server.api.sse import StreamSlots, event_stream
from forkful.server.config import Settings
from forkful.server.events.broker import EventBroker


def _request(slots: StreamSlots) -> Request:
    app = SimpleNamespace(state=SimpleNamespace(streams=slots, settings=Settings()))
    return Request({"type": "http", "method": "GET", "path": "/", "headers": [],
                    "client": ("10.0.0.7", 5000), "app": app})


def _broker() -> tuple[EventBroker, HeldRelay]:
    broker, relay = EventBroker(), HeldRelay()
    broker.relay = relay  # type: ignore[assignment]
    return broker, relay


def test_the_first_event_is_read_once_the_channel_is_heard() -> None:
    broker, relay = _broker()
    slots = StreamSlots(per_address=2, total=10)
    read: list[str] = []

    async def first() -> str:
        read.append("state")
        return "event: state\ndata: {}\n\n"

    async def run() -> None:
        opening = asyncio.create_task(event_stream(broker, 7, _request(slots), first))
        for _ in range(20):  # the stream is waiting on the relay: nothing read yet
            await asyncio.sleep(0)
        assert read == [] and relay.wanted == {7: 1} and slots.open == 1
        relay.heard.set_result(None)
        response = await opening
        assert read == ["state"] and response.media_type == "text/event-stream"

    asyncio.run(run())


@pytest.mark.parametrize("fault", ["unheard", "not found"])
def test_a_stream_that_does_not_open_gives_back_its_slot_and_its_channel(
        monkeypatch: pytest.MonkeyPatch, fault: str) -> None:
    broker, relay = _broker()
    slots = StreamSlots(per_address=2, total=10)
    monkeypatch.setattr(sse, "HEARD_WITHIN_S", 0.05)
    if fault == "not found":
        relay.heard.set_result(None)

    async def first() -> str:
        raise NotFoundError("no session 7")

    async def run() -> None:
        await event_stream(broker, 7, _request(slots), first)

    with pytest.raises(ServerBusyError if fault == "unheard" else NotFoundError):
        asyncio.run(run())
    assert slots.open == 0 and relay.wanted == {7: 0}
    assert broker.subscriber_count(7) == 0
