"""The studio's plating panel: the simulated caprese run (thesis chapter 5).

While a run goes (started here or through ``POST /api/plating/start``), the studio's
robot shows the UR5's joints. The panel shows the wrist camera's last frame with each
slice found circled, the state, and the slices placed so far with their placement
error; the scene shows the chosen rotation's fork-tip path (green) and a disc for
each slice served, at the place it landed. The studio's STOP button stops it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np
import viser

from forkful.errors import ForkfulError
from forkful.plating.plating_config import PlatingConfig
from forkful.server.services.plating_service import PlatingService
from forkful.web.studio.markdown import escape

if TYPE_CHECKING:
    from forkful.web.studio.studio_view import StudioView, Target

SLICE_COLOURS = {"tomato": (192, 121, 70), "mozzarella": (250, 252, 248)}


class PlatingPanel:
    """GUI, camera frame and scene parts for one :class:`PlatingService`."""

    def __init__(self, server: Target, plating: PlatingService, studio: StudioView
                 ) -> None:
        self.server, self.plating, self.studio = server, plating, studio
        gui = server.gui
        self.folder = gui.add_folder("Plating (simulated)", expand_by_default=False)
        with self.folder:
            self.slices = gui.add_slider("Slices", min=1, max=8, step=1, initial_value=6)
            self.rotation = gui.add_checkbox("Rotation search", initial_value=True,
                                             hint="turn the pickup about each slice")
            self.seed = gui.add_number("Layout seed", initial_value=0, min=0, step=1)
            self.start = gui.add_button("Start plating")
            self.status = gui.add_markdown("Not plating.")
            self.served = gui.add_markdown("")
        # The wrist camera's frame, added with a run's first frame: viser's image control
        # revokes its blob URL when it redraws, and an idle page would log a failed load.
        self.frame: viser.GuiImageHandle | None = None
        self.start.on_click(studio.access.gated("admin", lambda _: self.start_run()))
        self.path: viser.SceneNodeHandle | None = None
        self.discs: list[viser.SceneNodeHandle] = []
        self._shown: tuple = ()
        self._image_id = 0

    def start_run(self) -> str:
        try:
            self.plating.start(PlatingConfig(slices=int(self.slices.value),
                                             rotation=bool(self.rotation.value),
                                             seed=int(self.seed.value), realtime=True))
            self.status.content = "Starting…"
        except ForkfulError as exc:
            self.status.content = f"Could not start: {escape(exc)}"
        return str(self.status.content)

    def update(self) -> bool:
        """Refresh the panel, frame and scene; True while a run moves the robot shown."""
        loop = self.plating.loop
        if loop is None:
            return False
        status = self.plating.status()
        self.update_status(status)
        if loop.image is not None and id(loop.image) != self._image_id:
            self._image_id = id(loop.image)
            framed = self.plating.annotated_frame()  # the slices found, circled
            if framed is not None:
                self.show_frame(cv2.cvtColor(framed, cv2.COLOR_BGR2RGB))
        self.update_path(status["plan"].get("tip_path", []))
        self.update_discs(status["served"])
        if not status["running"]:
            return False
        self.studio.show_run("ur5", status["q"])
        return True

    def show_frame(self, rgb: np.ndarray) -> None:
        """The wrist camera's annotated frame (h, w, 3) RGB, under the run's status."""
        if self.frame is None:
            with self.folder:
                self.frame = self.server.gui.add_image(rgb, label="wrist camera",
                                                       order=self.status.order + 0.5)
        else:
            self.frame.image = rgb

    def update_status(self, status: dict) -> None:
        line = (f"**{status['state'].replace('_', ' ')}**, place {status['place']} of "
                f"{status['slices']}, **{status['placed']} placed**, "
                f"{len(status['skipped'])} skipped  \npicking with {escape(status['skill'])}"
                f"{' (rotation search)' if status['rotation'] else ' (as recorded)'}")
        if status["log"] and status["log"][-1]["note"]:
            line += f"  \n{escape(status['log'][-1]['note'])}"
        served = "  \n".join(f"{s['place']}. {s['kind']}, {s['error_mm']} mm off, turned "
                             f"{np.degrees(s['angle']):.0f}°" for s in status["served"])
        shown = (line, served)
        if shown != self._shown:
            self.status.content, self.served.content = line, served or "Nothing served yet."
            self._shown = shown

    def update_path(self, tip_path: list[list[float]]) -> None:
        if self.path is not None:
            self.path.remove()
            self.path = None
        if len(tip_path) >= 2:
            self.path = self.server.scene.add_point_cloud(
                "/plating/tip_path", points=np.asarray(tip_path, dtype=np.float32),
                colors=(30, 150, 60), point_size=0.006)

    def update_discs(self, served: list[dict]) -> None:
        if len(served) == len(self.discs):
            return
        for s in served[len(self.discs):]:
            x, y = s["landed"]
            self.discs.append(self.server.scene.add_icosphere(
                f"/plating/served/{len(self.discs)}", radius=0.015,
                color=SLICE_COLOURS.get(s["kind"], (200, 200, 200)), position=(x, y, 0.03)))

    def remove(self) -> None:
        self.update_path([])
        for disc in self.discs:
            disc.remove()
        self.discs = []
        for handle in (self.slices, self.rotation, self.seed, self.start, self.status,
                       self.frame, self.served, self.folder):
            if handle is not None:
                handle.remove()
