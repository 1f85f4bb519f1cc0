from __future__ import annotations

import json

import numpy as np
import pytest

from forkful.errors import TrajectoryError
from forkful.teaching.costs import roughness, weighted_rms_distance
from forkful.teaching.psps import PSPS, DeltaSearch, propose
from forkful.teaching.worlds.synthetic import kinesthetic_demo


def test_reproduces_the_thesis_pepper_run() -> None:
    """δ0 = 0.1, teacher accepts δ <= 0.155: 0.1 ✓ 0.2 ✗ 0.15 ✓ 0.175 ✗ 0.1625 ✗ 0.15625 ✗."""
    search = DeltaSearch(0.1)
    asked = []
    for _ in range(6):
        delta = search.next_delta()
        asked.append(delta)
        search.report(delta <= 0.155)
    assert asked == [0.1, 0.2, 0.15, 0.175, 0.1625, 0.15625]
    assert [ok for _, ok in search.history] == [True, False, True, False, False, False]
    assert search.bounds == (0.15, 0.15625)
    assert search.best == 0.15


def test_doubles_until_the_first_failure() -> None:
    search = DeltaSearch(5)
    for expected in (5, 10, 20, 40):
        assert search.next_delta() == expected
        search.report(True)
    assert search.bounds == (40, None)
    search.report(False)  # 80 fails
    assert search.next_delta() == 60


def test_first_failure_bisects_towards_zero() -> None:
    search = DeltaSearch(1.0)
    search.report(False)
    assert search.best is None and search.bounds == (0.0, 1.0)
    assert search.next_delta() == 0.5


def test_next_delta_is_stable_until_reported() -> None:
    search = DeltaSearch(0.3)
    assert search.next_delta() == search.next_delta() == 0.3


def test_state_serialises_and_resumes_exactly() -> None:
    search = DeltaSearch(0.1)
    search.report(True)
    search.report(False, [[1.0, 2.0]])
    restored = DeltaSearch.from_dict(json.loads(json.dumps(search.to_dict())))
    assert restored == search
    assert restored.next_delta() == 0.15
    assert restored.failure_intervals == [(1.0, 2.0)]


def test_bad_inputs() -> None:
    with pytest.raises(TrajectoryError, match="delta0 must be a positive"):
        DeltaSearch(0)
    with pytest.raises(TrajectoryError, match=r"\[t0, t1\]"):
        DeltaSearch(1).report(False, [[2.0, 1.0]])


def test_success_intervals_are_ignored() -> None:
    search = DeltaSearch(1)
    search.report(True, [[0, 1]])
    assert search.failure_intervals == []


def test_proposal_is_the_smoothing_step_with_its_cost_and_distance() -> None:
    demo = kinesthetic_demo(n=300, robot="pepper_left_arm", seed=3)
    run = PSPS(demo, delta0=0.01)
    p = run.current()
    assert p.n == 0 and p.delta == 0.01 and p.label is None
    assert p.distance == pytest.approx(0.01, rel=1e-6)
    assert weighted_rms_distance(p.trajectory.positions, demo.positions, run.weights()) == (
        pytest.approx(p.distance))
    assert p.cost == pytest.approx(roughness(demo.times, p.trajectory.positions))
    assert p.cost < run.demo_cost
    assert p.trajectory.robot == "pepper_left_arm" and p.trajectory.names == demo.names
    assert run.current() is p  # unchanged until labelled


def test_failure_intervals_pull_the_next_proposal_towards_the_demo() -> None:
    demo = kinesthetic_demo(n=400, robot="pepper_left_arm", seed=4)
    interval = (demo.times[150], demo.times[250])
    mask = (demo.times >= interval[0]) & (demo.times <= interval[1])

    def gap_inside(run: PSPS) -> float:  # RMS distance to the demo inside the interval
        p = run.current()
        d = p.trajectory.positions[mask] - demo.positions[mask]
        return float(np.sqrt(np.mean(np.sum(d**2, axis=1))))

    plain, told = PSPS(demo, 0.05), PSPS(demo, 0.05)
    for run, intervals in ((plain, None), (told, [interval])):
        run.label(True)
        run.label(False, intervals)
    assert told.weights()[mask].min() == 10.0
    assert gap_inside(told) < 0.5 * gap_inside(plain)


def test_run_keeps_the_smoothest_success_and_improves_a_kinesthetic_demo() -> None:
    demo = kinesthetic_demo(n=600, robot="pepper_left_arm", seed=5)
    run = PSPS(demo, delta0=0.01)
    best = run.run(lambda traj: (float(traj.meta["delta"]) <= 0.05, [], ""), iterations=6)
    assert [p.delta for p in run.proposals] == [0.01, 0.02, 0.04, 0.08, 0.06, 0.05]
    assert best is run.proposals[-1] and best.label is True
    assert best.cost < run.demo_cost / 10
    assert run.search.bounds == (0.05, 0.06)
    assert best.summary()["delta"] == 0.05


def test_propose_with_zero_delta_is_the_demo() -> None:
    demo = kinesthetic_demo(n=50, seed=1)
    p = propose(demo, 0.0, np.ones(50))
    np.testing.assert_array_equal(p.trajectory.positions, demo.positions)
