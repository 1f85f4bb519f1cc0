"""Proposal samples, kept for the clients that fetch them right after a label.

A label's reply names the next proposal's samples by URL. The tablet asks for them at
once, so the label route keeps the arrays it has here, and the samples route answers
from here without reading the store. They are rendered to JSON only when asked for:
behind a load balancer the request often reaches another replica, which reads the
store instead, and rendering 10^4 floats for nobody cost a label 0.27 ms of its
CPU here. Samples never change, so an entry is never stale: it is keyed by the
proposal's version tag (see ``routes/proposals.samples_version``) and only evicted,
least recently used first, past ``max_bytes`` of arrays.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
import orjson


@dataclass(frozen=True)
class Samples:
    """One proposal's joint names, times [s] and positions [rad]."""

    joint_names: list[str]
    times: np.ndarray
    positions: np.ndarray

    @property
    def nbytes(self) -> int:
        return int(self.times.nbytes + self.positions.nbytes)

    def fields(self) -> dict[str, Any]:
        """The :class:`~forkful.server.schemas.core.ProposalSamples` fields, the arrays
        float64 and C-contiguous, as orjson renders them (``OPT_SERIALIZE_NUMPY``)."""
        return {"joint_names": self.joint_names,
                "times": np.ascontiguousarray(self.times, dtype=np.float64),
                "positions": np.ascontiguousarray(self.positions, dtype=np.float64)}

    def json(self) -> bytes:
        """Their JSON, rendered straight from the arrays (ten times faster than from
        lists)."""
        return orjson.dumps(self.fields(), option=orjson.OPT_SERIALIZE_NUMPY)


class SamplesCache:
    """Samples by (session id, proposal number, version), at most ``max_bytes`` of
    arrays in all."""

    def __init__(self, max_bytes: int = 64 * 2**20) -> None:
        self.max_bytes = max_bytes
        self._items: OrderedDict[tuple[int, int, str], Samples] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    def put(self, key: tuple[int, int, str], samples: Samples) -> None:
        if samples.nbytes > self.max_bytes:
            return
        with self._lock:
            old = self._items.pop(key, None)
            self._bytes -= 0 if old is None else old.nbytes
            self._items[key] = samples
            self._bytes += samples.nbytes
            while self._bytes > self.max_bytes:
                _, dropped = self._items.popitem(last=False)
                self._bytes -= dropped.nbytes

    def get(self, key: tuple[int, int, str]) -> Samples | None:
        with self._lock:
            samples = self._items.get(key)
            if samples is not None:
                self._items.move_to_end(key)
            return samples

    def __len__(self) -> int:
        return len(self._items)
