"""The noise-tolerant δ search: probabilistic bisection that keeps only confirmed successes."""

from __future__ import annotations

import numpy as np
import pytest

from forkful.errors import TrajectoryError
from forkful.teaching.psps import PSPS, DeltaSearch
from forkful.teaching.robust_search import RobustDeltaSearch, search_from_dict
from forkful.teaching.worlds.rice_world import RiceTeacher, demonstration


def _run(search: DeltaSearch, limit: float, answers: list[bool] | None = None,
         budget: int = 15) -> DeltaSearch:
    """Answer ``budget`` questions as a teacher whose limit is ``limit`` (or as told)."""
    for k in range(budget):
        delta = search.next_delta()
        ok = answers[k] if answers is not None and k < len(answers) else delta <= limit
        search.report(ok)
        if search.converged:
            break
    return search


def test_it_starts_small_and_doubles_like_algorithm_1() -> None:
    search = RobustDeltaSearch(0.1)
    asked = []
    for _ in range(4):
        asked.append(search.next_delta())
        search.report(True)
    assert asked == [0.1, 0.2, 0.4, 0.8]  # never a leap far past what worked


def test_it_finds_the_limit_and_says_how_sure_it_is() -> None:
    search = _run(RobustDeltaSearch(0.1, label_error=0.05), limit=1.3, budget=30)
    lo, hi = search.interval()
    assert lo <= 1.3 <= hi * 1.02 and search.converged
    assert 1.15 < search.best <= 1.3  # an answered success, just under the limit
    assert search.confidence().startswith("δ* in [") and "90% belief" in search.confidence()


def test_one_wrong_failure_early_does_not_cost_the_range() -> None:
    # The caretaker taps Failure by mistake at the second question (δ = 0.2).
    wrong = [True, False]
    a1 = _run(DeltaSearch(0.1), limit=1.3, answers=wrong)
    robust = _run(RobustDeltaSearch(0.1), limit=1.3, answers=wrong)
    assert a1.best < 0.2  # Algorithm 1 never asks above 0.2 again
    assert robust.best > 1.0  # the following answers tilted the belief back


def test_a_lucky_success_past_the_limit_is_not_kept() -> None:
    search = RobustDeltaSearch(0.1)
    for ok in (True, True, True, True):  # 0.1 .. 0.8 work
        search.report(ok)
    # Past the limit (0.9): failures at 1.6 and 1.2, then a chance success at 1.0 ...
    answers = iter([False, False, True])
    for _ in range(3):
        search.report(next(answers))
    lucky = search.history[-1][0]
    assert search.history[-1][1] and lucky > 0.9
    # ... which is kept only once the evidence says it works; two failures nearby say not.
    for _ in range(4):
        search.report(search.next_delta() <= 0.9)
    assert search.best is not None and search.best <= 0.9 + 1e-9
    assert not search.keeps(1.6)


def test_psps_keeps_the_confirmed_success_and_the_state_survives_a_restart() -> None:
    demo, teacher = demonstration(), RiceTeacher()
    run = PSPS(demo, 5.0, search=RobustDeltaSearch(5.0))
    for _ in range(10):
        p = run.current()
        run.label(teacher.judge(p.trajectory).success)
    kept = run.best
    assert kept is not None and teacher.judge(kept.trajectory).success
    stored = run.search.to_dict()
    again = search_from_dict(stored)
    assert isinstance(again, RobustDeltaSearch)
    assert again.next_delta() == run.search.next_delta()
    assert np.allclose(again.interval(), run.search.interval())
    # The interval a session shows (delta_min, delta_max) comes back too: it was 0 and
    # None after every read of a stored session.
    assert (again.delta_min, again.delta_max) == (run.search.delta_min, run.search.delta_max)
    assert again.delta_max is not None and 0 < again.delta_min < again.delta_max
    assert type(search_from_dict(DeltaSearch(5.0).to_dict())) is DeltaSearch
    with pytest.raises(TrajectoryError, match="label_error"):
        RobustDeltaSearch(1.0, label_error=0.6)


def test_the_label_error_rate_is_estimated_from_the_answers() -> None:
    """Consistent answers lower the estimate (and it converges as fast as with a small
    given rate); contradicting answers raise it."""
    clean = _run(RobustDeltaSearch(0.1, label_error=None), limit=1.3, budget=30)
    assert clean.error_estimate < 0.08 and clean.converged  # the prior (1/8) pulled down
    assert 1.15 < clean.best <= 1.3
    given = _run(RobustDeltaSearch(0.1, label_error=0.05), limit=1.3, budget=30)
    assert clean.iteration <= given.iteration + 3
    noisy = RobustDeltaSearch(0.1, label_error=None)
    rng = np.random.default_rng(3)
    for _ in range(30):
        ok = noisy.next_delta() <= 1.3
        noisy.report((not ok) if rng.random() < 0.25 else ok)
    assert noisy.error_estimate > 0.12
    assert "estimated" in noisy.confidence()
    again = search_from_dict(noisy.to_dict())
    assert isinstance(again, RobustDeltaSearch) and again.label_error is None
    assert again.error_estimate == pytest.approx(noisy.error_estimate)
    assert again.next_delta() == noisy.next_delta()
