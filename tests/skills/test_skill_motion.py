"""A skill's motion relative to its task frame: exact at the taught place, IK elsewhere."""

from __future__ import annotations

import numpy as np
import pytest

from forkful.robots.models.registry import skill_robot
from forkful.server.bootstrap import sample_demonstration
from forkful.skills.samples import plate_frame, sample_scoop
from forkful.skills.skill_motion import SkillMotion, SkillReachError
from forkful.teaching.task_frame import TaskFrame


def _pepper() -> SkillMotion:
    demo = sample_demonstration()
    model = skill_robot("pepper_left_arm")
    frame = TaskFrame.under_deepest_point(np.array([model.fk(q)[:3, 3]
                                                    for q in demo.positions]))
    return SkillMotion.from_joints("pepper_left_arm", frame, demo.times, demo.positions)


def test_the_taught_place_replays_the_taught_joints() -> None:
    motion = _pepper()
    assert motion.kind == "joint"
    assert np.array_equal(motion.joints_at(), motion.joints)
    assert np.array_equal(motion.joints_at(TaskFrame.from_list(motion.frame.to_list())),
                          motion.joints)  # the same frame, read back from the store


def test_another_place_follows_the_same_path_relative_to_the_food() -> None:
    ur5 = skill_robot("ur5")  # its skills are its spoon tip's
    t = np.arange(60) / 20.0
    q = np.tile([0.3, -1.4, 1.6, -1.8, -1.57, 0.0], (60, 1))
    q[:, 1] += 0.15 * np.sin(t)
    q[:, 0] += 0.2 * t / t[-1]
    frame = TaskFrame.under_deepest_point(np.array([ur5.fk(row)[:3, 3] for row in q]))
    motion = SkillMotion.from_joints("ur5", frame, t, q)
    there = frame.shifted([0.03, -0.02, 0.0])
    q2 = motion.joints_at(there)
    moved = there.relative(np.array([ur5.fk(row) for row in q2]))
    assert np.allclose(moved, motion.tool, atol=1e-5)  # same motion relative to the food
    assert np.abs(q2 - q).max() < 0.2  # and the same posture, near the taught one
    with pytest.raises(SkillReachError, match="cannot follow the skill"):
        motion.joints_at(frame.shifted([3.0, 0.0, 0.0]))


def test_the_sample_is_a_pose_skill_at_the_plate() -> None:
    sample = sample_scoop("niryo_one")
    assert sample.kind == "pose" and sample.frame.same_as(plate_frame("niryo_one"))
    assert sample.samples().shape == (len(sample.times), 7)
    again = SkillMotion.from_poses("niryo_one", sample.frame, sample.times, sample.samples())
    assert np.allclose(again.tool, sample.tool)
    assert sample.tip_in_frame()[:, 2].min() == pytest.approx(0.004, abs=1e-4)  # over the plate
    with pytest.raises(Exception, match="no joints"):
        sample.joints_at()


@pytest.mark.parametrize("robot", ["ur5", "kinova_mico", "pepper_left_arm", "niryo_one_v2"])
def test_a_skill_is_the_path_of_its_arms_spoon_not_its_flange(robot: str) -> None:
    """Every arm holds its spoon: a skill's tool poses are the spoon tip's, 10-13 cm out
    of the bare tool frame, and replaying them elsewhere keeps the spoon on the path."""
    from forkful.robots.models.registry import load_robot

    bare = load_robot(robot)
    from forkful.feeding.feeding_loop import READY_POSES

    start = np.array(READY_POSES.get(robot, bare.home))  # over the table, not singular
    q = np.tile(start, (20, 1)) + np.linspace(0.0, 0.2, 20)[:, None]
    frame = TaskFrame.of_joints(robot, q)
    motion = SkillMotion.from_joints(robot, frame, np.arange(20) / 10.0, q)
    tips = frame.matrix() @ motion.tool
    flange = np.array([bare.fk(row) for row in q])
    gap = np.linalg.norm(tips[:, :3, 3] - flange[:, :3, 3], axis=1)
    assert np.all(gap > 0.09) and np.all(gap < 0.14)
    if bare.dof < 6:  # five joints cannot hold a whole pose elsewhere
        return
    there = frame.shifted([0.01, 0.0, 0.0])
    q2 = motion.joints_at(there)
    spoon = skill_robot(robot)
    moved = there.relative(np.array([spoon.fk(row) for row in q2]))
    assert np.allclose(moved[:, :3, 3], motion.tool[:, :3, 3], atol=2e-3)
