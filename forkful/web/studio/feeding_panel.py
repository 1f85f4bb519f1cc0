"""The studio's feeding panel: the simulated feeding run, its target, mouth and grams.

While a run goes (started here or through ``POST /api/feeding/start``), the studio's
robot shows the feeding arm's joints. A red sphere marks the tracker's target and a
pink one the mouth. The panel shows the state, the bite, the grams fed and the grams
on the spoon. The studio's STOP button stops it with everything else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from forkful.errors import ForkfulError
from forkful.feeding.feeding_loop import FeedingConfig
from forkful.server.services.feeding_service import FeedingService
from forkful.web.studio.markdown import escape

if TYPE_CHECKING:
    from forkful.web.studio.studio_view import StudioView, Target


class FeedingPanel:
    """GUI and markers for one :class:`FeedingService`, inside a studio."""

    def __init__(self, server: Target, feeding: FeedingService, studio: StudioView
                 ) -> None:
        self.server, self.feeding, self.studio = server, feeding, studio
        gui = server.gui
        with gui.add_folder("Feeding (simulated)", expand_by_default=False):
            self.robot = gui.add_dropdown("Feeding robot", initial_value="ur5",
                                          options=("ur5", "niryo_one", "kinova_mico",
                                                   "pepper_left_arm"))
            self.food = gui.add_dropdown("Food", options=("rice", "nuts"), initial_value="rice")
            self.bites = gui.add_slider("Bites", min=1, max=10, step=1, initial_value=3)
            self.start = gui.add_button("Start feeding")
            self.status = gui.add_markdown("Not feeding.")
        self.start.on_click(studio.access.gated("admin", lambda _: self.start_run()))
        self.target = self.mouth = None
        self._shown_state = ""

    def start_run(self) -> str:
        try:
            self.feeding.start(str(self.robot.value), FeedingConfig(
                food=str(self.food.value), bites=int(self.bites.value), realtime=True))
            self.status.content = "Starting…"
        except ForkfulError as exc:
            self.status.content = f"Could not start: {escape(exc)}"
        return str(self.status.content)

    def update(self) -> bool:
        """Refresh the panel and markers; True while a run moves the robot shown."""
        status = self.feeding.status()
        if status["robot"] is None:
            return False
        line = (f"**{status['state'].replace('_', ' ')}**, bite {status['bite']} of "
                f"{status['bites']}  \nfed **{status['grams_fed']:.1f} g**, on the spoon "
                f"{status['grams_on_spoon']:.1f} g, {status['scoops']} scoops")
        if status.get("skill"):
            line += f"  \nscooping with {escape(status['skill'])}"
        if status["log"] and status["log"][-1]["note"]:
            line += f"  \n{escape(status['log'][-1]['note'])}"
        if line != self._shown_state:
            self.status.content = self._shown_state = line
        if not status["running"]:
            self.remove_markers()
            return False
        self._marker("target", status["target"], (220, 40, 40), 0.012)
        self._marker("mouth", status["mouth"], (240, 120, 170), 0.025)
        self.studio.show_run(status["robot"], status["q"])
        return True

    def _marker(self, which: str, position: list[float], color: tuple[int, int, int],
                radius: float) -> None:
        if len(position) != 3:
            return
        handle = getattr(self, which)
        if handle is None:
            handle = self.server.scene.add_icosphere(f"/feeding/{which}", radius=radius,
                                                     color=color, position=tuple(position))
            setattr(self, which, handle)
        else:
            handle.position = tuple(position)

    def remove_markers(self) -> None:
        for which in ("target", "mouth"):
            handle = getattr(self, which)
            if handle is not None:
                handle.remove()
                setattr(self, which, None)

    def remove(self) -> None:
        self.remove_markers()
        for handle in (self.robot, self.food, self.bites, self.start, self.status):
            handle.remove()
