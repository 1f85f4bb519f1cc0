"""EventBroker: what it keeps for the channels it hears."""

from __future__ import annotations

import asyncio

from forkful.server.events.broker import EventBroker


def test_a_channel_nobody_watches_keeps_nothing_and_a_watched_one_hears() -> None:
    """A replica hears every session's events through the relay. One that nobody
    watches here must leave no entry behind (a long-running replica would otherwise
    hold one for every session ever labelled anywhere), and an unsubscribed one neither;
    a subscriber still gets its channel's events."""
    broker = EventBroker()

    async def run() -> list[str]:
        queue = broker.subscribe(7)
        for session_id in range(1000):
            broker.deliver(session_id, f"event: label\ndata: {{\"n\": {session_id}}}\n\n")
        await asyncio.sleep(0)  # the loop hands the delivery to the queue
        got = [queue.get_nowait() for _ in range(queue.qsize())]
        assert broker.subscriber_count(7) == 1 and broker.subscriber_count(8) == 0
        broker.unsubscribe(7, queue)
        broker.unsubscribe(7, queue)  # twice is harmless
        return got

    got = asyncio.run(run())
    assert got == ['event: label\ndata: {"n": 7}\n\n']
    assert broker.subscriber_count(7) == 0
    assert dict(broker._subscribers) == {}
