"""The caprese plating task of thesis chapter 5, driving any UR5 behind the robot interface.

    look -> find -> locate -> plan -> approach -> turn -> lift -> carry -> release
      -> look (check the plate) -> ... -> done

1. **Look**: the wrist camera's frame from the look pose (FK of the mount).
2. **Find**: the frame segmented with the taught colour samples inside the board's
   region of interest; the largest slice of the class served next (tomato and
   mozzarella alternate).
3. **Locate**: its centre pixel on the board's top raised by the slice's thickness.
4. **Plan**: the "pick up a slice" skill placed on it and turned by the rotation
   search (or as recorded); a slice no rotation reaches is skipped with the reason
   codes, and the next one is tried.
5. **Pick**: the plan's joints through the safety layer, in the three phases of Fig. 5.1.
6. **Place**: carried level to the next place of the pattern, lowered, and the prongs
   tilted towards vertical to let it go.
7. **Look again**: a slice that is not where it was served was dropped on the way;
   it is found and picked again.

The world (the slices, the camera's frames) is :class:`PlatingWorld` with the fork
rule of :mod:`forkful.plating.fork_rule`, following the arm's measured joints:
the loop works the same on the simulation and on a driver.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from forkful.errors import ForkfulError
from forkful.perception.segmentation import ColorSegmenter
from forkful.plating.fork_rule import ForkRule, SliceWorld, prong_angles
from forkful.plating.layout import (
    CLASSES,
    KINDS,
    PlatingLayout,
    alternating,
    spread,
)
from forkful.plating.pickup import PickupPlan, PickupPlanner, SliceSkipped, sample_pickup
from forkful.plating.plating_config import OUTCOMES, PlatingConfig
from forkful.plating.plating_world import PlatingWorld
from forkful.plating.slice_finder import Detection, SliceFinder, teach_from_frame
from forkful.plating.wrist_camera import WristCamera
from forkful.robots.control.pose_tracker import TrackerConfig
from forkful.robots.kinematics.dls import DLSIK
from forkful.robots.robot import Robot
from forkful.robots.safety_layer import SafetyLimits
from forkful.skills.skill_motion import SkillMotion
from forkful.tasks.arm_loop import ArmLoop, LoopStatus

STATES = ("idle", "move_to_look", "look", "locate", "plan", "skip", "approach", "turn",
          "lift", "carry", "release", "check", "done", "stopped", "estopped", "failed")


@dataclass
class PlatingStatus(LoopStatus):
    place: int = 0  # the pattern's place being served (1-based)
    placed: int = 0
    detections: list[dict[str, Any]] = field(default_factory=list)  # of the last frame
    plan: dict[str, Any] = field(default_factory=dict)  # the chosen rotation, its tip path
    served: list[dict[str, Any]] = field(default_factory=list)
    skipped: list[dict[str, Any]] = field(default_factory=list)
    # every pickup tried or refused, in order: placed, missed (the fork came up empty),
    # dropped (lost on the way to the plate) or skipped (no plan), with its reason
    attempts: list[dict[str, Any]] = field(default_factory=list)
    skill: str = ""

    def counts(self) -> dict[str, int]:
        """Attempts by outcome: every one is counted once."""
        out: dict[str, int] = dict.fromkeys(OUTCOMES, 0)
        for a in self.attempts:
            out[a["outcome"]] += 1
        return out


class PlatingLoop(ArmLoop):
    """One plating run on a connected UR5 ``robot``."""

    status: PlatingStatus

    def __init__(self, robot: Robot, config: PlatingConfig | None = None,
                 pickup: SkillMotion | None = None, pickup_label: str = "",
                 segmenter: ColorSegmenter | None = None,
                 layout: PlatingLayout | None = None, rule: ForkRule | None = None,
                 on_event: Callable[[str, dict[str, Any]], None] | None = None,
                 limits: SafetyLimits | None = None,
                 clock: Callable[[], float] | None = None) -> None:
        """``pickup``: the skill (default: the generated sample); ``segmenter``: taught
        colour samples (default: crops of a first frame, as a caretaker cuts them)."""
        if robot.model.name != "ur5":
            raise ForkfulError(f"plating runs on the UR5 with its fork and wrist camera, not "
                               f"{robot.model.name}")
        self.config = c = config or PlatingConfig()
        rate = 1.0 / robot.config.control_period
        super().__init__(robot, TrackerConfig(translation_step=c.speed / rate,
                                              rotation_step=0.8 / rate),
                         on_event, limits=limits, realtime=c.realtime, clock=clock)
        self.layout = layout or PlatingLayout()
        self.places = c.pattern.places(self.layout, c.slices)
        self.camera = WristCamera()
        self.slices = SliceWorld(self.layout, spread(self.layout, c.slices,
                                                     np.random.default_rng(c.seed)), rule)
        self.world = PlatingWorld(self.model, self.layout, self.slices, self.camera)
        self.q_look = self.camera.look_pose(self.model, self.layout)
        skill = pickup or sample_pickup()
        self.planner = PickupPlanner(skill, self.layout, c.rotation, c.rotations)
        self.status = PlatingStatus(skill=pickup_label or skill.name)
        self._segmenter = segmenter
        self.finder: SliceFinder | None = None
        self.image: np.ndarray | None = None  # the last frame (BGR)
        self._ik = DLSIK(self.model, tolerance=1e-7)

    # -- hooks -------------------------------------------------------------------------
    def event_fields(self) -> dict[str, Any]:
        return {"place": self.status.place, "placed": self.status.placed}

    def after_send(self) -> None:
        self.slices.update(self.camera.tip(self.model, self.robot.read_state().q),
                           1.0 / self.rate)

    # -- the run ---------------------------------------------------------------------
    def run(self) -> PlatingStatus:
        """Plate until every place is served, no slice is left, or a stop or failure."""
        try:
            self._finish(self._plate)
        finally:
            self.world.close()
        return self.status

    def _plate(self) -> str:
        c, s = self.config, self.status
        kinds = alternating(c.slices)
        self._enter("move_to_look", "joint move to the camera pose above board and plate")
        self._joint_move(self.q_look, name="look")
        avoid: list[np.ndarray] = []
        misses: dict[tuple[float, float], int] = {}
        k = 0
        for _ in range(6 * c.slices):  # every pass serves, skips, misses or re-picks
            if k >= c.slices:
                break
            s.place = k + 1
            image = self._look(f"for {kinds[k]}, place {k + 1} of {c.slices}")
            target = self._target(image, kinds[k], avoid)
            if target is None:
                return self._summary("no slice left on the board")
            self._enter("locate", f"{target.kind} at ({target.xy[0]:.3f}, {target.xy[1]:.3f}) "
                                  f"m, {target.area} px")
            self._enter("plan", "rotation search" if c.rotation else "as recorded")
            try:
                plan = self.planner.plan(target.xy)
            except SliceSkipped as exc:
                self._skip(target, str(exc), exc.reasons)
                self._attempt(target, "skipped", str(exc))
                avoid.append(target.xy)
                continue
            s.plan = {"kind": target.kind, "angle": round(plan.angle, 4),
                      "cost": round(plan.cost, 4),
                      "xy": target.xy.round(4).tolist(), "tip_path": self._tip_path(plan)}
            self._pick(plan)
            held = self.slices.held
            if held is None:  # counted per place on the board, to the centimetre
                key = (round(float(target.xy[0]), 2), round(float(target.xy[1]), 2))
                misses[key] = misses.get(key, 0) + 1
                self._note(f"missed: nothing on the fork after the lift ({misses[key]} of "
                           f"{c.max_misses})")
                self._attempt(target, "missed", "nothing on the fork after the lift")
                if misses[key] >= c.max_misses:
                    self._skip(target, "missed: the fork came up empty", {"missed": 1})
                    avoid.append(target.xy)
                continue
            self._place(self.places[k])
            image = self._look("check the plate")
            assert self.finder is not None
            z = self.layout.plate_height + held.thickness
            if self.finder.seen_at(image, self.q_look, held.kind, self.places[k], z):
                s.placed += 1
                error = float(np.linalg.norm(held.xy - self.places[k])) if (
                    held.state == "free" and held.where == "plate") else None
                s.served.append({"place": k + 1, "kind": held.kind,
                                 "target": self.places[k].round(4).tolist(),
                                 "landed": held.xy.round(4).tolist(),
                                 "error_mm": None if error is None else round(error * 1000, 2),
                                 "angle": round(plan.angle, 4)})
                self._enter("check", f"{held.kind} on the plate at place {k + 1}")
                self._attempt(target, "placed", f"on the plate at place {k + 1}")
                k += 1
            else:
                self._attempt(target, "dropped", held.history[-1] if held.history
                              else "not seen on the plate")
                self._enter("check", f"no {held.kind} at place {k + 1}: dropped on the way "
                                     f"({held.history[-1] if held.history else 'unseen'}); "
                                     "looking for it again")
        return self._summary("every place served" if k >= c.slices else "gave up")

    def _summary(self, why: str) -> str:
        n = self.status.counts()
        return (f"{why}: {n['placed']} of {self.config.slices} placed; "
                f"{n['missed']} missed, {n['dropped']} dropped, {n['skipped']} skipped")

    def _attempt(self, target: Detection, outcome: str, reason: str) -> None:
        self.status.attempts.append({"place": self.status.place, "kind": target.kind,
                                     "xy": target.xy.round(4).tolist(), "outcome": outcome,
                                     "reason": reason})

    # -- steps -------------------------------------------------------------------------
    def _look(self, why: str) -> np.ndarray:
        if np.abs(self.q - self.q_look).max() > 1e-4:
            self._joint_move(self.q_look, name="look")
        self._enter("look", why)
        self._hold(0.2, "look")  # let the arm settle for the frame
        image = self.world.render(self.robot.read_state().q)
        if self.finder is None:
            self.finder = SliceFinder(self._segmenter or self._teach(image), self.model,
                                      self.layout, self.camera)
        self.image = image
        self.status.detections = [d.to_dict() for d in
                                  self.finder.on_board(image, self.q_look)]
        self.on_event("frame", {"detections": self.status.detections})
        return image

    def _teach(self, image: np.ndarray) -> ColorSegmenter:
        """Samples cut from the first frame: one slice of each class, board, plate, table."""
        shown = [(s.kind, s.xy, s.top) for s in self.slices.slices]
        missing = [k for k in CLASSES if k not in {kind for kind, _, _ in shown}]
        if missing:
            raise ForkfulError(f"no {' or '.join(missing)} on the board to teach its colour; "
                               "give colour samples")
        return teach_from_frame(image, self.model, self.layout, self.q_look, shown, self.camera)

    def _target(self, image: np.ndarray, kind: str, avoid: list[np.ndarray]
                ) -> Detection | None:
        assert self.finder is not None
        target = self.finder.target(image, self.q_look, kind, avoid)
        if target is None:
            other = next(c for c in CLASSES if c != kind)
            target = self.finder.target(image, self.q_look, other, avoid)
            if target is not None:
                self._note(f"no {kind} left on the board; serving {other} instead")
        return target

    def _skip(self, target: Detection, why: str, reasons: dict[str, int]) -> None:
        self.status.skipped.append({"kind": target.kind, "xy": target.xy.round(4).tolist(),
                                    "reasons": reasons, "note": why})
        self._enter("skip", why)

    def _tip_path(self, plan: PickupPlan) -> list[list[float]]:
        step = max(1, len(plan.q) // 40)
        return [self.camera.tip(self.model, q)[:3, 3].round(4).tolist()
                for q in plan.q[::step]]

    def _tool_target(self, T_tip: np.ndarray) -> np.ndarray:
        """The flange pose putting the fork tip at ``T_tip``."""
        return T_tip @ np.linalg.inv(self.camera.T_tool0_tip)

    def _pick(self, plan: PickupPlan) -> None:
        """Above the start, down to it, then the skill's joints in its three phases."""
        stretch = self._slowdown(plan.times, plan.q)
        times = plan.times * stretch
        T0 = self.model.fk(plan.q[0])
        above = T0.copy()
        above[2, 3] += 0.06
        result = self._ik.solve(above, plan.q[0])
        self._enter("approach", f"prongs vertical, the pickup turned "
                                f"{np.degrees(plan.angle):.0f}° (cost {plan.cost:.2f} rad)")
        self._joint_move(result.q if result.converged else plan.q[0], name="approach")
        self._track(lambda: T0, 0.06 / self.config.speed * 3 + 2.0, "approach")
        self._joint_move(plan.q[0], name="approach")
        phase = {"now": "approach"}

        def each(t: float) -> None:
            if phase["now"] == "approach" and t >= plan.turn_at * stretch:
                phase["now"] = "turn"
                self._enter("turn", "tilting the prongs towards horizontal")
            if phase["now"] == "turn" and t >= plan.lift_at * stretch:
                phase["now"] = "lift"
                self._enter("lift", "prongs near horizontal")

        self._replay(times, plan.q, "pickup", each)

    def _place(self, place: np.ndarray) -> None:
        """Carry level to ``place`` [m] on the plate, lower, tilt the prongs to let go."""
        c = self.config
        T = self.camera.tip(self.model, self.q)
        x = T[:3, 0]
        kind = KINDS[self.status.plan["kind"]]
        # Where the tip goes so that the slice lands on the place: it sits on the prongs
        # the rule's seat behind the tip, as the prongs pass the hold angle tilting.
        rule = self.slices.rule
        heading = x[:2] / max(float(np.linalg.norm(x[:2])), 1e-9)
        tip_xy = place + rule.seat * kind.radius * np.cos(rule.hold_angle) * heading
        high = T.copy()
        high[2, 3] = self.layout.board_top + c.carry_height
        self._enter("carry", f"{kind.name} to place {self.status.place}")
        self._track_tip(high)
        over = high.copy()
        over[:2, 3] = tip_xy
        self._track_tip(over)
        low = over.copy()
        low[2, 3] = self.layout.plate_height + c.release_height
        self._track_tip(low)
        below, _ = prong_angles(low)
        axis = np.cross([0.0, 0.0, 1.0], x)
        axis = axis / max(float(np.linalg.norm(axis)), 1e-9)
        self._enter("release", "prongs towards vertical: the slice slides off")
        tilted = low
        # In 5° steps about the tip: the tracker moves the flange straight between
        # targets, which would swing the tip off its place on one long turn.
        for angle in np.linspace(0.0, c.release_angle - below,
                                 max(2, int(np.degrees(c.release_angle - below) / 5)))[1:]:
            tilted = low.copy()
            tilted[:3, :3] = Rotation.from_rotvec(axis * angle).as_matrix() @ low[:3, :3]
            self._track_tip(tilted)
        up = tilted.copy()
        up[2, 3] += 0.08
        self._track_tip(up)

    def _track_tip(self, T_tip: np.ndarray) -> None:
        here = self.camera.tip(self.model, self.q)
        length = float(np.linalg.norm(T_tip[:3, 3] - here[:3, 3]))
        turn = float(Rotation.from_matrix(T_tip[:3, :3] @ here[:3, :3].T).magnitude())
        plan = 2.0 * (length / self.config.speed + turn / 0.4) + 2.0
        target = self._tool_target(T_tip)
        self._track(lambda: target, plan, self.status.state)


__all__ = ["STATES", "PlatingLoop", "PlatingStatus"]
