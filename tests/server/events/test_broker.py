"""EventBroker: what it keeps for the channels it hears."""

from __future__ import annotations

import asyncio

from relay_stand_in import WantsRelay

from forkful.server.events.broker import EventBroker


def test_a_channel_nobody_watches_keeps_nothing_and_a_watched_one_hears() -> None:
    """A channel delivered here that nobody watches here (a relay hears only what is
    wanted, but a delivery may come after the last stream went) must leave no entry
    behind (a long-running replica would otherwise hold one for every session ever
    labelled), and an unsubscribed one neither; a subscriber still gets its events."""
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


def test_the_relay_is_asked_to_hear_a_channel_while_something_here_uses_it() -> None:
    """The first stream of a channel wants it from the relay, the last one gone drops
    it; a watcher wants its channel for good; ``heard`` is the relay's answer."""
    broker, relay = EventBroker(), WantsRelay()
    broker.relay = relay  # type: ignore[assignment]

    async def run() -> None:
        a, b = broker.subscribe(7), broker.subscribe(7)
        assert relay.wanted == {7: 1} and broker.heard(7).done()
        broker.unsubscribe(7, a)
        broker.unsubscribe(7, a)  # twice gives back nothing more
        assert relay.wanted == {7: 1}
        broker.unsubscribe(7, b)
        assert relay.wanted == {7: 0} and not broker.heard(7).done()

    asyncio.run(run())
    broker.watch("stop", lambda event, data: None)
    broker.watch("stop", lambda event, data: None)
    assert relay.wanted["stop"] == 1 and broker.heard("stop").done()
    assert EventBroker().heard(7).done()  # one process: it hears everything at once
