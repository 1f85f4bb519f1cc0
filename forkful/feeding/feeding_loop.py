"""The feeding state machine of thesis §3.1 and appendix A.6, driving any robot.

    move to plate -> scoop -> check spoon -> (re-scoop) -> move to mouth
      -> wait for the bite -> return -> (next bite) ... -> done

The shared plumbing (safety layer, motions, cycles, stop and e-stop, the log) is
:class:`forkful.tasks.arm_loop.ArmLoop`'s; the tool is slowed near the mouth.
The scoop replays a recorded spoon
trajectory (:class:`forkful.robots.control.trajectory_player.TrajectoryPlayer`) at the
chosen place on the plate. The simulated plate then loses what the spoon's real tip
path swept. The spoon camera and the spoon check decide "enough?" and, at the
mouth, "eaten?". Moving to the mouth tracks wherever the mouth is located at each
cycle (``set_mouth``).

Every transition is logged, with the simulated time and the reason.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from forkful.errors import ForkfulError
from forkful.feeding.ablation import RECTANGLE
from forkful.feeding.spoon_camera import SpoonCamera, tuned_checker
from forkful.robots.control.pose_tracker import TrackerConfig
from forkful.robots.control.trajectory_player import TrajectoryPlayer
from forkful.robots.models.registry import skill_robot
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.robot import Robot
from forkful.robots.safety_layer import SafetyLimits
from forkful.robots.simulation.food import Plate, Spoon, food
from forkful.skills.samples import sample_scoop
from forkful.skills.skill_motion import SkillMotion, SkillReachError
from forkful.tasks.arm_loop import ArmLoop, LoopStatus

STATES = ("idle", "move_to_ready", "move_to_plate", "scoop", "check_spoon", "move_to_mouth",
          "wait_for_bite", "return", "done", "stopped", "estopped", "failed")


#: Where the user's mouth is by default [m, base frame], per robot (reachable, away from
#: the plate).
MOUTH_SPEED = 0.5  # [m/s] fastest a located mouth may move between updates
MOUTH_JITTER = 0.05  # [m] allowed on top of that (the locator's noise)
MOUTH_REACH_MARGIN = 0.15  # [m] beyond the arm's reach: the spoon stops short of the face
MOUTHS = {"ur5": (0.30, -0.45, 0.40), "kinova_mico": (0.35, -0.25, 0.30),
          "niryo_one": (0.20, -0.18, 0.30), "niryo_one_v2": (0.20, -0.18, 0.30),
          "pepper_left_arm": (0.22, 0.30, 0.25)}


#: Joint poses [rad] to start feeding from, for arms whose home is a singular "candle"
#: (the tracker cannot leave a singularity). Well-conditioned, tool over the table.
READY_POSES = {"kinova_mico": (-0.207, 2.621, 4.382, 2.645, 1.651, -2.275),
               # the spoon level, its bowl up, 40 cm out and 25 cm over the table
               "ur5": (0.204, -1.692, 2.13, -0.438, 2.56, 0.0),
               "niryo_one": (-0.691, -0.347, -0.766, -0.745, 1.223, 0.304),
               "niryo_one_v2": (-0.691, -0.347, -0.766, -0.745, 1.223, 0.304)}


@dataclass
class FeedingConfig:
    food: str = "rice"
    bites: int = 3
    location: Literal["fixed", "random"] = "random"
    seed: int = 0
    feedback: bool = True  # re-scoop when the spoon check says "not enough"
    required_grams: float = 3.5  # [g]
    max_rescoops: int = 2
    speed: float = 0.08  # [m/s] tool speed between plate and mouth
    cylindrical: bool = True  # plan moves in (r, θ, z) about the base (appendix A.6)
    slowdown: float = 5.0  # the scoop recording replays this many times slower
    bite_delay: float = 1.5  # [s] the (simulated) user takes the bite after this long
    bite_timeout: float = 10.0  # [s] give up waiting for the bite
    mouth: tuple[float, float, float] | None = None  # [m] base frame; None: the robot's
    realtime: bool = False  # pace cycles to the wall clock (for watching)


@dataclass
class FeedingStatus(LoopStatus):
    bite: int = 0
    scoops: int = 0
    grams_fed: float = 0.0  # [g] eaten by the user so far
    grams_on_spoon: float = 0.0  # [g]
    mouth: list[float] = field(default_factory=list)  # [m]
    skill: str = ""  # the scoop skill and version every bite uses
    # per scoop: its bite, the skill version, the place on the plate [m], the grams
    scoop_log: list[dict[str, Any]] = field(default_factory=list)


def check_mouth(model: RobotModel, position: Any) -> np.ndarray:
    """``position`` [m, base frame] as a mouth ``model`` may feed: 3 finite numbers within
    the arm's reach plus ``MOUTH_REACH_MARGIN`` (the spoon stops short of the face);
    ForkfulError otherwise. At the start of a run and at every update alike."""
    p = np.asarray(position, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ForkfulError(f"a mouth position is 3 finite numbers [m], got {position!r}")
    reach = model.reach + MOUTH_REACH_MARGIN
    distance = float(np.linalg.norm(p))
    if distance > reach:
        raise ForkfulError(f"the mouth at {distance:.2f} m from the base is beyond "
                           f"{model.name}'s reach ({reach:.2f} m)")
    return p


class FeedingLoop(ArmLoop):
    """One feeding run of ``config.bites`` bites on a connected ``robot``."""

    def __init__(self, robot: Robot, config: FeedingConfig | None = None,
                 on_event: Callable[[str, dict[str, Any]], None] | None = None,
                 step_physics: Callable[[], None] | None = None,
                 limits: SafetyLimits | None = None, scoop: SkillMotion | None = None,
                 scoop_label: str = "") -> None:
        """``scoop``: the robot's scoop skill at the version to use (default: the built-in
        sample stroke), its task frame the plate; ``scoop_label`` names it in the log."""
        self.config = c = config or FeedingConfig()
        rate = 1.0 / robot.config.control_period  # [Hz]
        # An arm of fewer than 6 joints (Pepper's 5) cannot hold the spoon's orientation
        # everywhere it can reach: it tracks the position alone.
        position_only = robot.model.dof < 6
        super().__init__(robot, TrackerConfig(
            translation_step=c.speed / rate, rotation_step=0.6 / rate,
            cylindrical=c.cylindrical, rotation_weight=0.0 if position_only else 1.0,
            rotation_tolerance=np.pi if position_only else 0.01), on_event, step_physics,
            limits, c.realtime, model=skill_robot(robot.model.name))  # the spoon's tip
        self.scoop = scoop or sample_scoop(self.model.name)
        self.frame = self.scoop.frame  # the plate: where the skill's food is
        self.plate_origin = self.frame.position.copy()
        self.plate = Plate(food(c.food), rng=np.random.default_rng(c.seed))
        self.spoon = Spoon()
        self.camera = SpoonCamera(c.food, np.random.default_rng(c.seed + 1))
        self.checker = tuned_checker(c.food, c.required_grams, seed=c.seed)
        self._locations = np.random.default_rng(c.seed + 2)
        self.recording = self.scoop.recording()
        self._joint_scoops: dict[tuple[float, float], np.ndarray] = {}
        self.mouth = check_mouth(self.model, c.mouth if c.mouth is not None else MOUTHS.get(
            self.model.name, (0.30, -0.45, 0.40)))
        self.status = FeedingStatus(mouth=self.mouth.tolist(),
                                    skill=scoop_label or self.scoop.name)
        self.layer.mouth = self.mouth
        self.ready = np.array(READY_POSES.get(self.model.name, self.q), dtype=float)
        self.carry = self.model.fk(self.ready)[:3, :3]  # the spoon's orientation carrying
        self._mouth_clock = 0.0  # [s] control time of the last mouth update

    # -- control from outside ----------------------------------------------------------
    def set_mouth(self, position: np.ndarray) -> None:
        """Where the mouth is now [m, base frame]; tracked from the next cycle on.

        The slow zone around the face follows it, so a wrong value is a hazard: the
        mouth must lie within the arm's reach (plus ``MOUTH_REACH_MARGIN``), and it may
        move at most ``MOUTH_SPEED`` × the control time since the last update, plus
        ``MOUTH_JITTER`` (a located head, not a teleport)."""
        p = check_mouth(self.model, position)
        with self._lock:
            moved = float(np.linalg.norm(p - self.mouth))
            allowed = MOUTH_SPEED * (self.clock - self._mouth_clock) + MOUTH_JITTER
            if moved > allowed:
                raise ForkfulError(
                    f"the mouth cannot jump {moved:.2f} m in "
                    f"{self.clock - self._mouth_clock:.2f} s (at most {allowed:.2f} m: "
                    f"{MOUTH_SPEED} m/s plus {MOUTH_JITTER} m); send positions as it moves")
            self._mouth_clock = self.clock
        self.mouth = p
        self.layer.mouth = p
        self.status.mouth = p.tolist()

    # -- the run ---------------------------------------------------------------------
    def event_fields(self) -> dict[str, Any]:
        return {"bite": self.status.bite, "grams_fed": self.status.grams_fed}

    def tick_fields(self) -> dict[str, Any]:
        return {"grams_on_spoon": self.status.grams_on_spoon}

    def _pose(self, position: np.ndarray) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.carry, position
        return T

    def _move_to(self, position_fn: Callable[[], np.ndarray], limit_s: float = 60.0) -> None:
        here, there = self.model.fk(self.q)[:3, 3], position_fn()
        r = max(np.hypot(*here[:2]), np.hypot(*there[:2]))
        turn = abs(np.angle(np.exp(1j * (np.arctan2(there[1], there[0])
                                          - np.arctan2(here[1], here[0])))))
        length = abs(np.hypot(*there[:2]) - np.hypot(*here[:2])) + r * turn + abs(
            there[2] - here[2])  # [m] the cylindrical path, at most
        self._track(lambda: self._pose(position_fn()),
                    2.0 * length / self.config.speed + 2.0, "move", limit_s)

    def _scoop(self) -> None:
        c = self.config
        centre = (self._locations.uniform(-0.5, 0.5, 2) * RECTANGLE
                  if c.location == "random" else np.zeros(2))
        if self.scoop.joints is None:
            tip = self._follow_poses(np.r_[centre, 0.0])
        else:
            tip = self._replay_joints(centre)
        self.status.scoops += 1
        got = self.plate.scoop(self.frame.points_in(np.array(tip)), self.spoon,
                               self.status.grams_on_spoon)
        self.status.grams_on_spoon += got
        self.status.scoop_log.append({"bite": self.status.bite, "skill": self.status.skill,
                                  "place": [round(float(v), 4) for v in centre],
                                  "grams": round(got, 3)})

    def _follow_poses(self, offset: np.ndarray) -> list[np.ndarray]:
        """A pose skill: its tool poses through the tracker, slowed ``config.slowdown``
        times; returns the measured tip path [m, base frame]."""
        start = self.plate_origin + offset + self.recording.positions[0]
        self._move_to(lambda: start)
        player = TrajectoryPlayer(self.recording, self._pose(start - offset), offset=offset,
                                  slowdown=self.config.slowdown)
        tip = []
        with self._motion(1.2 * player.duration + 2.0, "scoop"):
            for k in range(int(player.duration * self.rate) + 1):
                self._cycle(player.target(k / self.rate))
                measured = self.robot.read_state().q  # where the spoon really is
                tip.append(self.model.fk(measured)[:3, 3])
        return tip

    def _joints_for(self, centre: np.ndarray) -> np.ndarray:
        """A joint skill's joints at ``centre`` [m] on the plate: as taught at the taught
        place, through IK elsewhere; the taught place where IK cannot follow."""
        key = (round(float(centre[0]), 4), round(float(centre[1]), 4))
        if key not in self._joint_scoops:
            shifted = self.frame if not any(key) else self.frame.shifted(np.r_[centre, 0.0])
            try:
                self._joint_scoops[key] = self.scoop.joints_at(shifted)
            except SkillReachError as exc:
                self._note(f"at the taught place instead: {exc}")
                self._joint_scoops[key] = self.scoop.joints_at()
        return self._joint_scoops[key]

    def _replay_joints(self, centre: np.ndarray) -> list[np.ndarray]:
        """A joint skill: to its first pose, then its joints at the control rate, slowed
        only as far as the safety layer's caps need; returns the measured tip path."""
        q = self._joints_for(centre)
        times = self.scoop.times * self._slowdown(self.scoop.times, q)
        self._joint_move(q[0], name="scoop_start")
        tip: list[np.ndarray] = []
        self._replay(times, q, "scoop", lambda _t: tip.append(
            self.model.fk(self.robot.read_state().q)[:3, 3]))
        return tip

    def run(self) -> FeedingStatus:
        """Feed until done, stopped or failed; returns the final status."""
        self._finish(self._feed)
        return self.status

    def _feed(self) -> str:
        c, s = self.config, self.status
        above_plate = self.plate_origin + np.array([0.0, 0.0, 0.12])
        if np.abs(self.ready - self.q).max() > 0.01:
            self._enter("move_to_ready", "joint move out of the home pose")
            self._joint_move(self.ready)
        for bite in range(c.bites):
            s.bite = bite + 1
            self._enter("move_to_plate")
            self._move_to(lambda: above_plate)
            self._enter("scoop", f"at {c.location} location, with {s.skill}")
            self._scoop()
            for attempt in range(c.max_rescoops + 1):
                self._enter("check_spoon")
                self._hold(0.3)
                enough = self.checker.has_enough(self.camera.image(s.grams_on_spoon))
                if enough or not c.feedback or attempt == c.max_rescoops:
                    break
                self._enter("scoop", "re-scoop: not enough food on the spoon")
                self._scoop()
            self._enter("move_to_mouth", f"{s.grams_on_spoon:.1f} g on the spoon")
            self._move_to(lambda: self.mouth)
            self._enter("wait_for_bite")
            self._wait_for_bite()
            self._enter("return")
            self._move_to(lambda: above_plate)
        return f"{s.grams_fed:.1f} g in {c.bites} bites"

    def _wait_for_bite(self) -> None:
        """The simulated user eats after ``bite_delay``; the spoon camera notices."""
        c, s = self.config, self.status
        hold = self.model.fk(self.q)
        waited = 0.0
        with self._motion(c.bite_timeout + 1.0, "wait_for_bite"):
            while waited < c.bite_timeout:
                for _ in range(int(0.2 * self.rate)):
                    self._cycle(hold)
                waited += 0.2
                if waited >= c.bite_delay and s.grams_on_spoon > 0:
                    s.grams_fed += s.grams_on_spoon
                    s.grams_on_spoon = 0.0
                if not self.checker.has_food(self.camera.image(s.grams_on_spoon)):
                    return
        self._note(f"no bite within {c.bite_timeout:g} s")
