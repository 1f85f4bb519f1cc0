"""A noise-tolerant δ search: probabilistic bisection (a session option).

Algorithm 1 trusts every answer: one wrong Failure early on bisects away most of the δ
range for good, and one lucky Success at a large δ is kept. Here each answer is
evidence. The unknown is δ*, the largest δ whose proposal works. The belief over
log δ* lives on a grid from δ0/8 to δ0·2^12, uniform at first. An answer at δ moves
it by Bayes' rule with a label-error rate ε (given; a caretaker's wrong tap, or a
scoop that fails by chance):

    success at δ:  P(answer | δ* ≥ δ) = 1 − ε,  P(answer | δ* < δ) = ε
    failure at δ:  the other way round

This is probabilistic bisection (Horstein 1963; Waeber, Frazier and Henderson 2013):
asking at the belief's median halves the uncertainty per answer in expectation, and a
wrong answer only tilts the belief, which the following answers tilt back.

Two changes keep it safe on a robot, as Algorithm 1 is:
- **It starts small and grows.** The next δ is the belief's median, but never more
  than twice the largest δ asked so far that is believed to work (P ≥ ``GROW``; δ0
  at first). So the first proposals
  are δ0, 2δ0, 4δ0... as in Algorithm 1, and the search never leaps far from what
  worked.
- **It keeps only what was seen to work.** The kept δ (``best``) is the largest δ
  that was answered Success *and* that the belief says works (P(δ* ≥ δ) ≥ ``KEEP``).
  A δ that was only inferred is never kept; with no such success, the demonstration.

It is done when the 90 % belief interval of δ* is narrower than ``tolerance`` (its
ends within that ratio), or when the session's label budget is spent.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from forkful.server.errors import TrajectoryError
from forkful.server.teaching.costs import Interval
from forkful.server.teaching.psps import DeltaSearch, _intervals

GRID = 1200  # belief points on log δ
LOW, HIGH = 1 / 8, 2.0**12  # grid span, as multiples of δ0
KEEP = 0.9  # belief that a kept δ works
GROW = 0.7  # belief that a δ works before the search may ask twice it
CREDIBLE = 0.9  # the belief interval shown and used to stop


@dataclass
class RobustDeltaSearch(DeltaSearch):
    """Probabilistic bisection over δ*, with ``label_error`` ε in (0, 0.5)."""

    label_error: float = 0.1
    tolerance: float = 1.1  # done when the 90 % interval's ends are within this ratio
    log_belief: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 < self.label_error < 0.5:
            raise TrajectoryError(f"label_error must be in (0, 0.5), got {self.label_error}")
        if not self.log_belief:
            self.log_belief = [0.0] * GRID
            for delta, ok in self.history:  # rebuilt from the answers alone
                self._update(delta, ok)

    # -- the belief -------------------------------------------------------------------
    @property
    def grid(self) -> np.ndarray:
        return self.delta0 * np.geomspace(LOW, HIGH, GRID)

    def _posterior(self) -> np.ndarray:
        lb = np.array(self.log_belief)
        p = np.exp(lb - lb.max())
        return p / p.sum()

    def _update(self, delta: float, success: bool) -> None:
        eps = self.label_error
        works = self.grid >= delta  # where δ* ≥ δ, the proposal at δ works
        right = np.log1p(-eps)
        wrong = np.log(eps)
        step = np.where(works, right, wrong) if success else np.where(works, wrong, right)
        self.log_belief = list(np.array(self.log_belief) + step)

    def works(self, delta: float) -> float:
        """Belief that the proposal at ``delta`` works: P(δ* ≥ δ)."""
        return float(self._posterior()[self.grid >= delta].sum())

    def interval(self, mass: float = CREDIBLE) -> tuple[float, float]:
        """The central ``mass`` belief interval of δ*."""
        cdf = np.cumsum(self._posterior())
        lo = self.grid[int(np.searchsorted(cdf, (1 - mass) / 2))]
        hi = self.grid[min(GRID - 1, int(np.searchsorted(cdf, 1 - (1 - mass) / 2)))]
        return float(lo), float(hi)

    # -- the search -------------------------------------------------------------------
    def _believed(self) -> float:
        """The largest δ asked so far that the belief says works (δ0 if none)."""
        asked = [d for d, _ in self.history if self.works(d) >= GROW]
        return max(asked) if asked else self.delta0

    def next_delta(self) -> float:
        if not self.history:
            return self.delta0
        cdf = np.cumsum(self._posterior())
        median = float(self.grid[int(np.searchsorted(cdf, 0.5))])
        delta = min(median, 2.0 * self._believed())
        return float(f"{delta:.4g}")  # δ as a person writes it

    def report(self, success: bool,
               failure_intervals: Iterable[Iterable[float]] | None = None) -> None:
        delta = self.next_delta()
        intervals: list[Interval] = _intervals(failure_intervals)
        self._update(delta, success)
        if not success:
            self.failure_intervals.extend(intervals)
        self.history.append((delta, bool(success)))
        lo, hi = self.interval()
        self.delta_min, self.delta_max = lo, hi

    def keeps(self, delta: float) -> bool:
        return self.works(delta) >= KEEP

    @property
    def best(self) -> float | None:
        """The largest δ answered Success that the belief says works; never inferred."""
        kept = [d for d, ok in self.history if ok and self.works(d) >= KEEP]
        return max(kept) if kept else None

    @property
    def converged(self) -> bool:
        lo, hi = self.interval()
        return bool(self.history) and hi / lo <= self.tolerance

    def confidence(self) -> str:
        lo, hi = self.interval()
        return f"δ* in [{lo:.3g}, {hi:.3g}] with {CREDIBLE:.0%} belief"

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out.update(mode="robust", label_error=self.label_error, tolerance=self.tolerance)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustDeltaSearch:
        return cls(delta0=float(data["delta0"]),
                   history=[(float(d), bool(ok)) for d, ok in data.get("history", [])],
                   failure_intervals=_intervals(data.get("failure_intervals")),
                   label_error=float(data.get("label_error", 0.1)),
                   tolerance=float(data.get("tolerance", 1.1)))


def search_from_dict(data: dict[str, Any]) -> DeltaSearch:
    """The δ search a session stored, whichever kind."""
    if data.get("mode") == "robust":
        return RobustDeltaSearch.from_dict(data)
    return DeltaSearch.from_dict(data)
