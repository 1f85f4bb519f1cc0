"""Stand-ins for a cross-process relay (``forkful.server.events.broker.Relay``): they count
what an :class:`~forkful.server.events.broker.EventBroker` wants to hear."""

from __future__ import annotations

from collections import Counter
from collections.abc import Hashable
from concurrent.futures import Future


class WantsRelay:
    """Counts the channels the broker wants; a channel wanted is heard at once."""

    listening = False  # (not started: a watch does not wait)

    def __init__(self) -> None:
        self.wanted: Counter[Hashable] = Counter()

    def want(self, channel: Hashable) -> None:
        self.wanted[channel] += 1

    def drop(self, channel: Hashable) -> None:
        self.wanted[channel] -= 1

    def listening_to(self, channel: Hashable) -> Future[None]:
        heard = Future[None]()
        if self.wanted[channel] > 0:
            heard.set_result(None)
        return heard


class HeldRelay(WantsRelay):
    """A started relay whose listening the test releases by hand (``heard``)."""

    listening = True

    def __init__(self) -> None:
        super().__init__()
        self.heard: Future[None] = Future()

    def listening_to(self, channel: Hashable) -> Future[None]:
        return self.heard
