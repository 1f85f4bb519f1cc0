"""The automatic teacher in simulation: simulated food judges each scoop.

In thesis §4.3.3 the teacher weighed the rice each proposal served and called it a
failure below half of what the demonstration served. :class:`ScoopTeacher` does the
same with the simulated food of :mod:`forkful.robots.simulation.food`: a fresh plate
of food lies level at the skill's task frame, the spoon tip follows the trajectory
(forward kinematics, densified to ``SPACING``), and the grams it holds decide.
A trajectory that failed the simulation check (a collision, a limit) fails too.

A failure says when it went wrong: the time the demonstration spent in the food,
which is where a proposal must stay close to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from forkful.errors import TrajectoryError
from forkful.robots.models.registry import load_robot
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.simulation.food import FOODS, Plate, Spoon, food
from forkful.teaching.task_frame import TaskFrame

SPACING = 0.001  # [m] largest tip step between the points the food sees
REQUIRED_SHARE = 0.5  # of the demonstration's grams (the thesis's 50 %)
MIN_DEMO_GRAMS = 0.5  # [g] a demonstration scooping less missed the food
PLATE_SEED = 0  # every trajectory is judged on the same plate


def tip_path(model: RobotModel, times: np.ndarray, q: np.ndarray,
             spacing: float = SPACING) -> tuple[np.ndarray, np.ndarray]:
    """Times (m,) [s] and tool positions (m, 3) [m, base frame] along ``q`` (n, dof),
    with joint-space points put in wherever the tool would step more than ``spacing``."""
    tips = np.array([model.fk(row)[:3, 3] for row in q])
    steps = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    out_t, out_p = [times[:1]], [tips[:1]]
    for k, step in enumerate(steps):
        parts = max(1, int(np.ceil(step / spacing)))
        if parts == 1:
            out_t.append(times[k + 1: k + 2])
            out_p.append(tips[k + 1: k + 2])
            continue
        s = np.linspace(0.0, 1.0, parts + 1)[1:]
        qs = q[k] + s[:, None] * (q[k + 1] - q[k])
        out_t.append(times[k] + s * (times[k + 1] - times[k]))
        out_p.append(np.array([model.fk(row)[:3, 3] for row in qs]))
    return np.concatenate(out_t), np.concatenate(out_p)


@dataclass
class ScoopJudgement:
    """The teacher's answer, the grams [g] it saw, and where it failed [s]."""

    success: bool
    grams: float
    required: float
    reasons: list[str] = field(default_factory=list)
    failure_intervals: list[tuple[float, float]] = field(default_factory=list)

    @property
    def note(self) -> str:
        said = f"scooped {self.grams:.2f} g (needs {self.required:.2f} g)"
        return "; ".join([said, *self.reasons]) if self.reasons else said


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
        """Asks for ``share`` of what the demonstration ``demo`` (n, dof) [rad] scoops."""
        probe = cls(robot, frame, food_name)
        grams, window = probe.scoop(times, demo)
        if grams < MIN_DEMO_GRAMS:
            raise TrajectoryError(
                f"the demonstration scoops only {grams:.2f} g of {food_name} from food "
                f"laid at the task frame {np.round(frame.position, 3).tolist()} m; put the "
                f"frame where the food was (at least {MIN_DEMO_GRAMS} g is needed)")
        return cls(robot, frame, food_name, share * grams, grams, window)

    def scoop(self, times: np.ndarray, q: np.ndarray) -> tuple[float, tuple[float, float]]:
        """Grams [g] scooped from a fresh plate, and the time span [s] the tip was in food."""
        model = load_robot(self.robot)
        t, tips = tip_path(model, np.asarray(times, float), np.asarray(q, float))
        local = self.frame.points_in(tips)
        plate = Plate(food(self.food), rng=np.random.default_rng(PLATE_SEED))
        grams = plate.scoop(local, Spoon())
        top = float(plate.h.max()) + 0.0
        inside = (np.abs(local[:, 0]) <= plate.x[-1]) & (np.abs(local[:, 1]) <= plate.y[-1])
        wet = np.flatnonzero(inside & (local[:, 2] < top))
        window = (float(t[wet[0]]), float(t[wet[-1]])) if wet.size else (0.0, 0.0)
        return grams, window

    def judge(self, times: np.ndarray, q: np.ndarray, safe: bool = True,
              unsafe_reason: str = "", margin_s: float = 0.5) -> ScoopJudgement:
        grams, _ = self.scoop(times, q)
        verdict = ScoopJudgement(True, grams, self.required_grams)
        if not safe:
            verdict.reasons.append(unsafe_reason or "failed the simulation check")
        if grams < self.required_grams:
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
