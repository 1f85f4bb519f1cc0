"""One browser's 3D studio: its pickers, replay, scene and panels.

Each browser that opens the studio gets a view of its own, made from viser's per-client
GUI and scene (``ClientHandle.gui`` / ``.scene``): what one browser picks, replays or
marks, no other browser sees change, and a label names the session its own view shows
(issue 31, finding 2). The views share one :class:`~forkful.web.studio.studio.Studio`:
its services, tokens, STOP and background loops. The current proposal replays in PyBullet
under position control (240 Hz) and is streamed to its browser at 40 frames per second,
at 1/5 speed by default, as the thesis replays were.

A view takes what it draws on explicitly: one client's handle, or (for scripts and tests)
the viser server itself, whose GUI every browser sees.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import viser
from viser import uplot

from forkful.errors import ForkfulError
from forkful.robots.models.registry import load_robot, robot_names
from forkful.robots.robot import make_robot
from forkful.robots.simulation.layouts import SceneLayout, layout_for
from forkful.robots.simulation.replay import Replay, sample
from forkful.robots.simulation.sim_robot import SimRobot, SimRobotConfig
from forkful.server.schemas.core import SessionPublic, SessionUpdate
from forkful.web.studio.feeding_panel import FeedingPanel
from forkful.web.studio.label_panel import LabelPanel
from forkful.web.studio.markdown import escape
from forkful.web.studio.plating_panel import PlatingPanel
from forkful.web.studio.recording_panel import RecordingPanel
from forkful.web.studio.scene import (
    PathView,
    RobotView,
    TableView,
    Target,
    framing,
    tool_path,
)
from forkful.web.studio.skills_panel import SkillsPanel
from forkful.web.studio.workspace_panel import WorkspacePanel

if TYPE_CHECKING:
    from forkful.web.studio.studio import Studio

FRAME_RATE = 40.0  # [Hz] updates streamed to the browser (the goal is >= 30)
SAFETY_MODES = ("auto", "warn", "off")
PLOT_HEIGHT_PX = 220  # the joint plot's height, legend apart
JOINT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf")


class StudioView:
    """One browser's studio (or, over the server itself, every browser's)."""

    def __init__(self, target: Target, studio: Studio, session_id: int | None = None
                 ) -> None:
        """``session_id``: the session shown first (a labeler's own); else the newest."""
        self.server, self.studio = target, studio
        self.service, self.access, self.jobs = studio.service, studio.access, studio.jobs
        self.drivers = studio.drivers
        self.feeding_service, self.plating_service = studio.feeding_service, studio.plating_service
        self._lock = self.lock = studio.lock  # one lock for every view and the loops
        self.session: SessionPublic | None = None
        self.robot_view: RobotView | None = None
        self.ghost: RobotView | None = None
        self.demo_samples: tuple[np.ndarray, np.ndarray] | None = None
        self.table: TableView | None = None
        self.paths: dict[str, PathView] = {}
        self._tool_paths = studio.tool_paths  # tool-tip paths of immutable proposals, shared
        self.sim: SimRobot | None = None
        self.replay: Replay | None = None
        self._shown: tuple[int, str] | None = None  # (session id, updated_at) drawn
        self._drawn_safety: tuple[int, str] | None = None  # (session, mode) as last drawn
        self.shown_tool_path: np.ndarray | None = None  # (n, 3) [m] of the shown proposal
        self._syncing = False  # set while the view itself changes a picker
        gui = target.gui
        self.stop_button = studio.add_stop_button(gui)
        sessions = self.service.list_sessions()
        first = next((s for s in sessions if s.id == session_id), sessions[0] if sessions
                     else None)
        first_robot = first.robot if first is not None and first.robot else robot_names()[0]
        self.robot_picker = gui.add_dropdown("Robot", options=robot_names(),
                                             initial_value=first_robot)
        options = self._session_options(first_robot, sessions)
        shown = self._option(first) if first is not None and first.robot == first_robot \
            else options[0]
        self.picker = gui.add_dropdown("Session", options=options, initial_value=shown)
        # Each control's callback comes with it: a browser sees a control as soon as it
        # is made, and viser calls only the callbacks a control has when its change
        # arrives (one made later never hears it: a safety mode picked while the rest of
        # the panel was made showed "warn" and stayed "auto"). The callbacks take the
        # studio's lock, which the view's making holds, so they run once it is made.
        self.picker.on_update(lambda _: self._picked(force=True))
        self.robot_picker.on_update(lambda _: self._robot_picked())
        # The shown session's mode from the start: the first redraw then leaves the
        # dropdown alone, so a change its browser makes before that redraw is kept.
        drawn = first if first is not None and shown == self._option(first) else None
        if drawn is not None:
            self._drawn_safety = (drawn.id, drawn.safety_check)
        self.safety_mode = gui.add_dropdown("Safety check", options=SAFETY_MODES,
                                            initial_value=drawn.safety_check if drawn
                                            else "auto",
                                            hint="auto: unsafe proposals fail without "
                                                 "asking; warn: shown only; off: unchecked")
        self.safety_mode.on_update(self.access.gated(
            "admin", lambda _: self._safety_picked(), refused=self._put_back_safety))
        self.info = gui.add_markdown("")
        self.plot: viser.GuiUplotHandle | None = None  # joints against t, with a session
        self.labels = LabelPanel(target, self)
        with gui.add_folder("Replay"):
            self.playing = gui.add_checkbox("Play", initial_value=True)
            self.ghost_box = gui.add_checkbox("Demonstration ghost", initial_value=False)
            self.speed = gui.add_slider("Speed", min=0.05, max=1.0, step=0.05,
                                        initial_value=0.2)
            self.timeline = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01,
                                           initial_value=0.0)
            self.timeline.on_update(self._scrub)
        self.recording = RecordingPanel(target, self)
        self.message = gui.add_markdown("")
        feeding, plating, skills = (studio.feeding_service, studio.plating_service,
                                    studio.skills_service)
        self.feeding = None if feeding is None else FeedingPanel(
            target, feeding, self)
        self.plating = None if plating is None else PlatingPanel(
            target, plating, self)
        self.skills = None if skills is None else SkillsPanel(
            target, skills, self)
        self.workspace = WorkspacePanel(target, self)
        self.refresh(force=True)

    @staticmethod
    def _option(s: SessionPublic) -> str:
        return f"{s.id}: {s.name or 'session'}"

    def _session_options(self, robot: str, sessions: list[SessionPublic] | None = None
                         ) -> list[str]:
        """The picker's entries: the sessions of ``robot``, newest first."""
        sessions = self.service.list_sessions() if sessions is None else sessions
        return ([self._option(s) for s in sessions if s.robot == robot]
                or [f"(no sessions for {robot} yet)"])

    # The pickers' callbacks take the lock before they look at ``_syncing``: a browser's
    # change is handled on viser's thread pool, and while another thread redraws (holding
    # the lock, with ``_syncing`` set for its own changes) it must wait, not be taken for
    # the redraw's own doing and dropped. The redraw's own changes call back on the
    # redrawing thread itself, which holds the lock already.
    def _picked(self, force: bool = False) -> None:
        with self._lock:
            if not self._syncing:
                self.refresh(force=force)

    def _robot_picked(self) -> None:
        """Show the chosen robot and its sessions (or the robot alone, to record on)."""
        with self._lock:
            if self._syncing:
                return
            robot = str(self.robot_picker.value)
            options = self._session_options(robot)
            self._syncing = True
            try:
                self.picker.options = options
                self.picker.value = options[0]
            finally:
                self._syncing = False
            if self._selected_id() is None:
                self._show_robot(robot)
                self._clear_session()
                self.info.content = (f"No teaching session on **{robot}** yet. Record a "
                                     "demonstration below (Record folder) to start one.")
            else:
                self.refresh(force=True)

    def _put_back_safety(self) -> None:
        """A refused change of the safety mode: the dropdown shows the session's again."""
        with self._lock:
            if self.session is not None:
                self._syncing = True
                try:
                    self.safety_mode.value = self.session.safety_check
                finally:
                    self._syncing = False

    def _safety_picked(self) -> None:
        with self._lock:
            if self._syncing or self.session is None:
                return
            mode = str(self.safety_mode.value)
            try:
                self.service.update_session(
                    self.session.id, SessionUpdate.model_validate({"safety_check": mode}))
                self.message.content = f"Safety check for this session: **{mode}**."
            except ForkfulError as exc:
                self.message.content = f"Could not change the safety check: {escape(exc)}"
            self.refresh(force=True)

    def _selected_id(self) -> int | None:
        value = self.picker.value
        return int(value.split(":", 1)[0]) if value and value[0].isdigit() else None

    # -- drawing ----------------------------------------------------------------
    def refresh(self, force: bool = False) -> None:
        """Redraw when the selected session changed (by anyone) or on request."""
        sid = self._selected_id()
        if sid is None:
            return
        with self._lock:
            session = self.service.get_session(sid)
            stamp = (sid, session.updated_at.isoformat())
            if not force and stamp == self._shown:
                return
            self._shown, self.session = stamp, session
            self._draw(session)

    def _show_robot(self, model_name: str) -> None:
        """Load ``model_name``'s drawing, table and simulation (when not shown already)."""
        if self.robot_view is not None and self.robot_view.model.name == model_name:
            return
        if self.recording.active:
            self.recording.end()
        self.workspace.forget(model_name)
        for part in (self.robot_view, self.table):
            if part is not None:
                part.remove()
        model = load_robot(model_name)
        self.robot_view = RobotView(self.server, model)
        self.table = TableView(self.server, layout_for(model_name))
        self._frame(layout_for(model_name), model.reach)
        if self.sim is not None:
            self.sim.disconnect()
        self.sim = make_robot(SimRobotConfig(model=model_name))  # type: ignore[assignment]
        self.sim.connect()
        if self.skills is not None:
            self.skills.update_skills(model_name)

    def _frame(self, layout: SceneLayout, reach: float) -> None:
        """Point this view's camera (over the server: every one) at the arm and its dishes."""
        position, look_at = framing(layout, reach)
        if isinstance(self.server, viser.ViserServer):
            self.server.initial_camera.position = position
            self.server.initial_camera.look_at = look_at
            clients = list(self.server.get_clients().values())
        else:
            clients = [self.server]
        for client in clients:  # position first: viser moves look_at along with it
            with client.atomic():
                client.camera.position = position
                client.camera.look_at = look_at

    def _clear_session(self) -> None:
        for path in self.paths.values():
            path.remove()
        self.paths = {}
        if self.plot is not None:
            self.plot.remove()
            self.plot = None
        self.session, self._shown, self.replay, self.demo_samples = None, None, None, None
        self.shown_tool_path = None
        self.labels.update(None, None)

    def _draw(self, s: SessionPublic) -> None:
        model_name = s.robot or "pepper_left_arm"
        self._syncing = True
        try:  # the pickers follow the session (chosen here or by anyone else)
            if self.robot_picker.value != model_name:
                self.robot_picker.value = model_name
                self.picker.options = self._session_options(model_name)
                self.picker.value = self._option(s)
            # Only news from the store moves the dropdown: a redraw for anything else must
            # not undo a change its browser made whose callback has not yet run.
            if (s.id, s.safety_check) != self._drawn_safety:
                self.safety_mode.value = s.safety_check
                self._drawn_safety = (s.id, s.safety_check)
        finally:
            self._syncing = False
        self._show_robot(model_name)
        assert self.robot_view is not None
        model = self.robot_view.model
        for path in self.paths.values():
            path.remove()
        self.paths = {}
        demo = self.service.get_demonstration(s.demonstration_id)
        self.demo_samples = (np.array(demo.times) - demo.times[0], np.array(demo.positions))
        key = ("demo", demo.id, model.name)
        if key not in self._tool_paths:
            self._tool_paths[key] = tool_path(model, np.array(demo.positions))
        self.paths["demo"] = PathView(self.server, "/paths/demonstration", self._tool_paths[key],
                                      "demonstration", dotted=True)
        # A proposal never changes once made (only its label does): read each one once.
        shown_n = s.current_proposal.n if s.current_proposal else s.best_proposal_id
        shown = None
        for p in s.history:
            label = ("best" if p.n == s.best_proposal_id else "success" if p.label
                     else "failure" if p.label is False or p.safety == "unsafe"
                     else "pending")
            key = (s.id, p.n, model.name)
            full = None
            if key not in self._tool_paths or p.n == shown_n:
                full = self.service.get_proposal(s.id, p.n)
                self._tool_paths[key] = tool_path(model, np.array(full.positions))
            if p.n == shown_n:
                shown = full
                self.shown_tool_path = self._tool_paths[key]
            self.paths[str(p.n)] = PathView(self.server, f"/paths/proposal_{p.n}",
                                            self._tool_paths[key], label)
        self._plot(np.array(demo.times), np.array(demo.positions),
                   None if shown is None else np.array(shown.positions), model.joint_names)
        if shown is not None and self.sim is not None:
            self.replay = Replay(self.sim, np.array(shown.times), np.array(shown.positions),
                                 speed=float(self.speed.value), frame_rate=FRAME_RATE)
            self.replay.seek(0.0)
            self.timeline.max = max(0.01, self.replay.duration)
        cur = s.current_proposal
        bounds = f"[{s.delta_min:g}, {'?' if s.delta_max is None else f'{s.delta_max:g}'}]"
        self.info.content = (
            f"**{escape(s.name)}** ({s.robot})  \n"
            f"proposal {cur.n + 1 if cur else s.iteration} of {s.max_iterations}, "
            f"δ = {cur.delta:g}  \n" if cur else f"**{escape(s.name)}**: done  \n") + (
            f"δ bounds {bounds}  \nroughness: demonstration {s.demo_roughness:.3g}, "
            f"best {s.best_roughness:.3g} rad²/s³  \n"
            + (f"δ search: noise-tolerant, {escape(s.confidence)}" if s.search == "robust"
               else "δ search: Algorithm 1"))
        self.labels.update(s, shown)

    def _plot(self, t: np.ndarray, demo: np.ndarray, proposal: np.ndarray | None,
              names: list[str]) -> None:
        """Joints against time: the demonstration dashed, the proposal solid (Fig. 4.6)."""
        step = max(1, len(t) // 400)  # a few hundred points are plenty on screen
        t = t[::step] - t[0]
        data = [t]
        series: list[uplot.Series] = [uplot.Series(label="t [s]")]
        for j, name in enumerate(names):
            color = JOINT_COLORS[j % len(JOINT_COLORS)]
            data.append(demo[::step, j])
            series.append(uplot.Series(label=f"{name} (demo)", stroke=color, width=1,
                                       dash=(4.0, 4.0)))
            if proposal is not None:
                data.append(proposal[::step, j])
                series.append(uplot.Series(label=name, stroke=color, width=2))
        if self.plot is not None:
            self.plot.remove()
        # A fixed height with ticks at least 18 px apart: several labelled ticks even in
        # the narrow panel a tablet shows (an aspect ratio left one "0"); the legend names
        # each joint's colour (click an entry to hide that line).
        self.plot = self.server.gui.add_uplot(
            tuple(np.asarray(d, dtype=np.float64) for d in data), tuple(series),
            title="joints [rad] against t [s]: dashed demonstration, solid proposal",
            scales={"x": uplot.Scale(time=False), "y": uplot.Scale(auto=True)},
            axes=(uplot.Axis(label="t [s]", space=40, size=34, labelSize=14),
                  uplot.Axis(label="rad", space=18, size=40, labelSize=14)),
            legend=uplot.Legend(show=True, live=False), height=PLOT_HEIGHT_PX,
            order=self.info.order + 0.5)

    def stop_everything(self) -> str:
        """The STOP button: every run and robot, and every browser's replay."""
        return self.studio.stop_everything()

    def show_stopped(self, text: str) -> None:
        """What a STOP did, and the replay paused."""
        self.playing.value = False
        self.message.content = text

    def pause_replay(self) -> None:
        self.playing.value = False
        self.replay = None

    def select_session(self, session: SessionPublic) -> None:
        """Show ``session`` (e.g. one just started from a recording). Under the view's
        lock, as the pickers' callbacks: a robot pick handled meanwhile on viser's
        threads could otherwise list the sessions before this one and show that list
        after it."""
        with self._lock:
            self._syncing = True
            try:
                self.picker.options = self._session_options(session.robot or "")
                self.picker.value = self._option(session)
            finally:
                self._syncing = False
            self.refresh(force=True)

    # -- background loops ---------------------------------------------------------
    def _scrub(self, _event: object) -> None:
        with self._lock:
            if self.replay is not None and not self.playing.value:
                self.replay.seek(float(self.timeline.value))
                if self.robot_view is not None and self.sim is not None:
                    self.robot_view.update_joints(self.sim.read_state().q)

    def _update_ghost(self, t: float) -> None:
        """The demonstration at the same moment, drawn translucent over the proposal."""
        wanted = bool(self.ghost_box.value) and self.robot_view is not None
        if not wanted:
            if self.ghost is not None:
                self.ghost.remove()
                self.ghost = None
            return
        assert self.robot_view is not None
        if self.ghost is None or self.ghost.model.name != self.robot_view.model.name:
            if self.ghost is not None:
                self.ghost.remove()
            self.ghost = RobotView(self.server, self.robot_view.model, name="/ghost",
                                   color=(0.55, 0.55, 0.6, 0.35))
        if self.demo_samples is not None:
            self.ghost.update_joints(sample(*self.demo_samples, t))

    def _sync_options(self, sessions: list[SessionPublic] | None = None) -> None:
        """Sessions made elsewhere (the API, another tab) appear in the picker."""
        with self._lock:
            options = tuple(self._session_options(str(self.robot_picker.value), sessions))
            if options != tuple(self.picker.options):
                self._syncing = True
                try:
                    self.picker.options = options
                finally:
                    self._syncing = False

    def show_run(self, model_name: str, q: list[float]) -> None:
        """Draw a task run's arm, feeding or plating (the replay pauses meanwhile)."""
        if self.robot_picker.value != model_name:
            self.robot_picker.value = model_name  # loads that robot and its sessions
        if self.robot_view is not None and self.robot_view.model.name == model_name:
            self.robot_view.update_joints(np.array(q))

    def step(self, period: float) -> None:
        """One frame [s] of this view: a task run's arm, a skill comparison, or the replay."""
        if self.feeding is not None and self.feeding.update():
            return  # a feeding run owns the drawn robot
        if self.plating is not None and self.plating.update():
            return  # so does a plating run
        if self.skills is not None and self.skills.update(period):
            return  # so does a comparison of skill versions
        replay, view, sim = self.replay, self.robot_view, self.sim
        if replay is None or view is None or sim is None or not self.playing.value:
            return
        replay.speed = float(self.speed.value)
        replay.advance(period)
        view.update_joints(sim.read_state().q)
        self._update_ghost(replay.t)
        if replay.done:
            replay.seek(0.0)  # loop the replay
        self.timeline.value = round(replay.t, 2)

    def close(self) -> None:
        """End this view: its recording, skill comparison and simulation."""
        with self._lock:
            if self.recording.active:
                self.recording.end()
            if self.skills is not None:
                self.skills.end()
            if self.sim is not None:
                self.sim.disconnect()
                self.sim = None
