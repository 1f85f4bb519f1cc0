"""Tool poses made an arm's joints: a kinesthetic recording held to what the arm did, a
person's fork motion placed on an arm and slowed as far as its limits need."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.robots.models.registry import skill_robot
from forkful.robots.transforms import matrix_to_pose
from forkful.skills.skill_transfer import TransferPlace
from forkful.teaching.formats.human_fork import window
from forkful.teaching.formats.trajectory_io import load_trajectory
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.task_frame import SCOOP_BOTTOM
from forkful.teaching.trajectory import Source
from forkful.transfer.pose_demonstration import (
    PoseReplayError,
    level_start,
    place_human_demonstration,
    poses_to_joints,
)


def _person(shared_data: Path) -> PoseTrajectory:
    poses = load_trajectory(shared_data / "demonstrations/human_fork/"
                            "subject11_potato_salad_1.csv")
    assert isinstance(poses, PoseTrajectory)
    return window(poses, 1.0, 3.2)  # the scoop, as the thesis truncated its recording


def test_a_persons_scoop_is_placed_on_the_ur5_and_slowed_for_its_limits(
        shared_data: Path) -> None:
    place = TransferPlace.at("ur5")
    placed = place_human_demonstration(_person(shared_data), "ur5",
                                       (float(place.xy[0]), float(place.xy[1])),
                                       place.config(SCOOP_BOTTOM))
    traj = placed.trajectory
    assert traj.robot == "ur5" and traj.source is Source.UPLOAD
    assert 1.0 < placed.slowdown < 20.0
    assert traj.times[-1] == pytest.approx(2.2 * placed.slowdown, rel=0.01)
    model = skill_robot("ur5")
    tips = np.array([model.fk(q)[:3, 3] for q in traj.positions])
    low = int(np.argmin(tips[:, 2]))
    assert np.linalg.norm(tips[low, :2] - place.xy) < 1e-3  # the pick on the food
    # The person's path relative to its pick, turned by the search's angle.
    person = level_start(_person(shared_data)).positions
    rel = person - person[int(np.argmin(person[:, 2]))]
    c, s = np.cos(placed.angle), np.sin(placed.angle)
    turned = rel @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    assert np.abs((tips - tips[low]) - turned).max() < 2e-3
    v = np.abs(np.diff(traj.positions, axis=0) / np.diff(traj.times)[:, None])
    assert np.all(v <= model.velocity_limits)  # within the arm's joint speed
    assert "slower than the person" in placed.describe()


def test_a_place_out_of_reach_is_refused_with_the_checks(shared_data: Path) -> None:
    with pytest.raises(PoseReplayError, match=r"at food \(3, 3\) m: .*unreachable"):
        place_human_demonstration(_person(shared_data), "ur5", (3.0, 3.0))


def test_kinesthetic_poses_are_held_only_to_what_ik_can_follow(shared_data: Path) -> None:
    """A contact the model invents (the elbow folded onto the base) refuses an upload,
    not the arm's own recording."""
    joints = load_trajectory(shared_data / "demonstrations/niryo_one/scoop_yogurt.txt",
                             robot="niryo_one")
    q = joints.positions.copy()
    bump = np.zeros(len(q))
    bump[15:66] = (1 - np.cos(np.linspace(0.0, 2 * np.pi, 51))) / 2
    q[:, 2] += bump * (-1.25 - q[:, 2])
    position, quaternion = matrix_to_pose(np.array([skill_robot("niryo_one").fk(r)
                                                    for r in q]))
    poses = PoseTrajectory(times=joints.times, positions=position, quaternions=quaternion)
    with pytest.raises(PoseReplayError, match=r"self_collision.*source=kinesthetic"):
        poses_to_joints(poses, "niryo_one", Source.UPLOAD)
    solved = poses_to_joints(poses, "niryo_one", Source.KINESTHETIC)
    assert solved.source is Source.KINESTHETIC
    assert np.abs(solved.positions - q).max() < 0.035  # the joints the arm had
