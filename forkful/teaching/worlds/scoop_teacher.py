"""The automatic teacher in simulation: simulated food judges each scoop.

In thesis §4.3.3 the teacher weighed the rice each proposal served and called it a
failure below half of what the demonstration served. :class:`ScoopTeacher` does the
same with the simulated food of :mod:`forkful.robots.simulation.food`: a fresh plate
of food lies level at the skill's task frame, the spoon tip follows the trajectory
(forward kinematics, densified to ``SPACING``), and the grams it holds decide.
A trajectory that failed the simulation check (a collision, a limit) fails too.

What counts is what the task gets, not what the spoon touched: the food must stay in
the spoon until the motion ends. The spoon's bowl opens toward its tip frame's +y
(``BOWL_AXIS``; measured on the real Niryo One recordings, where every scoop starts and
ends with the tip's y within 8-21° of vertical). Once the spoon has left the food, a
bowl turned further than the food's ``SPILL_DEG`` from upright drops what it holds:
over another dish of the scene (Pepper's target bowl, §4.3.3) that is served, anywhere
else it is spilled, and the proposal scooped nothing the task can use. A motion whose
demonstration keeps no food is not a scoop, and the teacher refuses it, saying what
it judges.

A failure says when it went wrong: the time the demonstration spent in the food,
which is where a proposal must stay close to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from forkful.errors import TrajectoryError
from forkful.robots.models.registry import skill_robot
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.models.utensils import BOWL_AXIS
from forkful.robots.simulation.food import FOODS, Plate, Spoon, food
from forkful.robots.simulation.layouts import layout_for
from forkful.teaching.task_frame import TaskFrame

SPACING = 0.001  # [m] largest tip step between the points the food sees
REQUIRED_SHARE = 0.5  # of the demonstration's grams (the thesis's 50 %)
MIN_DEMO_GRAMS = 0.5  # [g] a demonstration scooping less missed the food
PLATE_SEED = 0  # every trajectory is judged on the same plate
#: [deg] how far from upright a bowl may turn before the food falls out: cohesive rice
#: holds until the bowl is on its side, free-flowing nuts roll out sooner.
SPILL_DEG = {"rice": 90.0, "nuts": 70.0}
#: What the automatic teacher judges, as a caretaker reads it.
TASK = ("a scoop: food into the spoon, kept in it until the motion ends (or tipped into "
        "another dish of the scene)")


def tip_path(model: RobotModel, times: np.ndarray, q: np.ndarray,
             spacing: float = SPACING) -> tuple[np.ndarray, np.ndarray]:
    """Times (m,) [s] and tool positions (m, 3) [m, base frame] along ``q`` (n, dof),
    with joint-space points put in wherever the tool would step more than ``spacing``."""
    t, poses = tip_poses(model, times, q, spacing)
    return t, poses[:, :3, 3]


def tip_poses(model: RobotModel, times: np.ndarray, q: np.ndarray,
              spacing: float = SPACING) -> tuple[np.ndarray, np.ndarray]:
    """Times (m,) [s] and tool poses (m, 4, 4) [base frame] along ``q`` (n, dof), densified
    as :func:`tip_path` is."""
    poses = np.array([model.fk(row) for row in q])
    tips = poses[:, :3, 3]
    steps = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    out_t, out_p = [times[:1]], [poses[:1]]
    for k, step in enumerate(steps):
        parts = max(1, int(np.ceil(step / spacing)))
        if parts == 1:
            out_t.append(times[k + 1: k + 2])
            out_p.append(poses[k + 1: k + 2])
            continue
        s = np.linspace(0.0, 1.0, parts + 1)[1:]
        qs = q[k] + s[:, None] * (q[k + 1] - q[k])
        out_t.append(times[k] + s * (times[k + 1] - times[k]))
        out_p.append(np.array([model.fk(row) for row in qs]))
    return np.concatenate(out_t), np.concatenate(out_p)


@dataclass(frozen=True)
class ScoopOutcome:
    """What a motion did with the food: grams [g] scooped, grams the task gets (kept to
    the end, or tipped into another dish), the time span [s] in the food, and what
    became of it when the bowl turned over ("" when it stayed upright)."""

    scooped: float
    kept: float
    window: tuple[float, float]
    spill: str = ""


@dataclass
class ScoopJudgement:
    """The teacher's answer, the grams [g] the task gets (kept), and where it failed [s].
    ``scooped`` [g]: what the spoon picked up, when more than it kept."""

    success: bool
    grams: float
    required: float
    reasons: list[str] = field(default_factory=list)
    failure_intervals: list[tuple[float, float]] = field(default_factory=list)
    scooped: float | None = None

    @property
    def note(self) -> str:
        """The caretaker's line: 'scooped 6.00 g (needs 3.00 g)', or what was lost first
        and then what was kept."""
        if self.scooped is not None and self.scooped > self.grams:
            said = f"kept {self.grams:.2f} g (needs {self.required:.2f} g)"
        else:
            said = f"scooped {self.grams:.2f} g (needs {self.required:.2f} g)"
        return "; ".join([*self.reasons, said]) if self.reasons else said


@dataclass(frozen=True)
class ScoopTeacher:
    """Judges joint trajectories of ``robot`` scooping ``food`` at ``frame``."""

    robot: str
    frame: TaskFrame
    food: str = "rice"
    required_grams: float = 1.0  # [g]
    demonstration_grams: float = 0.0  # [g]
    window: tuple[float, float] = (0.0, 0.0)  # [s] the demonstration's time in the food

    def __post_init__(self) -> None:
        if self.food not in FOODS:
            raise TrajectoryError(f"unknown food {self.food!r}; choose one of: "
                                  f"{', '.join(FOODS)}")

    @classmethod
    def calibrated(cls, robot: str, frame: TaskFrame, times: np.ndarray, demo: np.ndarray,
                   food_name: str = "rice", share: float = REQUIRED_SHARE) -> ScoopTeacher:
        """Asks for ``share`` of what the demonstration ``demo`` (n, dof) [rad] scoops and
        keeps; refuses a demonstration that is not a scoop, naming the task it judges."""
        probe = cls(robot, frame, food_name)
        outcome = probe.outcome(times, demo)
        if outcome.kept < MIN_DEMO_GRAMS:
            what = (f"scoops only {outcome.scooped:.2f} g of {food_name} from food laid at "
                    f"the task frame {np.round(frame.position, 3).tolist()} m; put the frame "
                    "where the food was" if outcome.scooped < MIN_DEMO_GRAMS else
                    f"scoops {outcome.scooped:.2f} g but {outcome.spill}")
            raise TrajectoryError(
                f"the automatic teacher judges {TASK}; the demonstration {what} (at least "
                f"{MIN_DEMO_GRAMS} g must stay in the spoon)")
        return cls(robot, frame, food_name, share * outcome.kept, outcome.kept,
                   outcome.window)

    def outcome(self, times: np.ndarray, q: np.ndarray) -> ScoopOutcome:
        """What the spoon scoops from a fresh plate, what stays in it to the end (or is
        tipped into another dish), and the time span [s] the tip was in food."""
        model = skill_robot(self.robot)
        t, poses = tip_poses(model, np.asarray(times, float), np.asarray(q, float))
        local = self.frame.points_in(poses[:, :3, 3])
        plate = Plate(food(self.food), rng=np.random.default_rng(PLATE_SEED))
        grams = plate.scoop(local, Spoon())
        top = float(plate.h.max()) + 0.0
        inside = (np.abs(local[:, 0]) <= plate.x[-1]) & (np.abs(local[:, 1]) <= plate.y[-1])
        wet = np.flatnonzero(inside & (local[:, 2] < top))
        window = (float(t[wet[0]]), float(t[wet[-1]])) if wet.size else (0.0, 0.0)
        if not wet.size or grams <= 0.0:
            return ScoopOutcome(grams, grams, window)
        up = np.degrees(np.arccos(np.clip(poses[:, 2, BOWL_AXIS], -1.0, 1.0)))
        after = np.flatnonzero((np.arange(len(t)) > wet[-1]) & (up > SPILL_DEG[self.food]))
        if not after.size:
            return ScoopOutcome(grams, grams, window)
        k = int(after[0])
        dish = self._dish_under(poses[k, :3, 3])
        when = f"at t = {t[k] - t[0]:.1f} s (the bowl {up[k]:.0f}° from upright)"
        if dish is None:
            return ScoopOutcome(grams, 0.0, window, f"spilled it {when}")
        return ScoopOutcome(grams, grams, window, f"tipped it into the {dish} {when}")

    def scoop(self, times: np.ndarray, q: np.ndarray) -> tuple[float, tuple[float, float]]:
        """Grams [g] the task gets from a fresh plate (:meth:`outcome`), and the time span
        [s] the tip was in food."""
        outcome = self.outcome(times, q)
        return outcome.kept, outcome.window

    def _dish_under(self, point: np.ndarray) -> str | None:
        """The scene's dish ``point`` [m, base frame] is over, other than the one the food
        is scooped from (None: over the table, or back over the food)."""
        food_xy = self.frame.position[:2]
        for obj in layout_for(self.robot).objects:
            over = np.linalg.norm(point[:2] - np.asarray(obj.xy)) <= obj.radius
            if over and np.linalg.norm(food_xy - np.asarray(obj.xy)) > obj.radius:
                return obj.name
        return None

    def judge(self, times: np.ndarray, q: np.ndarray, safe: bool = True,
              unsafe_reason: str = "", margin_s: float = 0.5) -> ScoopJudgement:
        outcome = self.outcome(times, q)
        verdict = ScoopJudgement(True, outcome.kept, self.required_grams,
                                 scooped=outcome.scooped)
        if not safe:
            verdict.reasons.append(unsafe_reason or "failed the simulation check")
        if outcome.spill and outcome.kept <= 0.0:
            verdict.reasons.append(f"scooped {outcome.scooped:.2f} g but {outcome.spill}")
        elif outcome.kept < self.required_grams:
            verdict.reasons.append("not enough food on the spoon")
        verdict.success = not verdict.reasons
        if not verdict.success:
            t0, t1 = float(times[0]), float(times[-1])
            verdict.failure_intervals.append((max(t0, self.window[0] - margin_s),
                                              min(t1, self.window[1] + margin_s)))
        return verdict

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "simulated food", "robot": self.robot, "frame": self.frame.to_list(),
                "food": self.food, "required_grams": self.required_grams,
                "demonstration_grams": self.demonstration_grams, "window": list(self.window)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ScoopTeacher:
        return cls(d["robot"], TaskFrame.from_list(d["frame"]), d["food"],
                   float(d["required_grams"]), float(d["demonstration_grams"]),
                   (float(d["window"][0]), float(d["window"][1])))
