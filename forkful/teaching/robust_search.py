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

**The label-error rate may be estimated** (``label_error=None``) instead of given. The
belief is then over (δ*, ε) jointly, ε on the grid ``ERROR_GRID`` with a Beta(2, 14)
prior (mean 1/8: most answers are right), and each δ* is weighed by every ε:
P(answers | δ*) = Σ_ε prior(ε) (1 − ε)^c ε^w, with c the answers consistent with δ* and
w the others. Answers that contradict each other raise the estimate, and with it
the evidence the search asks for; consistent answers lower it, and the search
converges as quickly as Algorithm 1 would. It is rebuilt from the answers each time
(a session has tens), so nothing but the history is stored.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from forkful.errors import TrajectoryError
from forkful.teaching.costs import Interval
from forkful.teaching.psps import DeltaSearch, _intervals

GRID = 1200  # belief points on log δ
LOW, HIGH = 1 / 8, 2.0**12  # grid span, as multiples of δ0
KEEP = 0.9  # belief that a kept δ works
GROW = 0.7  # belief that a δ works before the search may ask twice it
CREDIBLE = 0.9  # the belief interval shown and used to stop
#: Label-error rates weighed when ε is estimated, and their Beta(2, 14) prior.
ERROR_GRID = np.array([0.01, 0.03, 0.05, 0.08, 0.12, 0.17, 0.23, 0.3, 0.4])
ERROR_PRIOR = ERROR_GRID * (1 - ERROR_GRID) ** 13 / np.sum(ERROR_GRID * (1 - ERROR_GRID) ** 13)


@dataclass
class RobustDeltaSearch(DeltaSearch):
    """Probabilistic bisection over δ*, with ``label_error`` ε in (0, 0.5), or None to
    estimate it from the answers."""

    label_error: float | None = 0.1
    tolerance: float = 1.1  # done when the 90 % interval's ends are within this ratio
    log_belief: list[float] = field(default_factory=list)
    _joint_cache: tuple[int, np.ndarray] | None = field(default=None, init=False, repr=False,
                                                        compare=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.label_error is not None and not 0.0 < self.label_error < 0.5:
            raise TrajectoryError(f"label_error must be in (0, 0.5), or None to estimate it; "
                                  f"got {self.label_error}")
        if self.label_error is None:
            self.log_belief = []  # rebuilt from the history when asked
        elif not self.log_belief:
            self.log_belief = [0.0] * GRID
            for delta, ok in self.history:  # rebuilt from the answers alone
                self._update(delta, ok)

    # -- the belief -------------------------------------------------------------------
    @property
    def grid(self) -> np.ndarray:
        return self.delta0 * np.geomspace(LOW, HIGH, GRID)

    def _consistent(self) -> tuple[np.ndarray, np.ndarray]:
        """Per δ* on the grid: how many answers agree with it, and how many do not."""
        grid = self.grid
        agree = np.zeros(GRID)
        for delta, ok in self.history:
            agree += (grid >= delta) == ok
        return agree, len(self.history) - agree

    def _joint(self) -> np.ndarray:
        """P(δ*, ε | answers) on GRID × ERROR_GRID (estimated ε only; kept per history)."""
        if self._joint_cache is not None and self._joint_cache[0] == len(self.history):
            return self._joint_cache[1]
        agree, wrong = self._consistent()
        log = (agree[:, None] * np.log1p(-ERROR_GRID)[None] + wrong[:, None]
               * np.log(ERROR_GRID)[None] + np.log(ERROR_PRIOR)[None])
        p = np.exp(log - log.max())
        self._joint_cache = (len(self.history), p / p.sum())
        return self._joint_cache[1]

    def _posterior(self) -> np.ndarray:
        if self.label_error is None:
            return self._joint().sum(axis=1)
        lb = np.array(self.log_belief)
        p = np.exp(lb - lb.max())
        return p / p.sum()

    @property
    def error_estimate(self) -> float:
        """The label-error rate: given, or the posterior mean of ε."""
        if self.label_error is not None:
            return self.label_error
        return float(self._joint().sum(axis=0) @ ERROR_GRID)

    def _update(self, delta: float, success: bool) -> None:
        if self.label_error is None:
            return  # the joint belief is rebuilt from the history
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
        text = f"δ* in [{lo:.3g}, {hi:.3g}] with {CREDIBLE:.0%} belief"
        if self.label_error is None and self.history:
            text += f"; answers wrong about {self.error_estimate:.0%} of the time (estimated)"
        return text

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out.update(mode="robust", label_error=self.label_error, tolerance=self.tolerance)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustDeltaSearch:
        return cls(delta0=float(data["delta0"]),
                   history=[(float(d), bool(ok)) for d, ok in data.get("history", [])],
                   failure_intervals=_intervals(data.get("failure_intervals")),
                   delta_min=float(data.get("delta_min", 0.0)),  # the belief interval's ends
                   delta_max=None if data.get("delta_max") is None else float(data["delta_max"]),
                   label_error=(None if data.get("label_error", 0.1) is None
                                else float(data.get("label_error", 0.1))),
                   tolerance=float(data.get("tolerance", 1.1)))


def search_from_dict(data: dict[str, Any]) -> DeltaSearch:
    """The δ search a session stored, whichever kind."""
    if data.get("mode") == "robust":
        return RobustDeltaSearch.from_dict(data)
    return DeltaSearch.from_dict(data)
