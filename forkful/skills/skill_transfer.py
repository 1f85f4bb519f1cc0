"""A skill carried to another arm (thesis chapter 5): the rotation search, then the
simulation check of the chosen motion, before anything is stored.

The skill's motion is the path of its spoon's tip. The target arm holds its own spoon
(:mod:`forkful.robots.models.utensils`), so the transfer follows the tip with that
spoon on, and collides its handle, as the simulation check does. The path's pick point
(its lowest tip position) goes to the food: by default the dish feeding scoops from in
the target's scene (its plate, or its first bowl), as deep in it as it was in the
source's task frame. The search's own checks know the arm's reach, its joint limits
and speeds, the arm, the table and the dish's floor (coal); the chosen motion is then
slowed as far as the target's joint speed and acceleration limits need (a bigger arm's
are lower), and replayed in the simulation check (PyBullet), which knows the whole
scene: the dish's rim and the other dishes too. The cheapest candidates are checked in
turn (``MAX_SIMULATED_CANDIDATES``); a transfer none of them passes is refused with the
place and every check's count, never stored as an unsafe version.

The derived task frame moves with the path, so the motion relative to it is the
source's: ``F_B = Trans(food) · Rz(angle) · Trans(-pick) · F_A``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from forkful.errors import ConflictError
from forkful.robots.collision import Board
from forkful.robots.models.utensils import SKILL_UTENSIL
from forkful.robots.simulation.layouts import SceneObject, layout_for
from forkful.robots.simulation.safety_rules import stretch_needed
from forkful.skills.samples import plate_frame
from forkful.skills.skill_motion import SkillMotion
from forkful.teaching.task_frame import TaskFrame
from forkful.transfer.retarget import Transfer, TransferConfig, TransferResult, pick_index

#: The cheapest candidates the simulation check is asked about before a transfer is
#: refused (each check replays the whole motion in PyBullet, about 0.1-0.3 s).
MAX_SIMULATED_CANDIDATES = 8
#: The slowdown [×] the search allows a candidate's joint speeds; the chosen motion is
#: then stretched exactly as far as speeds and accelerations need (the note says how far).
MAX_STRETCH = 4.0
#: A bowl's floor as the scene builds it: a square of 1.4 radii, 6 mm thick.
BOWL_FLOOR = (1.4, 0.006)

#: A motion's simulation check: (safe | unsafe | unchecked, the reason if unsafe).
Check = Callable[[SkillMotion], tuple[str, str]]


@dataclass(frozen=True)
class TransferPlace:
    """Where the food is on the target arm: ``xy`` [m] and the dish's top ``z`` [m] in
    its base frame, the dish it is in (None: a place asked for, not a dish), and the
    table's height ``table_z`` [m]."""

    robot: str
    xy: np.ndarray
    z: float
    table_z: float
    dish: SceneObject | None

    @classmethod
    def of(cls, robot: str, frame: list[float] | None = None) -> TransferPlace:
        """The place ``frame`` asks for ([x, y, z, ...] in ``robot``'s base frame, the
        frame's z the food's surface), or by default the dish ``robot``'s feeding
        scoops from (:func:`forkful.skills.samples.plate_frame`)."""
        layout = layout_for(robot)
        if frame is not None:
            return cls(robot, np.array(frame[:2], dtype=float), float(frame[2]),
                       layout.table_z, None)
        dish = next((o for o in layout.objects if o.kind == "plate"), layout.objects[0])
        top = plate_frame(robot).position
        return cls(robot, np.array(top[:2], dtype=float), float(top[2]), layout.table_z,
                   dish)

    @classmethod
    def at(cls, robot: str, xy: tuple[float, float] | None = None) -> TransferPlace:
        """``robot``'s dish, or the place ``xy`` [m] asked for at the dish's height."""
        if xy is None:
            return cls.of(robot)
        top = float(plate_frame(robot).position[2])
        return cls.of(robot, [float(xy[0]), float(xy[1]), top, 1.0, 0.0, 0.0, 0.0])

    def describe(self) -> str:
        """``(x, y) m (ur5's plate)``: the place, and why it was used."""
        where = (f"{self.robot}'s {self.dish.name}, the default" if self.dish is not None
                 else "the place asked for")
        return f"({self.xy[0]:.3g}, {self.xy[1]:.3g}) m ({where})"

    def config(self, depth: float, rotations: int = 16) -> TransferConfig:
        """The search's config: the dish's floor as the board (a plate's top, a bowl's
        bottom), the pick ``depth`` [m] above the food's surface."""
        if self.dish is None:
            board = Board((0.2, 0.2, max(self.z - self.table_z, 0.002)))
        elif self.dish.kind == "plate":
            board = Board((2 * self.dish.radius, 2 * self.dish.radius, self.dish.height))
        else:
            board = Board((BOWL_FLOOR[0] * self.dish.radius, BOWL_FLOOR[0] * self.dish.radius,
                           BOWL_FLOOR[1]))
        return TransferConfig(rotations=rotations, board=board, table_z=self.table_z,
                              food_z=self.z + depth, duration_scale=MAX_STRETCH)


@dataclass
class SkillTransfer:
    """A transferred motion, the turn [rad] that made it, its simulation check, the place,
    the search's every candidate, what the check refused before, and how much slower
    than the source the motion is."""

    motion: SkillMotion
    angle: float
    safety: tuple[str, str]
    place: TransferPlace
    result: TransferResult
    refused: list[str]
    stretch: float = 1.0  # the motion's duration over the source's

    @property
    def feasible(self) -> int:
        """Candidates (rotation, IK branch) that passed the search's checks (collisions are
        checked in cost order only until one is free, as `forkful transfer` counts)."""
        return sum(c.feasible for c in self.result.candidates)


def transfer_skill(motion: SkillMotion, robot: str, check: Check,
                   frame: list[float] | None = None, label: str = "the skill"
                   ) -> SkillTransfer:
    """``motion`` (a joint skill's) carried to ``robot`` at ``frame`` (default: its dish),
    checked in simulation; ConflictError naming ``label``, the place and the checks
    when no candidate passes."""
    T_base = motion.frame.matrix() @ motion.tool
    k = pick_index(T_base)
    pick = T_base[k, :3, 3]
    place = TransferPlace.of(robot, frame)
    # The pick sits as deep in the target's food as it did in the source's frame.
    transfer = Transfer(robot, place.config(float(motion.tool[k, 2, 3])),
                        utensil=SKILL_UTENSIL)
    result = transfer.transfer(motion.base_path(), place.xy)
    refused: list[str] = []
    best = result.best
    while best is not None and best.q is not None:
        c, s = np.cos(best.angle), np.sin(best.angle)
        move = np.eye(4)
        move[:2, :2] = [[c, -s], [s, c]]
        move[:3, 3] = result.food - move[:3, :3] @ pick
        # The bigger arm may need more time for the same path: as slow as its joint
        # speed and acceleration limits need (the transfer's search held the speeds).
        stretch = stretch_needed(motion.times, best.q, transfer.robot.velocity_limits,
                                 transfer.robot.acceleration_limits)
        derived = SkillMotion.from_joints(robot, TaskFrame.from_matrix(
            move @ motion.frame.matrix()), motion.times * stretch, best.q, motion.name)
        safety = check(derived)
        if safety[0] != "unsafe":
            return SkillTransfer(derived, best.angle, safety, place, result, refused, stretch)
        best.reason, best.detail = "simulation", safety[1]
        refused.append(safety[1])
        best = (None if len(refused) >= MAX_SIMULATED_CANDIDATES
                else transfer.choose(result.candidates, place.xy))
    reasons = ", ".join(f"{n} {r}" for r, n in result.reason_counts().items())
    seen = f"; the simulation check said of the cheapest: {refused[0]}" if refused else ""
    raise ConflictError(f"{label} cannot be moved to {robot} at food "
                        f"{place.describe()}: {reasons or 'no candidate'}{seen}")
