"""The studio's skills panel: replay any version of a skill beside the one in use.

Pick a skill of the robot shown and one of its versions. "Compare" replays that
version in PyBullet, drawn as the robot, with the version in use replayed alongside
as a translucent green arm, both on the same clock. Their tool paths are drawn too
(the chosen version blue, the one in use green), and the task frame is a small
marker. A pose version (the built-in sample stroke) has no joints to replay: only its
tool path is drawn. An admin can make the chosen version the one in use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from forkful.errors import ForkfulError
from forkful.robots.models.registry import load_robot
from forkful.robots.robot import make_robot
from forkful.robots.simulation.replay import Replay
from forkful.robots.simulation.sim_robot import SimRobot, SimRobotConfig
from forkful.server.schemas.skills import RollbackCreate, SkillPublic
from forkful.server.services.skill_service import SkillService
from forkful.skills.skill_motion import SkillMotion
from forkful.web.studio.markdown import escape
from forkful.web.studio.scene import PathView, RobotView

if TYPE_CHECKING:
    from forkful.web.studio.studio_view import StudioView, Target

NONE = "(no skills for this robot)"
CURRENT_COLOR = (0.2, 0.75, 0.35, 0.35)  # RGBA: the version in use, translucent green


class _Track:
    """One version replayed on its own simulated arm."""

    def __init__(self, motion: SkillMotion, speed: float) -> None:
        assert motion.joints is not None
        self.sim = make_robot(SimRobotConfig(model=motion.robot))
        assert isinstance(self.sim, SimRobot)
        self.sim.connect()
        self.replay = Replay(self.sim, motion.times, motion.joints, speed=speed)
        self.replay.seek(0.0)

    def advance(self, seconds: float, speed: float) -> np.ndarray:
        self.replay.speed = speed
        self.replay.advance(seconds)
        if self.replay.done:
            self.replay.seek(0.0)
        return self.sim.read_state().q

    def close(self) -> None:
        self.sim.disconnect()


class SkillsPanel:
    def __init__(self, server: Target, skills: SkillService, studio: StudioView) -> None:
        self.server, self.skills, self.studio = server, skills, studio
        gui = server.gui
        with gui.add_folder("Skills", expand_by_default=False):
            self.skill = gui.add_dropdown("Skill", options=(NONE,), initial_value=NONE)
            self.version = gui.add_dropdown("Version", options=("-",), initial_value="-")
            self.compare = gui.add_button("Compare with the one in use")
            self.stop = gui.add_button("Stop comparing")
            self.use = gui.add_button("Use this version")
            self.info = gui.add_markdown("")
        self.robot = ""
        self.tracks: list[_Track] = []
        self.current_view: RobotView | None = None
        self.paths: list[PathView] = []
        self.frame_marker = None
        self.skill.on_update(lambda _: self.update_versions())
        self.compare.on_click(lambda _: self.start())
        self.stop.on_click(lambda _: self.end())
        self.use.on_click(studio.access.gated(
            "admin", lambda token: self.use_version(token.id if token else None)))

    # -- choices ----------------------------------------------------------------------
    def _chosen(self) -> SkillPublic | None:
        value = str(self.skill.value)
        if not value[:1].isdigit():
            return None
        return self.skills.get(int(value.split(":", 1)[0]))

    def update_skills(self, robot: str) -> None:
        """The skills of ``robot`` (the studio's robot picker)."""
        if robot == self.robot:
            return
        self.end()
        self.robot = robot
        found = self.skills.list_skills(robot)
        options = [f"{s.id}: {s.name}" for s in found] or [NONE]
        self.skill.options = options
        self.skill.value = options[0]
        self.update_versions()

    def update_versions(self) -> None:
        skill = self._chosen()
        if skill is None:
            self.version.options, self.version.value = ("-",), "-"
            self.info.content = "No skill on this robot yet: promote a session's success."
            return
        options = [f"v{v.number}{' (in use)' if v.current else ''}: {v.origin}"
                   for v in reversed(skill.versions)]
        self.version.options = options
        self.version.value = options[0]
        self.info.content = (f"**{escape(skill.name)}**: version {skill.current_version} of "
                             f"{len(skill.versions)} in use")

    def _version_number(self) -> int | None:
        value = str(self.version.value)
        return int(value[1:].split(":")[0].split(" ")[0]) if value.startswith("v") else None

    # -- comparing --------------------------------------------------------------------
    def start(self) -> str:
        """Replay the chosen version beside the one in use."""
        skill, number = self._chosen(), self._version_number()
        if skill is None or number is None:
            return str(self.info.content)
        with self.studio.lock:
            self.end()
            self.studio.pause_replay()
            chosen, _ = self.skills.motion(skill.id, number)
            current, _ = self.skills.motion(skill.id)
            speed = float(self.studio.speed.value)
            v = next(x for x in skill.versions if x.number == number)
            self.paths = [PathView(self.server, "/skills/chosen_path", _base_path(chosen),
                                   "best"),
                          PathView(self.server, "/skills/current_path", _base_path(current),
                                   "success")]
            self.frame_marker = self.server.scene.add_icosphere(
                "/skills/frame", radius=0.01, color=(255, 140, 0),
                position=tuple(chosen.frame.position))
            if chosen.joints is not None:
                self.tracks.append(_Track(chosen, speed))
            if current.joints is not None and number != skill.current_version:
                self.tracks.append(_Track(current, speed))
                self.current_view = RobotView(self.server, load_robot(skill.robot),
                                              name="/skills/current", color=CURRENT_COLOR)
            saved = f", {100 * v.saved:.0f} % smoother" if v.origin == "proposal" else ""
            self.info.content = (
                f"**{escape(skill.name)} v{number}** ({v.origin}{saved}, roughness "
                f"{v.roughness:.3g}, check: {v.safety})  \n"
                + ("replayed as the robot; the version in use is the green arm"
                   if chosen.joints is not None else
                   "a pose version: its tool path (blue) only, the feeding loop follows it"))
        return str(self.info.content)

    def update(self, seconds: float) -> bool:
        """Advance the comparison by ``seconds`` [s]; True while it owns the drawn robot."""
        if not self.tracks:
            return False
        speed = float(self.studio.speed.value)
        q = [track.advance(seconds, speed) for track in self.tracks]
        view = self.studio.robot_view
        if view is not None and view.model.name == self.tracks[0].sim.model.name:
            view.update_joints(q[0])
        if self.current_view is not None and len(q) > 1:
            self.current_view.update_joints(q[1])
        return True

    def end(self) -> None:
        for track in self.tracks:
            track.close()
        self.tracks = []
        for part in (self.current_view, *self.paths, self.frame_marker):
            if part is not None:
                part.remove()
        self.current_view, self.paths, self.frame_marker = None, [], None

    def use_version(self, token_id: int | None = None) -> str:
        skill, number = self._chosen(), self._version_number()
        if skill is None or number is None:
            return str(self.info.content)
        try:
            self.skills.rollback(skill.id, RollbackCreate(version=number), token_id)
            self.update_versions()
            self.info.content = f"**{escape(skill.name)}** uses version {number} now."
        except ForkfulError as exc:
            self.info.content = f"Not changed: {escape(exc)}"
        return str(self.info.content)


def _base_path(motion: SkillMotion) -> np.ndarray:
    """The tool path (n, 3) [m] in the robot's base frame."""
    return (motion.frame.matrix() @ motion.tool)[:, :3, 3]
