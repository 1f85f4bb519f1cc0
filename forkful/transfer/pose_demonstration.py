"""Tool poses made a robot's joint demonstration: one rule for the upload route, the
tablet's form and ``forkful import``.

The poses are the path of the arm's spoon tip (``SKILL_UTENSIL``), or of its fork when
the recording says so (the UR5's chapter-5 pickup). Where they were
recorded (no food place given), the arm follows them as recorded: the transfer's
identity. A **kinesthetic** recording is what the arm itself did, moved by hand, so it
is held only to what IK can follow (reachable, no joint jump, within the joint range),
as a kinesthetic joint recording is: a contact or a speed beyond the model is the
model's fault, which the session then says once in its ``model_note`` and allows its
proposals (:class:`forkful.robots.simulation.safety_rules.Allowance`). Any other
recording, or one moved to a food place, must pass every check.

A **person's** fork recording (:mod:`forkful.teaching.formats.human_fork`) is in the
motion-capture frame, not a robot's: it is placed on the arm
(:func:`place_human_demonstration`). Its turns relative to its first sample are applied
to a level spoon, its bowl up (the thesis replays the fork's rotation since the start),
its lowest point goes to the food, the rotation search finds the heading the arm can
follow, and the motion is slowed as far as the arm's joint limits need (a person's
hand is quicker than any of these arms; the thesis slowed it 5×), saying by how much.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from forkful.errors import ForkfulError
from forkful.robots.models.utensils import SKILL_UTENSIL
from forkful.robots.simulation.safety_rules import stretch_needed
from forkful.robots.transforms import wxyz_to_xyzw, xyzw_to_wxyz
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import Source, Trajectory
from forkful.transfer.retarget import Transfer, TransferConfig

#: A kinesthetic recording's speeds are not judged here (the session allows its peaks).
UNJUDGED_SPEED = 1e9
#: The most a person's motion may be slowed to fit an arm [×] (the thesis used 5×).
MAX_HUMAN_SLOWDOWN = 20.0
#: A level spoon pointing along +x, its bowl (the tip's +y, ``BOWL_AXIS``) up.
LEVEL_SPOON = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: [Hz] a person's recording is resampled to this before it is followed: motion
#: capture at 100+ Hz carries jitter whose finite-difference accelerations would
#: otherwise decide the slowdown.
HUMAN_RATE_HZ = 10.0
#: [s] the longest person's motion placed on an arm (a scoop lasts seconds; cut a longer
#: recording to its scoop with start and end): bounds the resampled path and the search.
MAX_HUMAN_SECONDS = 120.0


class PoseReplayError(ForkfulError):
    """The tool poses cannot be followed by the arm (HTTP 422); says where and why."""


def poses_to_joints(poses: PoseTrajectory, robot: str, source: Source,
                    food: tuple[float, float] | None = None,
                    utensil: str = SKILL_UTENSIL) -> Trajectory:
    """``robot``'s joints [rad] following ``poses`` (the tip of its ``utensil``) where
    they were recorded, or moved to ``food`` (x, y) [m]; :class:`PoseReplayError` naming
    the checks that refused."""
    as_performed = source is Source.KINESTHETIC and food is None
    config = (TransferConfig(check_collisions=False, velocity_scale=UNJUDGED_SPEED)
              if as_performed else TransferConfig())
    transfer = Transfer(robot, config, utensil=utensil)
    if food is None:
        result = transfer.identity(poses)
        where = "where they were recorded"
    else:
        result = transfer.transfer(poses, np.array(food, dtype=float))
        where = f"at food ({food[0]:g}, {food[1]:g}) m"
    if result.trajectory is None:
        reasons = ", ".join(f"{n} {r}" for r, n in result.reason_counts().items())
        hint = ("" if as_performed or source is Source.KINESTHETIC else
                "; if the arm performed them (moved by hand), upload with "
                "source=kinesthetic")
        raise PoseReplayError(f"these tool poses cannot be replayed on {robot} {where}: "
                              f"{reasons or 'no candidate'}{hint}")
    return result.trajectory.replace(source=source, name=poses.name or "poses",
                                     meta={**result.trajectory.meta, "from": "tool poses"})


@dataclass(frozen=True)
class PlacedDemonstration:
    """A person's motion as ``robot``'s joints, and how it was placed: the food (x, y)
    [m], the turn [rad] about the vertical, how many times slower than the person, and
    the search's candidates (feasible of all)."""

    trajectory: Trajectory
    food: tuple[float, float]
    angle: float
    slowdown: float
    feasible: int
    candidates: int

    def describe(self) -> str:
        return (f"placed at food ({self.food[0]:.3g}, {self.food[1]:.3g}) m, turned "
                f"{np.degrees(self.angle):.0f}° ({self.feasible} of {self.candidates} "
                f"candidates feasible), {self.slowdown:.2g}× slower than the person for "
                f"{self.trajectory.robot}'s joint speed and acceleration limits")


def level_start(poses: PoseTrajectory, rate_hz: float = HUMAN_RATE_HZ) -> PoseTrajectory:
    """``poses`` at ``rate_hz`` [Hz] (positions interpolated, rotations slerped), turned
    so that the first is a level spoon pointing along +x, its bowl up (``LEVEL_SPOON``),
    and each later one keeps its rotation since the first (in the recording's frame)."""
    rotations = Rotation.from_quat(wxyz_to_xyzw(np.asarray(poses.quaternions)))
    level = Rotation.from_matrix(LEVEL_SPOON)
    t = np.asarray(poses.times, dtype=float) - float(poses.times[0])
    times = np.arange(0.0, t[-1] + 1e-9, 1.0 / rate_hz)
    if times[-1] < t[-1]:
        times = np.append(times, t[-1])
    positions = np.column_stack([np.interp(times, t, poses.positions[:, k]) for k in range(3)])
    relative = Slerp(t, rotations)(times) * rotations[0].inv() * level
    return PoseTrajectory(times=times, positions=positions,
                          quaternions=xyzw_to_wxyz(relative.as_quat()), frame="tip",
                          source=poses.source, name=poses.name)


def place_human_demonstration(poses: PoseTrajectory, robot: str, food: tuple[float, float],
                              config: TransferConfig | None = None,
                              utensil: str = SKILL_UTENSIL) -> PlacedDemonstration:
    """A person's fork ``poses`` as ``robot``'s joints at ``food`` (x, y) [m] (``config``:
    the dish's board and the pick's height); PoseReplayError naming the checks."""
    duration = float(poses.times[-1] - poses.times[0])
    if duration > MAX_HUMAN_SECONDS:
        raise PoseReplayError(f"this person's motion lasts {duration:.4g} s; at most "
                              f"{MAX_HUMAN_SECONDS:g} s is placed on an arm: keep its scoop "
                              "with start and end [s]")
    base = config or TransferConfig()
    config = TransferConfig(**{**base.__dict__, "duration_scale": MAX_HUMAN_SLOWDOWN})
    transfer = Transfer(robot, config, utensil=utensil)
    result = transfer.transfer(level_start(poses), np.array(food, dtype=float))
    if result.trajectory is None or result.best is None:
        reasons = ", ".join(f"{n} {r}" for r, n in result.reason_counts().items())
        raise PoseReplayError(f"this person's fork motion cannot be followed by {robot} at "
                              f"food ({food[0]:g}, {food[1]:g}) m: {reasons or 'no candidate'}"
                              f" (slowed up to {MAX_HUMAN_SLOWDOWN:g}×)")
    traj = result.trajectory
    slowdown = stretch_needed(traj.times, traj.positions, transfer.robot.velocity_limits,
                              transfer.robot.acceleration_limits)
    feasible = sum(c.feasible for c in result.candidates)
    placed = traj.replace(times=traj.times * slowdown, source=poses.source,
                          name=poses.name or "person's fork",
                          meta={**traj.meta, "from": "a person's fork poses",
                                "slowdown": slowdown})
    return PlacedDemonstration(placed, (float(food[0]), float(food[1])), result.best.angle,
                               slowdown, feasible, len(result.candidates))
