"""A skill carried to another arm holds that arm's spoon, goes to its dish, and is never
kept when the simulation check refuses it.

The issue: the skill transfer treated the UR5's bare flange as the spoon tip, so the
real Niryo scoop found nothing on the UR5 ("90 self_collision, 38 table"), and a
transfer to niryo_one_v2 answered 201 with a version whose own check said "hand_link
hits the plate". Each real joint recording of the thesis's arm is carried to every
other arm here, with the real PyBullet check.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.errors import ConflictError
from forkful.robots.models.registry import skill_robot
from forkful.robots.simulation.safety import SafetyChecker
from forkful.skills.skill_motion import SkillMotion
from forkful.skills.skill_transfer import MAX_SIMULATED_CANDIDATES, TransferPlace, transfer_skill
from forkful.teaching.formats.trajectory_io import load_trajectory
from forkful.teaching.task_frame import TaskFrame

TARGETS = ["ur5", "kinova_mico", "pepper_left_arm", "niryo_one_v2"]
JOINT_RECORDINGS = ["scoop_yogurt.txt", "deposit_yogurt.txt", "wash_spoon.txt"]
_CHECKERS: dict[str, SafetyChecker] = {}


def _check(motion: SkillMotion) -> tuple[str, str]:
    checker = _CHECKERS.setdefault(motion.robot, SafetyChecker(motion.robot))
    assert motion.joints is not None
    report = checker.check(motion.times, motion.joints)
    return ("safe", "") if report.ok else ("unsafe", report.reason)


def _recorded(shared_data: Path, name: str) -> SkillMotion:
    demo = load_trajectory(shared_data / "demonstrations" / "niryo_one" / name,
                           robot="niryo_one")
    return SkillMotion.from_joints("niryo_one", TaskFrame.of_joints("niryo_one", demo.positions),
                                   demo.times - demo.times[0], demo.positions, name)


@pytest.mark.parametrize("name", JOINT_RECORDINGS)
def test_every_real_recording_reaches_every_arm_safely_or_says_where_and_why(
        shared_data: Path, name: str) -> None:
    source = _recorded(shared_data, name)
    moved_to = []
    for robot in TARGETS:
        place = TransferPlace.of(robot)
        try:
            moved = transfer_skill(source, robot, _check)
        except ConflictError as exc:  # refused: the place and the checks' counts
            assert place.describe() in str(exc)
            assert any(r in str(exc) for r in ("unreachable", "joint_jump", "velocity",
                                               "self_collision", "table", "board",
                                               "simulation"))
            continue
        moved_to.append(robot)
        assert moved.safety == ("safe", "")  # its own check, the one the store keeps
        assert _check(moved.motion) == ("safe", "")
        # The same spoon path relative to the food, within IK's tolerance...
        assert np.abs(moved.motion.tool[:, :3, 3] - source.tool[:, :3, 3]).max() < 2e-3
        # ...made by that arm's spoon, whose tip is the target's dish's food.
        spoon = skill_robot(robot)
        tips = np.array([spoon.fk(q)[:3, 3] for q in moved.motion.joints])  # type: ignore
        low = tips[int(np.argmin(tips[:, 2]))]
        assert np.linalg.norm(low[:2] - place.xy) < 1e-3
        assert moved.stretch >= 1.0
    assert "ur5" in moved_to  # the thesis's own transfer: from the Niryo One to the UR5


def test_the_ur5_spoon_is_what_is_checked_not_the_bare_flange(shared_data: Path) -> None:
    """The derived joints put the UR5's spoon tip (12.7 cm past the flange) on the food:
    the flange alone stays well above it."""
    from forkful.robots.models.registry import load_robot

    moved = transfer_skill(_recorded(shared_data, "scoop_yogurt.txt"), "ur5", _check)
    q = moved.motion.joints
    assert q is not None
    flange = np.array([load_robot("ur5").fk(row)[:3, 3] for row in q])
    spoon = np.array([skill_robot("ur5").fk(row)[:3, 3] for row in q])
    assert np.linalg.norm(flange - spoon, axis=1).min() > 0.12


def test_a_transfer_the_simulation_refuses_is_never_kept(shared_data: Path) -> None:
    """Each of the cheapest candidates is checked in turn; when the check refuses them
    all, the transfer is refused, naming the place and what the check said."""
    asked: list[SkillMotion] = []

    def refuse(motion: SkillMotion) -> tuple[str, str]:
        asked.append(motion)
        return "unsafe", "hand_link hits the plate at t = 1.7 s"

    with pytest.raises(ConflictError) as caught:
        transfer_skill(_recorded(shared_data, "scoop_yogurt.txt"), "ur5", refuse,
                       label="skill 7")
    text = str(caught.value)
    assert text.startswith("skill 7 cannot be moved to ur5 at food (0.45, 0.25) m (ur5's plate")
    assert f"{MAX_SIMULATED_CANDIDATES} simulation" in text and "hand_link hits the plate" in text
    assert len(asked) == MAX_SIMULATED_CANDIDATES
    angles = {round(float(np.arctan2(m.frame.matrix()[1, 0], m.frame.matrix()[0, 0])), 6)
              for m in asked}
    assert len(angles) > 1 or len({m.joints.tobytes() for m in asked}) > 1  # type: ignore


def test_a_place_asked_for_is_used_and_said(shared_data: Path) -> None:
    moved = transfer_skill(_recorded(shared_data, "scoop_yogurt.txt"), "ur5", _check,
                           frame=[0.40, -0.20, 0.015, 1, 0, 0, 0])
    assert moved.place.describe() == "(0.4, -0.2) m (the place asked for)"
    spoon = skill_robot("ur5")
    tips = np.array([spoon.fk(q)[:3, 3] for q in moved.motion.joints])  # type: ignore
    assert np.linalg.norm(tips[int(np.argmin(tips[:, 2]))][:2] - [0.40, -0.20]) < 1e-3
