"""The studio's Record folder: kinesthetic teaching in simulation, on the shown robot.

Start frees the simulated arm (teach mode) and shows a transform gizmo on the tool
and one slider per joint. Dragging the gizmo runs damped-least-squares IK
(:class:`forkful.web.studio.recorder.Recorder`). The studio's record loop samples the joints
at a fixed rate. Save stores the recording as a demonstration and can start a
teaching session on it at once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import viser

from forkful.errors import ForkfulError
from forkful.robots.transforms import matrix_to_pose, pose_to_matrix
from forkful.server.schemas.core import SessionCreate
from forkful.web.studio.markdown import escape
from forkful.web.studio.recorder import Recorder

if TYPE_CHECKING:
    from forkful.web.studio.studio_view import StudioView, Target

RECORD_RATE_HZ = 20.0  # [Hz] joint samples while recording


class RecordingPanel:
    """Record / Stop / Save, the gizmo and the joint sliders of one studio."""

    def __init__(self, server: Target, studio: StudioView) -> None:
        self.server, self.studio = server, studio
        gui = server.gui
        with gui.add_folder("Record (kinesthetic, in simulation)", expand_by_default=False):
            self.name = gui.add_text("Name", initial_value="studio recording")
            self.start_button = gui.add_button("Start recording")
            self.stop_button = gui.add_button("Stop")
            self.save_button = gui.add_button("Save as demonstration")
            self.with_session = gui.add_checkbox("Start a session with it", True)
        self.recorder: Recorder | None = None
        self.gizmo: viser.TransformControlsHandle | None = None
        self.sliders: list[viser.GuiInputHandle[float]] = []
        self._folder: viser.GuiFolderHandle | None = None
        admin = studio.access.gated
        self.start_button.on_click(admin("admin", lambda _: self.start()))
        self.stop_button.on_click(admin("admin", lambda _: self.stop()))
        self.save_button.on_click(admin("admin", lambda _: self.save()))

    @property
    def active(self) -> bool:
        return self.recorder is not None

    def start(self) -> None:
        """Stop the replay, free the arm (teach mode), show the gizmo and sliders."""
        st = self.studio
        with st.lock:
            if st.sim is None or st.robot_view is None:
                return
            st.pause_replay()
            q = st.sim.read_state().q
            self.recorder = Recorder(st.sim, rate_hz=RECORD_RATE_HZ)
            self.recorder.set_joints(q)
            model = st.robot_view.model
            pos, quat = matrix_to_pose(model.fk(q))
            self.gizmo = self.server.scene.add_transform_controls(
                "/gizmo", scale=0.15, position=tuple(pos), wxyz=tuple(quat))
            self.gizmo.on_update(st.access.gated(
                "admin", lambda _: self.on_gizmo(self._gizmo_pose())))
            with self.server.gui.add_folder("Joints") as folder:
                self._folder = folder
                self.sliders = [self.server.gui.add_slider(
                    name, min=float(lo), max=float(hi), step=0.001, initial_value=float(qi))
                    for name, lo, hi, qi in zip(model.joint_names, model.lower, model.upper, q,
                                                strict=True)]
            for slider in self.sliders:
                slider.on_update(st.access.gated(
                    "admin", lambda _: self.on_sliders([s.value for s in self.sliders])))
            self.recorder.start()
            st.message.content = "Recording: drag the gizmo or the joint sliders."
        st.studio.wake()  # the record loop samples from now, even with nobody watching

    def _gizmo_pose(self) -> np.ndarray:
        assert self.gizmo is not None
        return pose_to_matrix(np.array(self.gizmo.position), np.array(self.gizmo.wxyz))

    def on_gizmo(self, T_base_tool: np.ndarray) -> np.ndarray | None:
        """The gizmo callback: IK to the dragged pose, move the arm, redraw."""
        st = self.studio
        with st.lock:
            if self.recorder is None or st.robot_view is None:
                return None
            q = self.recorder.drag_to(T_base_tool)
            st.robot_view.update_joints(q)
            return q

    def on_sliders(self, values: list[float]) -> None:
        st = self.studio
        with st.lock:
            if self.recorder is not None and st.robot_view is not None:
                st.robot_view.update_joints(self.recorder.set_joints(np.array(values)))

    def sample(self) -> None:
        """One joint sample (the studio's record loop calls this at the record rate)."""
        if self.recorder is not None:
            self.recorder.sample()

    def stop(self) -> None:
        with self.studio.lock:
            if self.recorder is not None:
                self.recorder.stop()
                self.studio.message.content = f"Stopped: {self.recorder.samples} samples."

    def save(self) -> int | None:
        """Store the recording as a demonstration (and start a session on it)."""
        st = self.studio
        with st.lock:
            if self.recorder is None:
                return None
            self.recorder.stop()
            try:
                demo = st.service.add_demonstration(
                    self.recorder.trajectory(str(self.name.value)))
            except ForkfulError as exc:
                st.message.content = f"Not saved: {escape(exc)}"
                return None
            text = f"Saved demonstration {demo.id} ({demo.n} samples)."
            session = None
            if self.with_session.value:
                session, _ = st.service.create_session(SessionCreate(
                    demonstration_id=demo.id, delta0=0.05, max_iterations=8))
                text += f" Session {session.id} started."
            self.end()
            if session is not None:
                st.select_session(session)
            st.message.content = text
            return demo.id

    def end(self) -> None:
        """Remove the gizmo and sliders, take the arm back, resume the replay."""
        if self.gizmo is not None:
            self.gizmo.remove()
            self.gizmo = None
        for slider in self.sliders:
            slider.remove()
        self.sliders = []
        if self._folder is not None:
            self._folder.remove()
            self._folder = None
        sim = self.studio.sim
        if sim is not None and sim.teach_mode:
            sim.set_teach_mode(False)
        self.recorder = None
        self.studio.playing.value = True
