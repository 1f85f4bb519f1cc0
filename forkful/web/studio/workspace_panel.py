"""The studio's workspace map: where on the table the shown arm can pick (Figs. 5.5-5.6).

"Compute map" submits a workspace-map job for the robot shown (the same job as
``POST /api/jobs/workspace-maps``: in the server's process on SQLite, on a
``forkful worker`` with PostgreSQL) and follows its progress line. The map is drawn on
the table as a grid of coloured squares, one per cell where the pickup is feasible:
yellow for the cheapest joint motion, dark blue for the dearest (viridis, as in the
saved plot). "With rotation" switches between the best of 16 turns about the food
and the pickup as recorded.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

import numpy as np
import viser
from matplotlib import colormaps

from forkful.server.auth.tokens import TokenInfo
from forkful.server.schemas.jobs import WorkspaceMapCreate
from forkful.transfer.workspace import WorkspaceMaps
from forkful.web.studio.markdown import escape

if TYPE_CHECKING:
    from forkful.web.studio.studio_view import StudioView, Target

RESOLUTIONS = {"10 cm (fast)": 0.10, "5 cm": 0.05, "2 cm (as the bench)": 0.02}
GRID_HEIGHT = 0.003  # [m] the squares float this far above the table top
FOLLOW_S = 0.25  # [s] between looks at the job's progress


def cell_colours(costs: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 viridis colours of finite costs: cheapest yellow, dearest blue."""
    lo, hi = float(np.min(costs)), float(np.max(costs))
    shade = 1.0 - (costs - lo) / (hi - lo) if hi > lo else np.ones_like(costs)
    return (colormaps["viridis"](shade)[:, :3] * 255).astype(np.uint8)


class WorkspacePanel:
    """GUI and the coloured grid of one studio's workspace map."""

    def __init__(self, server: Target, studio: StudioView) -> None:
        self.server, self.studio = server, studio
        gui = server.gui
        with gui.add_folder("Workspace map", expand_by_default=False):
            self.resolution = gui.add_dropdown("Cells", options=list(RESOLUTIONS),
                                               initial_value="10 cm (fast)")
            self.rotation = gui.add_checkbox("With rotation", initial_value=True,
                                             hint="the best of 16 turns about the food")
            self.compute = gui.add_button("Compute map")
            self.status = gui.add_markdown("No map yet.")
        self.compute.on_click(studio.access.gated("admin", self.start))
        self.rotation.on_update(lambda _: self.update_grid())
        self.maps: WorkspaceMaps | None = None
        self.robot: str | None = None  # whose map is shown
        self.grid: viser.PointCloudHandle | None = None
        self._thread: threading.Thread | None = None

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, token: TokenInfo | None = None) -> str:
        """Submit a map of the shown robot as a job and follow it (one at a time)."""
        if self.busy:
            self.status.content = "A map is being computed; wait for it."
            return str(self.status.content)
        if self.studio.robot_view is None:
            self.status.content = "Pick a robot first."
            return str(self.status.content)
        robot = self.studio.robot_view.model.name
        resolution = RESOLUTIONS[str(self.resolution.value)]
        job = self.studio.jobs.submit("workspace-map", WorkspaceMapCreate(
            robot=robot, resolution=resolution), None if token is None else token.id)
        self.status.content = f"Mapping **{escape(robot)}** (job {job.id})…"
        self._thread = threading.Thread(target=self._follow, args=(job.id, robot, resolution),
                                        daemon=True)
        self._thread.start()
        return str(self.status.content)

    def wait(self, timeout: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout)

    def _follow(self, job_id: int, robot: str, resolution: float) -> None:
        store = self.studio.jobs.store
        while True:
            job = store.get(job_id)
            if job.state in ("done", "failed"):
                break
            filled = round(20 * job.progress)
            self.status.content = (f"Mapping **{escape(robot)}** (job {job_id}, {job.state}): "
                                   f"{escape(job.message)}  \n"
                                   f"`{'█' * filled}{'░' * (20 - filled)}`")
            time.sleep(FOLLOW_S)
        if job.state == "failed" or job.result is None:
            self.status.content = f"Could not map {escape(robot)}: {escape(job.error)}"
            return
        maps = WorkspaceMaps.from_dict(job.result)
        if self.studio.robot_view is not None and self.studio.robot_view.model.name != robot:
            return  # another robot is shown now: not this map
        self.maps, self.robot = maps, robot
        stats = job.result["stats"]
        self.status.content = (
            f"**{escape(robot)}**, generated fork pickup, {resolution * 100:g} cm cells, "
            f"{stats['seconds']:.1f} s (job {job_id})  \nfeasible: "
            f"**{stats['with_rotation']['feasible_area_m2']:.2f} m²** with rotation, "
            f"**{stats['without_rotation']['feasible_area_m2']:.2f} m²** as recorded  \n"
            "yellow: least joint motion; dark blue: most; empty: not feasible")
        self.update_grid()

    def cells(self) -> tuple[np.ndarray, np.ndarray]:
        """The feasible cells' centres (n, 3) [m] and costs (n,) [rad] of the shown map."""
        if self.maps is None:
            return np.empty((0, 3)), np.empty(0)
        costs = self.maps.cost_with if self.rotation.value else self.maps.cost_without
        X, Y = np.meshgrid(self.maps.xs, self.maps.ys)
        ok = np.isfinite(costs)
        points = np.column_stack([X[ok], Y[ok], np.full(int(ok.sum()), GRID_HEIGHT)])
        return points, costs[ok]

    def update_grid(self) -> None:
        """Draw the shown map's feasible cells as squares on the table."""
        self.remove_grid()
        points, costs = self.cells()
        if self.maps is None or not len(points):
            return
        self.grid = self.server.scene.add_point_cloud(
            "/workspace/map", points=points.astype(np.float32), colors=cell_colours(costs),
            point_size=0.9 * self.maps.resolution, point_shape="square",
            point_shading="flat", precision="float32")

    def forget(self, robot: str) -> None:
        """Another robot is shown: its table is not this map's."""
        if self.robot is not None and self.robot != robot:
            self.maps, self.robot = None, None
            self.remove_grid()
            self.status.content = "No map yet."

    def remove_grid(self) -> None:
        if self.grid is not None:
            self.grid.remove()
            self.grid = None

    def remove(self) -> None:
        self.remove_grid()
        for handle in (self.resolution, self.rotation, self.compute, self.status):
            handle.remove()
