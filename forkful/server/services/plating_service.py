"""One plating run at a time, on a simulated UR5, for the REST API and the studio.

``start`` connects a simulated UR5 (the ``sim`` kind of :mod:`forkful.robots.robot`) and
runs a :class:`PlatingLoop` in a thread with the Niryo One's "pickup" skill at its
current version (the built-in sample where nobody has taught one). Every transition, a
10 Hz tick and each camera frame's detections go to the broker on the ``plating``
channel, which ``GET /api/plating/events`` streams.
"""

from __future__ import annotations

import base64
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from forkful.plating.plating_config import OUTCOMES, PlatingConfig
from forkful.robots.simulation.sim_config import SimRobotConfig
from forkful.server.events.broker import EventBroker
from forkful.server.services.run_board import RunBoard
from forkful.server.services.skill_service import SkillService
from forkful.server.services.task_service import TaskService
from forkful.skills.roles import PICKUP, PICKUP_ROBOT
from forkful.skills.samples import sample_pickup
from forkful.skills.skill_motion import SkillMotion

if TYPE_CHECKING:
    from forkful.plating.plating_loop import PlatingLoop  # noqa: F401 (the base class names it)

CHANNEL = "plating"
CONTROL_RATE_HZ = 125.0  # [Hz] the UR5's servo rate
FRAME_REUSE_S = 1.0  # [s] a frame fetched from another process's run serves this long


class PlatingService(TaskService["PlatingLoop"]):
    channel = CHANNEL
    stop_route = "/api/plating/stop"

    def __init__(self, broker: EventBroker | None = None,
                 skills: SkillService | None = None, board: RunBoard | None = None) -> None:
        super().__init__(broker, board)
        self.skills = skills

    def pickup(self) -> tuple[SkillMotion, str]:
        """The skill in the Niryo One's "pickup" role at its current version, or the
        built-in sample when the role has none."""
        skill = (self.skills.for_role(PICKUP_ROBOT, PICKUP) if self.skills is not None
                 else None)
        if skill is None:
            return sample_pickup(), f"{PICKUP} (built-in sample)"
        motion, number = self.skills.motion(skill.id)  # type: ignore[union-attr]
        return motion, (f"{skill.name} v{number} (skill {skill.id}, {PICKUP_ROBOT}'s "
                        f"{PICKUP} role)")

    def start(self, config: PlatingConfig) -> dict[str, Any]:
        """Start plating; ConflictError while a run (of this service) is going."""
        # the run's world is PyBullet's: it loads with the first run, not with the API
        from forkful.plating.layout import PlatingLayout
        from forkful.plating.pickup import PickupPlanner
        from forkful.plating.plating_loop import PlatingLoop

        mark = self._stop_mark()
        pickup, label = self.pickup()
        with self._guard:
            self._check_idle()
        # the pickup must plan somewhere on the board: refused now, not skipped slice by slice
        PickupPlanner(pickup, PlatingLayout(), config.rotation, config.rotations).preflight()
        with self._guard:
            self._check_idle()
            sim = self._simulation(SimRobotConfig(
                model="ur5", control_period=1 / CONTROL_RATE_HZ, with_scene=False))
            self._launch(PlatingLoop(sim, config, pickup=pickup, pickup_label=label,
                                     on_event=self._publish), mark)
            return self.status()

    def annotated_frame(self) -> np.ndarray | None:
        """The last wrist-camera frame (BGR), each slice found on the board circled and
        named; None before the first."""
        loop = self.loop
        image = loop.image if loop is not None else None
        if loop is None or image is None:
            return None
        out = image.copy()
        for d in loop.status.detections:
            u, v = (round(x) for x in d["pixel"])
            colour = (40, 40, 230) if d["class"] == "tomato" else (240, 240, 240)
            cv2.circle(out, (u, v), 14, colour, 2)
            cv2.putText(out, d["class"][:4], (u - 14, v - 17), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                        colour, 1, cv2.LINE_AA)
        return out

    def frame_png(self) -> bytes | None:
        """:meth:`annotated_frame` as PNG; None before the first frame. With a board, the
        frame of the run going on in another process, from there."""
        if (owner := self.elsewhere()) is not None:  # an open read: one fetch serves a while
            png = self.board.call_shared(self.channel, "frame", FRAME_REUSE_S, owner)["png"]
            return base64.b64decode(png) if png else None
        image = self.annotated_frame()
        if image is None:
            return None
        ok, png = cv2.imencode(".png", image)
        return png.tobytes() if ok else None

    def _answer(self, call: str, args: dict[str, Any]) -> Any:
        if call == "frame" and self.running:
            png = self.frame_png()
            return {"png": base64.b64encode(png).decode() if png else ""}
        return super()._answer(call, args)

    def local_status(self) -> dict[str, Any]:
        loop = self.loop
        if loop is None:
            return {"running": False, "state": "idle", "place": 0, "slices": 0, "placed": 0,
                    "rotation": True, "skill": "", "detections": [], "plan": {},
                    "served": [], "skipped": [], "attempts": [],
                    "outcomes": dict.fromkeys(OUTCOMES, 0), "target": [], "q": [], "log": []}
        s = loop.status
        return {"running": self.running, "state": s.state, "place": s.place,
                "slices": loop.config.slices, "placed": s.placed,
                "rotation": loop.config.rotation, "skill": s.skill,
                "detections": list(s.detections), "plan": dict(s.plan),
                "served": list(s.served), "skipped": list(s.skipped),
                "attempts": list(s.attempts), "outcomes": s.counts(), "target": s.target,
                "q": loop.q.tolist(), "log": [asdict(e) for e in s.log]}
