"""Parameterized Similar Path Search (thesis Algorithm 1).

- :class:`DeltaSearch` is the δ schedule alone: a small, pure, JSON-serialisable state
  machine. The first proposal uses δ0; δ doubles after each success until the first
  failure, then bisects between the largest success and the smallest failure.
- :func:`propose` turns a δ into a :class:`Proposal`: the least-rough trajectory
  within δ of the demonstration (:mod:`forkful.teaching.smoothing`), with its cost
  and distance.
- :class:`PSPS` ties them together for one demonstration and keeps the best success.
  Failure intervals from the teacher raise the distance weights there for the next
  proposals (Algorithm 1, lines 22-23).

δ arithmetic is done in decimal on the shortest repr of each float, so a run started
at δ0 = 0.1 proposes exactly 0.1, 0.2, 0.15, 0.175, 0.1625, 0.15625 as a person would
write them, not 0.15000000000000002.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Any

import numpy as np

from forkful.errors import TrajectoryError
from forkful.teaching.costs import (
    ENDPOINT_WEIGHT,
    FAILURE_WEIGHT,
    Interval,
    default_weights,
    raise_weights,
    roughness,
)
from forkful.teaching.smoothing import smooth_to_distance
from forkful.teaching.trajectory import Trajectory


def _dec(x: float) -> Decimal:
    return Decimal(repr(float(x)))


def _intervals(raw: Iterable[Iterable[float]] | None) -> list[Interval]:
    out = []
    for item in raw or []:
        pair = [float(v) for v in item]
        if len(pair) != 2 or not all(np.isfinite(pair)) or pair[1] < pair[0]:
            raise TrajectoryError(f"a failure interval is [t0, t1] with t0 <= t1, got {item!r}")
        out.append((pair[0], pair[1]))
    return out


@dataclass
class DeltaSearch:
    """The δ schedule of Algorithm 1 (δ in the trajectory's own unit: rad, m or px).

    ``next_delta()`` is the δ to try now (the same value until ``report`` is called);
    ``report(success, failure_intervals)`` records the teacher's answer for it.
    ``bounds`` is (δ_min, δ_max or None); ``best`` the largest successful δ (None
    while only the demonstration itself is known to work).
    """

    delta0: float
    delta_min: float = 0.0
    delta_max: float | None = None
    history: list[tuple[float, bool]] = field(default_factory=list)
    failure_intervals: list[Interval] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not np.isfinite(self.delta0) or self.delta0 <= 0:
            raise TrajectoryError(f"delta0 must be a positive number, got {self.delta0}")
        self.delta0 = float(self.delta0)

    def next_delta(self) -> float:
        """The δ of the next proposal."""
        if not self.history:
            return self.delta0
        if self.delta_max is not None:
            return float((_dec(self.delta_min) + _dec(self.delta_max)) / 2)
        return float(_dec(self.history[-1][0]) * 2)

    def report(self, success: bool,
               failure_intervals: Iterable[Iterable[float]] | None = None) -> None:
        """Record the teacher's label for the current δ; intervals only count on failure."""
        delta = self.next_delta()
        intervals = _intervals(failure_intervals)
        if success:
            self.delta_min = max(self.delta_min, delta)
        else:
            self.delta_max = delta if self.delta_max is None else min(self.delta_max, delta)
            self.failure_intervals.extend(intervals)
        self.history.append((delta, bool(success)))

    @property
    def bounds(self) -> tuple[float, float | None]:
        """(δ_min, δ_max): the largest success so far and the smallest failure (or None)."""
        return self.delta_min, self.delta_max

    @property
    def best(self) -> float | None:
        """The largest δ the teacher accepted, or None if none was accepted yet."""
        wins = [d for d, ok in self.history if ok]
        return max(wins) if wins else None

    @property
    def iteration(self) -> int:
        """How many proposals have been labelled."""
        return len(self.history)

    @property
    def converged(self) -> bool:
        """Done before the label budget (Algorithm 1 never is: it runs the budget)."""
        return False

    def keeps(self, delta: float) -> bool:
        """Whether a success at ``delta`` may be kept (Algorithm 1 trusts every answer)."""
        return True

    def confidence(self) -> str:
        """What the search believes, for people ("" for Algorithm 1: its bounds say it)."""
        return ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready state; :meth:`from_dict` restores it exactly."""
        return {
            "delta0": self.delta0,
            "delta_min": self.delta_min,
            "delta_max": self.delta_max,
            "history": [[d, ok] for d, ok in self.history],
            "failure_intervals": [list(i) for i in self.failure_intervals],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DeltaSearch:
        """Inverse of :meth:`to_dict`."""
        return cls(
            delta0=float(data["delta0"]),
            delta_min=float(data.get("delta_min", 0.0)),
            delta_max=None if data.get("delta_max") is None else float(data["delta_max"]),
            history=[(float(d), bool(ok)) for d, ok in data.get("history", [])],
            failure_intervals=_intervals(data.get("failure_intervals")),
        )


@dataclass
class Proposal:
    """One trajectory the robot asks the teacher about.

    ``cost`` is its roughness [u²/s³], ``distance`` its weighted RMS distance to the
    demonstration [u]; ``label`` None until labelled, then True/False.
    """

    n: int
    delta: float
    trajectory: Trajectory
    cost: float
    distance: float
    label: bool | None = None
    failure_intervals: list[Interval] = field(default_factory=list)
    reason: str = ""

    def summary(self) -> dict[str, Any]:
        """The proposal without its samples."""
        return {"n": self.n, "delta": self.delta, "roughness": self.cost,
                "distance": self.distance, "label": self.label,
                "failure_intervals": [list(i) for i in self.failure_intervals],
                "reason": self.reason}


def propose(demo: Trajectory, delta: float, weights: np.ndarray, n: int = 0,
            lam0: float | None = None) -> Proposal:
    """The least-rough trajectory within ``delta`` of ``demo`` under ``weights``.

    ``lam0``: a first guess of the smoothing parameter, e.g. the previous proposal's.
    """
    step = smooth_to_distance(demo.times, demo.positions, weights, delta, lam0=lam0)
    traj = demo.replace(positions=step.values, source=demo.source,
                        name=f"{demo.name} (PSPS δ={delta:g})".strip(),
                        meta={"delta": delta, "lambda": step.lam, "status": step.status})
    return Proposal(n=n, delta=delta, trajectory=traj, cost=roughness(demo.times, step.values),
                    distance=step.distance)


def demo_weights(demo: Trajectory) -> np.ndarray | float:
    """The demonstration's own distance weights (n,): a combined reference's spread
    weights (:mod:`forkful.teaching.multi_demo`), else 1."""
    w = demo.meta.get("weights")
    if w is None:
        return 1.0
    w = np.asarray(w, dtype=float)
    if w.shape != (demo.n,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise TrajectoryError(f"a demonstration's weights are {demo.n} positive numbers")
    return w


class PSPS:
    """A PSPS run on one demonstration: propose, take the label, propose again."""

    def __init__(self, demo: Trajectory, delta0: float,
                 endpoint_weight: float = ENDPOINT_WEIGHT,
                 failure_weight: float = FAILURE_WEIGHT,
                 search: DeltaSearch | None = None, demo_cost: float | None = None) -> None:
        self.demo = demo
        self.search = search or DeltaSearch(delta0)
        self.base_weights = default_weights(demo.n, endpoint_weight) * demo_weights(demo)
        self.failure_weight = failure_weight
        self.demo_cost = roughness(demo.times, demo.positions) if demo_cost is None else demo_cost
        self.proposals: list[Proposal] = []

    def weights(self) -> np.ndarray:
        """Current distance weights: endpoints raised, and every failure interval so far."""
        return raise_weights(self.demo.times, self.base_weights, self.search.failure_intervals,
                             self.failure_weight)

    def current(self) -> Proposal:
        """The proposal awaiting a label (computed on first ask)."""
        if not self.proposals or self.proposals[-1].label is not None:
            lam0 = self.proposals[-1].trajectory.meta["lambda"] if self.proposals else None
            self.proposals.append(propose(self.demo, self.search.next_delta(), self.weights(),
                                          n=len(self.proposals), lam0=lam0))
        return self.proposals[-1]

    def label(self, success: bool, failure_intervals: Iterable[Iterable[float]] | None = None,
              reason: str = "") -> Proposal:
        """Label the current proposal; returns it, labelled."""
        proposal = self.current()
        self.search.report(success, failure_intervals)
        proposal.label = bool(success)
        proposal.failure_intervals = [] if success else _intervals(failure_intervals)
        proposal.reason = reason
        return proposal

    @property
    def best(self) -> Proposal | None:
        """The successful proposal of least roughness (None: the demonstration is best)."""
        wins = [p for p in self.proposals if p.label and self.search.keeps(p.delta)]
        return min(wins, key=lambda p: p.cost) if wins else None

    def run(self, teacher: Callable[[Trajectory], tuple[bool, list[Interval], str]],
            iterations: int,
            on_iteration: Callable[[Proposal], None] | None = None) -> Proposal | None:
        """Ask ``teacher`` about ``iterations`` proposals; returns the best success."""
        for _ in range(iterations):
            proposal = self.current()
            success, intervals, reason = teacher(proposal.trajectory)
            self.label(success, intervals, reason)
            if on_iteration is not None:
                on_iteration(proposal)
        return self.best
