"""Replaying a recorded utensil trajectory through the tracker, offset and slowed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from forkful.errors import ForkfulError
from forkful.robots.control.pose_tracker import PoseTracker, TrackerConfig
from forkful.robots.control.trajectory_player import (
    PoseRecording,
    TrajectoryPlayer,
    load_human_fork,
)
from forkful.robots.models.registry import load_robot


def _wave() -> PoseRecording:
    t = np.linspace(0.0, 2.0, 101)
    p = np.column_stack([0.03 * np.sin(np.pi * t), np.zeros_like(t), -0.02 * t])
    return PoseRecording(t, p, Rotation.from_rotvec(np.outer(0.2 * t, [0, 1, 0])))


def test_targets_are_the_recording_moved_to_the_anchor_offset_and_slowed() -> None:
    model = load_robot("ur5")
    anchor = model.fk(model.home)
    player = TrajectoryPlayer(_wave(), anchor, offset=np.array([0.01, 0.02, 0.0]))
    assert player.duration == pytest.approx(10.0)  # 5x slower by default
    start, end = player.target(0.0), player.target(10.0)
    np.testing.assert_allclose(start[:3, 3], anchor[:3, 3] + [0.01, 0.02, 0.0], atol=1e-12)
    np.testing.assert_allclose(start[:3, :3], anchor[:3, :3], atol=1e-12)
    np.testing.assert_allclose(end[:3, 3] - start[:3, 3], [0.0, 0.0, -0.04], atol=1e-9)
    turned = Rotation.from_matrix(end[:3, :3] @ start[:3, :3].T).magnitude()
    assert turned == pytest.approx(0.4, abs=1e-9)
    mid = player.target(2.5)  # recording time 0.5 s
    assert mid[0, 3] - start[0, 3] == pytest.approx(0.03, abs=1e-4)


def test_the_replayed_tool_follows_the_recording() -> None:
    model = load_robot("ur5")
    tracker = PoseTracker(model, TrackerConfig(translation_step=0.005, rotation_step=0.05))
    player = TrajectoryPlayer(_wave(), model.fk(model.home))
    times, joints, steps = player.run(tracker, model.home, rate_hz=50.0)
    assert times[-1] >= player.duration
    errors = [np.linalg.norm(model.fk(q)[:3, 3] - player.target(t)[:3, 3])
              for t, q in zip(times, joints, strict=True)]
    assert max(errors) < 0.003 and steps[-1].status == "reached"


def test_the_human_fork_scoop_replays_on_the_ur5(shared_data: Path) -> None:
    path = shared_data / "demonstrations" / "human_fork" / "subject11_potato_salad_1.csv"
    recording = load_human_fork(path, start=1.0, end=3.2)  # the scooping part
    assert recording.duration == pytest.approx(2.2, abs=0.02)
    model = load_robot("ur5")
    tracker = PoseTracker(model, TrackerConfig(translation_step=0.01, rotation_step=0.05))
    player = TrajectoryPlayer(recording, model.fk(model.home))
    _times, joints, steps = player.run(tracker, model.home, rate_hz=50.0)
    errors = [s.position_error for s in steps]
    assert np.mean(errors) < 0.003 and max(errors) < 0.012
    assert all(model.within_limits(q) for q in joints)


def test_bad_recordings_say_what_is_wrong(tmp_path: Path) -> None:
    bad = tmp_path / "fork.csv"
    bad.write_text("Time(s),P_x(m)\n0,1\n")
    with pytest.raises(ForkfulError, match="missing columns"):
        load_human_fork(bad)
    with pytest.raises(ForkfulError, match="slowdown"):
        TrajectoryPlayer(_wave(), np.eye(4), slowdown=0)
