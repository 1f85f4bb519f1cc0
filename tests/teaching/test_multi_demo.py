"""Several demonstrations of one task: aligned by DTW, combined with a spread, misfits
flagged, and the spread weighting PSPS's distance."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.errors import TrajectoryError
from forkful.teaching.costs import default_weights
from forkful.teaching.formats.trajectory_io import load_trajectory
from forkful.teaching.multi_demo import align_to, combine, dtw
from forkful.teaching.psps import PSPS, propose
from forkful.teaching.trajectory import Source, Trajectory
from forkful.teaching.worlds.rice_world import (
    DEPOSIT_REGION,
    RICE_REGION,
    RiceTeacher,
    demonstration,
    inside,
)


def people(count: int = 4, seed: int = 0) -> list[Trajectory]:
    return [demonstration(seed=1000 * seed + j, wander=25.0, warp=0.6) for j in range(count)]


def test_dtw_undoes_a_time_warp() -> None:
    t = np.linspace(0, 1, 200)
    a = np.column_stack([np.sin(2 * np.pi * t), np.cos(3 * t)])
    warped_t = t ** 1.6  # slow at first, then fast
    b = np.column_stack([np.sin(2 * np.pi * warped_t), np.cos(3 * warped_t)])
    path, _ = dtw(a, b)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (199, 199)
    assert np.all(np.diff(path, axis=0) >= 0)  # monotone
    aligned, distance = align_to(a, b)
    assert distance < 0.02 and np.abs(aligned - a).max() < 0.05
    assert np.mean(np.linalg.norm(a - b, axis=1)) > 10 * distance  # unaligned: far off


def test_the_combined_reference_succeeds_and_its_spread_follows_agreement() -> None:
    demos = people()
    c = combine(demos)
    assert c.members == [0, 1, 2, 3] and not c.flagged
    assert c.reference.source is Source.COMBINED
    assert RiceTeacher().judge(c.reference).success
    xy = c.reference.positions
    in_bowls = inside(xy, RICE_REGION) | inside(xy, DEPOSIT_REGION)
    free = xy[:, 1] > 250  # over the bowls, where the people's routes differ
    assert np.median(c.spread[in_bowls]) < 0.5 * np.median(c.spread[free])
    assert np.median(c.weights[in_bowls]) > 2 * np.median(c.weights[free])
    assert c.weights.mean() == pytest.approx(1.0)
    assert c.reference.meta["weights"] == pytest.approx(c.weights.tolist())


@pytest.mark.parametrize("seed", range(3))
def test_the_spread_weights_keep_proposals_close_where_people_agree(seed: int) -> None:
    """At equal δ, the weighted proposal spends its distance where the spread is wide:
    its deviation where the weights are high (top quarter) against where they are low
    (bottom quarter) is less than half the unweighted proposal's."""
    c = combine(people(seed=seed))
    ref = c.reference
    high = c.weights >= np.quantile(c.weights, 0.75)
    low = c.weights <= np.quantile(c.weights, 0.25)

    def off(weights: np.ndarray) -> np.ndarray:
        return np.linalg.norm(propose(ref, 20.0, weights).trajectory.positions
                              - ref.positions, axis=1)

    weighted, plain = off(PSPS(ref, 5.0).weights()), off(default_weights(ref.n))
    assert weighted[high].mean() / weighted[low].mean() < (
        0.5 * plain[high].mean() / plain[low].mean())


def test_a_partial_recording_is_flagged_not_averaged_in() -> None:
    demos = people()
    d = demos[1]
    partial = Trajectory(times=d.times[:300], positions=d.positions[:300], names=d.names,
                         space=d.space)
    c = combine([*demos, partial])
    assert [i for i, _ in c.flagged] == [4] and c.members == [0, 1, 2, 3]
    assert "not the same motion" in c.flagged[0][1]
    alone = combine(demos)
    np.testing.assert_allclose(c.reference.positions, alone.reference.positions, atol=1e-6)


def test_two_demonstrations_flag_nothing_and_bad_inputs_are_clear() -> None:
    demos = people(2)
    assert not combine(demos).flagged
    with pytest.raises(TrajectoryError, match="2 to 20"):
        combine(demos[:1])
    xyz = np.c_[demos[0].positions, demos[0].positions[:, :1]]
    other = Trajectory(times=demos[0].times, positions=xyz, names=("x", "y", "z"), space="task")
    with pytest.raises(TrajectoryError, match="one task on one robot"):
        combine([demos[0], other])
    long = Trajectory(times=np.arange(3000) / 100.0, positions=np.zeros((3000, 2)),
                      names=("x", "y"), space="task")
    with pytest.raises(TrajectoryError, match="resample"):
        combine([long, long])


def test_real_niryo_recordings_combine_and_the_other_task_is_flagged(shared_data: Path) -> None:
    """``scoop_yogurt.txt`` and two noisy, re-timed copies; ``wash_spoon.txt`` is another
    task recorded on the same arm."""
    d = shared_data / "demonstrations/niryo_one"
    scoop = load_trajectory(d / "scoop_yogurt.txt", robot="niryo_one")
    wash = load_trajectory(d / "wash_spoon.txt", robot="niryo_one")
    rng = np.random.default_rng(0)
    copies = []
    for k in range(2):
        s = np.linspace(0, 1, scoop.n) ** (1.0 + 0.2 * k)  # re-timed
        q = np.array([np.interp(s * (scoop.n - 1), np.arange(scoop.n), col)
                      for col in scoop.positions.T]).T + rng.normal(0, 0.01, scoop.positions.shape)
        copies.append(Trajectory(times=scoop.times, positions=q, names=scoop.names,
                                 robot="niryo_one", source=Source.KINESTHETIC))
    c = combine([scoop, *copies, wash])
    assert [i for i, _ in c.flagged] == [3] and c.members == [0, 1, 2]
    assert c.reference.robot == "niryo_one" and c.reference.n == scoop.n
    c.reference.check_joint_limits()
