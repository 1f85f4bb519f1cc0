"""Rendered proposal samples, kept for the clients that fetch them right after a label.

A label's reply names the next proposal's samples by URL. The tablet asks for them at
once, so the label route renders them while it has the arrays and keeps the bytes
here; the samples route answers from here without reading the store. Samples never
change, so an entry is never stale: it is keyed by the proposal's version tag (see
``routes/proposals.samples_version``) and only evicted, least recently used first,
past ``max_bytes``. Another replica without the entry reads the store instead.
"""

from __future__ import annotations

import threading
from collections import OrderedDict


class SamplesCache:
    """Bytes by (session id, proposal number, version), at most ``max_bytes`` in all."""

    def __init__(self, max_bytes: int = 64 * 2**20) -> None:
        self.max_bytes = max_bytes
        self._items: OrderedDict[tuple[int, int, str], bytes] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    def put(self, key: tuple[int, int, str], body: bytes) -> None:
        if len(body) > self.max_bytes:
            return
        with self._lock:
            old = self._items.pop(key, None)
            self._bytes -= 0 if old is None else len(old)
            self._items[key] = body
            self._bytes += len(body)
            while self._bytes > self.max_bytes:
                _, dropped = self._items.popitem(last=False)
                self._bytes -= len(dropped)

    def get(self, key: tuple[int, int, str]) -> bytes | None:
        with self._lock:
            body = self._items.get(key)
            if body is not None:
                self._items.move_to_end(key)
            return body

    def __len__(self) -> int:
        return len(self._items)
