"""Reusable parts of the studio's 3D scene: the robot, its table and bowls, tool paths.

Each part takes the viser server (or one client) explicitly and owns its scene nodes
under a name prefix; ``update_*()`` changes it in place and ``remove()`` takes it away.
Colours follow thesis Fig. 4.3: the demonstration dotted black, pending proposals
yellow, successes green, failures (and proposals unsafe in simulation) red, the best
success blue; a marked failure interval is a thick orange piece of the path.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import trimesh
import viser
from viser.extras import ViserUrdf

from forkful.robots.models.registry import skill_robot
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.simulation.layouts import SceneLayout

#: What a scene part draws on: one browser's handle, or the server (every browser's).
Target = viser.ClientHandle | viser.ViserServer

#: Path colours by label (RGB 0-255).
PATH_COLORS: dict[str, tuple[int, int, int]] = {
    "demonstration": (20, 20, 20), "pending": (230, 184, 0), "success": (46, 157, 58),
    "failure": (214, 39, 40), "best": (31, 95, 214), "marked": (255, 90, 0),
}


class RobotView:
    """The robot model, drawn from its URDF and posed by joint angles [rad]."""

    def __init__(self, server: Target, model: RobotModel, name: str = "/robot",
                 color: tuple[float, float, float, float] | None = None) -> None:
        """``color`` (RGBA 0-1) paints every link, e.g. a translucent ghost."""
        self.model = model
        self.urdf = ViserUrdf(server, Path(model.urdf_path), root_node_name=name,
                              mesh_color_override=color)
        viser_names = list(self.urdf.get_actuated_joint_names())
        missing = set(model.joint_names) - set(viser_names)
        if missing:
            raise ValueError(f"the drawn URDF lacks joints {sorted(missing)}")
        self._order = [model.joint_names.index(n) for n in viser_names]
        self.update_joints(model.home)

    def update_joints(self, q: np.ndarray) -> None:
        """Pose the drawing at joint angles ``q`` [rad] (the model's joint order)."""
        q = np.asarray(q, dtype=float)
        self.q = q
        self.urdf.update_cfg(q[self._order])

    def remove(self) -> None:
        with warnings.catch_warnings():  # viser warns for each child the root took along
            warnings.filterwarnings("ignore", message="Attempted to remove already removed")
            self.urdf.remove()


class TableView:
    """The table and what stands on it (bowls, plates), from a scene layout."""

    def __init__(self, server: Target, layout: SceneLayout, name: str = "/table"
                 ) -> None:
        thickness = 0.04
        self.handles: list = [server.scene.add_box(
            f"{name}/top", color=(205, 170, 125),
            dimensions=(layout.table_size[0], layout.table_size[1], thickness),
            position=(0.0, 0.0, layout.table_z - thickness / 2))]
        for obj in layout.objects:
            base = (obj.xy[0], obj.xy[1], layout.table_z + obj.height / 2)
            color = tuple(int(255 * c) for c in obj.color)
            key = obj.name.replace(" ", "_")
            if obj.kind == "plate":
                mesh = trimesh.creation.cylinder(radius=obj.radius, height=obj.height)
            else:  # a bowl: an open ring with a floor
                ring = trimesh.creation.annulus(r_min=obj.radius - 0.006, r_max=obj.radius,
                                                height=obj.height)
                floor = trimesh.creation.cylinder(radius=obj.radius - 0.006, height=0.006)
                floor.apply_translation((0, 0, -obj.height / 2 + 0.003))
                mesh = trimesh.util.concatenate([ring, floor])
            self.handles.append(server.scene.add_mesh_simple(
                f"{name}/{key}", mesh.vertices, mesh.faces, color=color, position=base))

    def remove(self) -> None:
        for handle in self.handles:
            handle.remove()
        self.handles = []


#: The most points of a path drawn: a browser draws every segment again at each frame (viser
#: renders on demand, and once a second besides), and with software WebGL 1,500-point
#: paths made an idle studio tab cost half a core; 160 points follow a 2 cm-resolution
#: scoop closely at the studio's zoom.
MAX_DRAWN_POINTS = 160


class PathView:
    """A tool-tip path (n, 3) [m] as a line, solid or dotted, coloured by its label;
    drawn through at most :data:`MAX_DRAWN_POINTS` of its points, the ends among them."""

    def __init__(self, server: Target, name: str, points: np.ndarray,
                 label: str = "pending", dotted: bool = False, thickness: float = 0.004) -> None:
        self.server, self.name, self.dotted, self.thickness = server, name, dotted, thickness
        self.label = label
        self.handle = None
        self.update_points(points)

    def drawn_points(self) -> np.ndarray:
        """The points the line goes through: all of them, or evenly spaced ones."""
        n = len(self.points)
        if n <= MAX_DRAWN_POINTS:
            return self.points
        return self.points[np.unique(np.linspace(0, n - 1, MAX_DRAWN_POINTS).round().astype(int))]

    def _segments(self) -> np.ndarray:
        drawn = self.drawn_points()
        seg = np.stack([drawn[:-1], drawn[1:]], axis=1)
        return seg[::2] if self.dotted else seg  # every other piece: a dotted line

    def _draw(self) -> None:
        if self.handle is not None:
            self.handle.remove()
        self.handle = self.server.scene.add_line_segments(
            self.name, self._segments(), PATH_COLORS[self.label], thickness=self.thickness)

    def update_points(self, points: np.ndarray) -> None:
        """Replace the path's points (n, 3) [m]."""
        points = np.asarray(points, dtype=np.float32)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
            raise ValueError(f"a path is (n >= 2, 3) points, got {points.shape}")
        self.points = points
        self._draw()

    def update_label(self, label: str) -> None:
        """Recolour by label: one of ``PATH_COLORS``."""
        if label not in PATH_COLORS:
            raise ValueError(f"unknown label {label!r}; choose one of: {', '.join(PATH_COLORS)}")
        self.label = label
        self._draw()

    def remove(self) -> None:
        if self.handle is not None:
            self.handle.remove()
            self.handle = None


#: Where the camera looks from, relative to what it frames: in front, to the right, above.
VIEW_DIRECTION = np.array([1.0, -0.8, 0.65]) / np.linalg.norm([1.0, -0.8, 0.65])


def framing(layout: SceneLayout, reach: float, fov_deg: float = 50.0
            ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A camera ``(position, look_at)`` [m] that frames an arm and what it works on.

    It frames the base, the arm standing at about half its reach [m] and the dishes of
    ``layout``, not the whole table: the sphere holding them fills a ``fov_deg`` view.
    """
    z = layout.table_z
    points = np.array([(0.0, 0.0, z), (0.0, 0.0, z + 0.5 * reach)]
                      + [(o.xy[0], o.xy[1], z + o.height) for o in layout.objects])
    center = (points.min(axis=0) + points.max(axis=0)) / 2
    radius = max(float(np.linalg.norm(points - center, axis=1).max()), 0.15)
    distance = 1.4 * radius / np.sin(np.radians(fov_deg) / 2)
    position = center + distance * VIEW_DIRECTION
    return tuple(float(v) for v in position), tuple(float(v) for v in center)  # type: ignore[return-value]


def tool_path(model: RobotModel, positions: np.ndarray) -> np.ndarray:
    """The spoon tip's positions (n, 3) [m] along a joint trajectory (n, dof) [rad] of
    ``model``'s arm (the tip the teacher, the check and feeding use)."""
    spoon = skill_robot(model.name)
    return np.array([spoon.fk(q)[:3, 3] for q in np.asarray(positions, dtype=float)])
