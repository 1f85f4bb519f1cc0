"""One feeding run at a time, on a simulated arm, for the REST API and the studio.

``start`` connects a simulated robot (the ``sim`` kind of :mod:`forkful.robots.robot`) and runs
a :class:`FeedingLoop` in a thread. A second start while one runs is a conflict.
``stop`` and ``estop`` always win. Every transition and a 10 Hz tick go to the event
broker on the ``feeding`` channel, which ``GET /api/feeding/events`` streams.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from forkful.errors import ConflictError, NotFoundError
from forkful.feeding.feeding_loop import FeedingConfig, FeedingLoop, check_mouth
from forkful.robots.models.registry import load_robot
from forkful.robots.simulation.sim_config import SimRobotConfig
from forkful.server.events.broker import EventBroker
from forkful.server.services.run_board import RunBoard
from forkful.server.services.skill_service import SkillService
from forkful.server.services.task_service import TaskService
from forkful.skills.roles import SCOOP
from forkful.skills.skill_motion import SkillMotion

CHANNEL = "feeding"
CONTROL_RATE_HZ = 120.0  # [Hz] tracker cycles (two 240 Hz physics steps each)


class FeedingService(TaskService[FeedingLoop]):
    channel = CHANNEL
    stop_route = "/api/feeding/stop"

    def __init__(self, broker: EventBroker | None = None,
                 skills: SkillService | None = None, board: RunBoard | None = None) -> None:
        """``skills``: where the robot's "scoop" skill is looked up (None: the built-in
        sample stroke, for tests of the loop alone)."""
        super().__init__(broker, board)
        self.skills = skills

    def scoop(self, robot: str, version: int | None = None
              ) -> tuple[SkillMotion | None, str]:
        """The skill in ``robot``'s "scoop" role at ``version`` (default: its current
        one) and a label naming it for the log; (None, "") without a skill store."""
        if self.skills is None:
            if version is not None:
                raise ConflictError("this feeding service has no skills to choose from")
            return None, ""
        skill = self.skills.for_role(robot, SCOOP)
        if skill is None:
            raise NotFoundError(f"{robot} has no skill in its {SCOOP!r} role; make one from a "
                                "demonstration (POST /api/skills) and put it in the role "
                                f"(PUT /api/robots/{robot}/roles/{SCOOP})")
        motion, number = self.skills.motion(skill.id, version)
        return motion, f"{skill.name} v{number} (skill {skill.id}, role {SCOOP})"

    def start(self, robot: str, config: FeedingConfig,
              scoop_version: int | None = None) -> dict[str, Any]:
        """Start feeding on a simulated ``robot`` with its scoop skill (at
        ``scoop_version``, default the current one); ConflictError if a run is going."""
        mark = self._stop_mark()
        scoop, label = self.scoop(robot, scoop_version)
        if config.mouth is not None:  # refused before anything is made
            check_mouth(load_robot(robot), config.mouth)
        with self._guard:
            self._check_idle()
            sim = self._simulation(SimRobotConfig(
                model=robot, control_period=1 / CONTROL_RATE_HZ, velocity_scale=1.0))
            self._launch(FeedingLoop(sim, config, on_event=self._publish, scoop=scoop,
                                     scoop_label=label), mark)
            return self.status()

    def set_mouth(self, position: list[float]) -> dict[str, Any]:
        """Where the mouth is now [m, base frame], for the run here or, with a board, in
        the process that runs it."""
        if (owner := self.elsewhere()) is not None:
            return self.board.call(self.channel, "mouth", {"position": list(position)}, owner)
        if self.loop is None:
            raise ConflictError("no feeding run: start one first (POST /api/feeding/start)")
        self.loop.set_mouth(position)  # type: ignore[arg-type]
        return self.status()

    def _answer(self, call: str, args: dict[str, Any]) -> Any:
        if call == "mouth" and self.running:
            return self.set_mouth(args["position"])
        return super()._answer(call, args)

    def local_status(self) -> dict[str, Any]:
        """The run's state, bite, grams, target and mouth, and its transition log."""
        loop = self.loop
        if loop is None:
            return {"running": False, "robot": None, "state": "idle", "bite": 0, "bites": 0,
                    "scoops": 0, "grams_fed": 0.0, "grams_on_spoon": 0.0, "target": [],
                    "mouth": [], "q": [], "skill": "", "scoop_log": [], "log": []}
        s = loop.status
        return {"running": self.running, "robot": loop.model.name, "state": s.state,
                "bite": s.bite, "bites": loop.config.bites, "scoops": s.scoops,
                "grams_fed": round(s.grams_fed, 3), "grams_on_spoon": round(s.grams_on_spoon, 3),
                "target": s.target, "mouth": s.mouth, "q": loop.q.tolist(),
                "skill": s.skill, "scoop_log": list(s.scoop_log),
                "log": [asdict(e) for e in s.log]}
