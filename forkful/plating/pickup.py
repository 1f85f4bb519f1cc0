"""The "pick up a slice" skill, placed on a slice and turned to suit the UR5 (chapter 5).

The skill (the Niryo One's "pickup", seeded with the sample) is a fork-tip path taught
on the Niryo One (a recording such as
``acquire_tomato.txt`` arm 1, or the generated sample of
:func:`forkful.teaching.worlds.synthetic.fork_pickup`). For each slice, its pick point
(the lowest tip position) goes onto the slice, and the rotation search of
:class:`forkful.transfer.retarget.Transfer` turns it about the vertical through
the slice: the cheapest collision-free rotation wins (or rotation 0 only, as recorded).

The path has the three phases of Fig. 5.1, found from the prongs' angle: **approach**
with the prongs near vertical, **turn** the fork, **lift** with them near horizontal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forkful.errors import ForkfulError
from forkful.plating.fork_rule import prong_angles
from forkful.plating.layout import PlatingLayout
from forkful.plating.wrist_camera import FORK_LENGTH
from forkful.robots.collision import Board
from forkful.robots.models.utensils import fork_on_flange
from forkful.robots.transforms import matrix_to_pose
from forkful.skills.roles import PICKUP, PICKUP_ROBOT
from forkful.skills.samples import sample_pickup
from forkful.skills.skill_motion import SkillMotion
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.task_frame import TaskFrame
from forkful.transfer.retarget import Transfer, TransferConfig

PHASE_SETTLED = np.radians(8)  # [rad] an angle this close to its end value has settled
PICK_HEIGHT = 0.004  # [m] the pick point lies this far above the board (inside the slice)


class PickupRefused(ForkfulError):
    """A pickup skill that plans nowhere on the board: refused before a run (HTTP 422)."""


class SliceSkipped(ForkfulError):
    """No rotation of the pickup works at this slice; ``reasons`` counts why."""

    def __init__(self, message: str, reasons: dict[str, int]) -> None:
        super().__init__(message)
        self.reasons = reasons


def pickup_from_poses(poses: PoseTrajectory, robot: str = PICKUP_ROBOT) -> SkillMotion:
    """A recorded fork-tip path (in ``robot``'s base frame) as a pose skill."""
    return SkillMotion(robot=robot, frame=TaskFrame.at(0.0, 0.0, 0.0),
                       times=poses.times - poses.times[0], tool=poses.matrices(),
                       name=poses.name or "recorded pickup")


def tip_path(skill: SkillMotion) -> PoseTrajectory:
    """The skill's fork-tip poses in its robot's base frame (where it was taught)."""
    position, quaternion = matrix_to_pose(skill.frame.matrix() @ skill.tool)
    return PoseTrajectory(times=skill.times - skill.times[0], positions=position,
                          quaternions=quaternion, robot=skill.robot, name=skill.name)


def phases(T_tip: np.ndarray) -> tuple[int, int]:
    """(first sample of the turn, first sample of the lift) of a pickup path (n, 4, 4)."""
    below = np.array([prong_angles(T)[0] for T in T_tip])
    start, end = below[0], below[-1]
    moved = np.nonzero(np.abs(below - start) > PHASE_SETTLED)[0]
    turn = int(moved[0]) if moved.size else len(below) - 1
    settled = np.nonzero(np.abs(below - end) <= PHASE_SETTLED)[0]
    lift = int(next((i for i in settled if i > turn and
                     np.all(np.abs(below[i:] - end) <= PHASE_SETTLED)), len(below) - 1))
    return turn, lift


@dataclass
class PickupPlan:
    """The UR5's joints (n, 6) [rad] at ``times`` [s] for one slice, and how it was chosen."""

    times: np.ndarray
    q: np.ndarray
    angle: float  # [rad] the turn about the slice
    cost: float  # [rad] joint-space path length
    turn_at: float  # [s] the phases' start times
    lift_at: float
    reasons: dict[str, int]


class PickupPlanner:
    """Plans the pickup skill at slices on ``layout``'s board for the UR5 and its fork."""

    def __init__(self, skill: SkillMotion, layout: PlatingLayout, rotate: bool = True,
                 rotations: int = 16) -> None:
        self.skill, self.layout, self.rotate = skill, layout, rotate
        self.poses = tip_path(skill)
        T = self.poses.matrices()
        turn, lift = phases(T)
        self.turn_at, self.lift_at = float(self.poses.times[turn]), float(self.poses.times[lift])
        # The fork on the flange (its box collides) is the camera's: FORK_LENGTH long.
        self.transfer = Transfer("ur5", TransferConfig(
            rotations=rotations, food_height=PICK_HEIGHT, board=Board(layout.board_size)))
        assert np.allclose(np.linalg.inv(self.transfer.T_tip_flange),
                           fork_on_flange(FORK_LENGTH))

    def plan(self, xy: np.ndarray) -> PickupPlan:
        """The cheapest feasible pickup at slice centre ``xy`` [m]; SliceSkipped if none."""
        result = self.transfer.transfer(self.poses, np.asarray(xy, dtype=float), self.rotate,
                                        board_xy=np.asarray(self.layout.board_center))
        reasons = result.reason_counts()
        if result.best is None or result.trajectory is None:
            codes = ", ".join(f"{n} {r}" for r, n in reasons.items()) or "no candidate"
            raise SliceSkipped(f"no {'rotation' if self.rotate else 'recorded heading'} of "
                               f"the pickup works at ({xy[0]:.3f}, {xy[1]:.3f}) m: {codes}",
                               reasons)
        return PickupPlan(result.trajectory.times, result.trajectory.positions,
                          result.best.angle, result.best.cost, self.turn_at, self.lift_at,
                          reasons)

    def preflight(self) -> None:
        """Before a run: the pickup must plan somewhere on the board (its centre and the
        centres of its four quarters); if it plans nowhere, :class:`PickupRefused` names
        every place tried and why, instead of a run that skips every slice."""
        cx, cy = self.layout.board_center
        qx, qy = self.layout.board_size[0] / 4, self.layout.board_size[1] / 4
        why = []
        for x, y in ((cx, cy), (cx - qx, cy - qy), (cx + qx, cy - qy), (cx - qx, cy + qy),
                     (cx + qx, cy + qy)):
            try:
                self.plan(np.array([x, y]))
                return
            except SliceSkipped as exc:
                codes = ", ".join(f"{n} {r}" for r, n in exc.reasons.items()) or "no candidate"
                why.append(f"at ({x:.3f}, {y:.3f}) m: {codes}")
        raise PickupRefused(f"the pickup {self.skill.name!r} cannot be carried to the UR5 "
                            f"anywhere on the board, so every slice would be skipped: "
                            + "; ".join(why))


__all__ = ["PICKUP", "PickupPlan", "PickupPlanner", "PickupRefused", "SliceSkipped", "phases",
           "pickup_from_poses", "sample_pickup", "tip_path"]
