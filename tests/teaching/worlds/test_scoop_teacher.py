"""The simulated food judging scoops: more food for deeper scoops, the same plate each time."""

from __future__ import annotations

import numpy as np
import pytest

from forkful.errors import TrajectoryError
from forkful.robots.models.registry import skill_robot
from forkful.server.bootstrap import sample_demonstration
from forkful.teaching.task_frame import TaskFrame
from forkful.teaching.worlds.scoop_teacher import SPACING, ScoopTeacher, tip_path


def test_the_tip_path_is_dense_enough_for_the_food() -> None:
    demo = sample_demonstration()
    model = skill_robot("pepper_left_arm")  # the spoon tip, as the teacher sees it
    t, tips = tip_path(model, demo.times, demo.positions)
    assert np.all(np.diff(t) >= 0) and t[0] == demo.times[0] and t[-1] == demo.times[-1]
    assert np.linalg.norm(np.diff(tips, axis=0), axis=1).max() <= SPACING * 1.05
    assert len(t) > demo.n  # points were put in


def test_grams_grow_with_depth_and_the_judgement_is_repeatable() -> None:
    demo = sample_demonstration()
    model = skill_robot("pepper_left_arm")  # the spoon tip, as the teacher sees it
    tips = np.array([model.fk(q)[:3, 3] for q in demo.positions])
    frame = TaskFrame.under_deepest_point(tips)
    teacher = ScoopTeacher.calibrated("pepper_left_arm", frame, demo.times, demo.positions)
    assert teacher.required_grams == pytest.approx(teacher.demonstration_grams / 2)
    grams = [ScoopTeacher("pepper_left_arm", frame.shifted([0, 0, -dz])).scoop(
        demo.times, demo.positions)[0] for dz in (0.0, 0.02, 0.022, 0.035)]
    assert grams[0] > grams[1] > grams[2] > grams[3] == 0.0  # food lower: less on the spoon
    first = teacher.judge(demo.times, demo.positions)
    assert first.success and teacher.judge(demo.times, demo.positions).grams == first.grams
    lifted = demo.positions.copy()
    unsafe = teacher.judge(demo.times, lifted, safe=False, unsafe_reason="hits the bowl")
    assert not unsafe.success and "hits the bowl" in unsafe.note
    assert unsafe.failure_intervals == [(max(0.0, teacher.window[0] - 0.5),
                                         min(demo.times[-1], teacher.window[1] + 0.5))]
    assert ScoopTeacher.from_dict(teacher.to_dict()).to_dict() == teacher.to_dict()


def test_the_frame_defaults_to_just_under_the_deepest_point() -> None:
    demo = sample_demonstration()
    model = skill_robot("pepper_left_arm")  # the spoon tip, as the teacher sees it
    tips = np.array([model.fk(q)[:3, 3] for q in demo.positions])
    frame = TaskFrame.under_deepest_point(tips)
    low = tips[np.argmin(tips[:, 2])]
    assert np.allclose(frame.position, low - [0, 0, 0.004])
    assert np.allclose(frame.points_in(low[None])[0], [0, 0, 0.004])
    moved = frame.shifted([0.01, -0.02, 0.0])
    assert np.allclose(moved.position, frame.position + np.array([0.01, -0.02, 0.0]))
    with pytest.raises(TrajectoryError, match="7 numbers"):
        TaskFrame.from_list([0, 0, 0])


def _real_scoop(shared_data) -> tuple[np.ndarray, np.ndarray]:
    from forkful.teaching.formats.trajectory_io import load_trajectory

    demo = load_trajectory(shared_data / "demonstrations/niryo_one/scoop_yogurt.txt",
                           robot="niryo_one")
    return demo.times - demo.times[0], demo.positions


def test_food_must_stay_in_the_spoon_until_the_motion_ends(shared_data) -> None:
    """The issue: the teacher weighed what the spoon touched, so a motion that scooped
    and then turned the spoon over was "scooped 6.00 g". The hand now rolls 2 rad
    after the scoop, away from any dish: everything is spilled, and the teacher fails it."""
    times, q = _real_scoop(shared_data)
    frame = TaskFrame.of_joints("niryo_one", q)
    teacher = ScoopTeacher.calibrated("niryo_one", frame, times, q)
    assert teacher.judge(times, q).success  # the arm's own scoop keeps its food
    rolled = q.copy()
    end = len(q) - 1
    turn = np.clip((np.arange(len(q)) - (end - 12)) / 10.0, 0.0, 1.0)  # the last 1.2 s
    rolled[:, 5] -= 2.0 * turn  # joint_6, the hand roll: the bowl turns past its side
    outcome = teacher.outcome(times, rolled)
    assert outcome.scooped == pytest.approx(teacher.demonstration_grams)  # it did scoop
    assert outcome.kept == 0.0 and outcome.spill.startswith("spilled it at t = ")
    verdict = teacher.judge(times, rolled)
    assert not verdict.success
    assert verdict.note.startswith("scooped 6.00 g but spilled it at t = ")
    assert verdict.note.endswith("; kept 0.00 g (needs 3.00 g)")


def test_the_pepper_serving_tips_its_rice_into_the_target_bowl() -> None:
    demo = sample_demonstration()
    frame = TaskFrame.of_joints("pepper_left_arm", demo.positions)
    outcome = ScoopTeacher("pepper_left_arm", frame).outcome(demo.times, demo.positions)
    assert outcome.kept == outcome.scooped > 1.0
    assert outcome.spill.startswith("tipped it into the target bowl")


def test_a_motion_that_is_not_a_scoop_is_refused_naming_the_task(shared_data) -> None:
    from forkful.errors import TrajectoryError

    times, q = _real_scoop(shared_data)
    high = TaskFrame.of_joints("niryo_one", q).shifted([0.0, 0.0, -0.2])  # food far below
    with pytest.raises(TrajectoryError, match="judges a scoop: food into the spoon"):
        ScoopTeacher.calibrated("niryo_one", high, times, q)
