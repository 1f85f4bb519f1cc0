"""Collision checks of an arm against itself, the table it stands on and a cutting board.

Uses coal through Pinocchio (``buildGeomFromUrdf``) with every mesh replaced by its
convex hull. That takes about 10-20 µs per configuration, against 65-110 µs for the
same set of checks in PyBullet (see ``shared/reference/robots.md``). It matters when a
workspace map checks millions of configurations. PyBullet also collides meshes as
convex hulls, so the two agree on what touches.

- Self-collision: every pair of links, except links joined directly and the pairs the
  arm's allowed-collision matrix disables (:mod:`forkful.robots.models.collision_matrix`).
- The table: a slab whose top is the plane z = ``table_z`` of the base frame. It is
  not checked against the links bolted to it (those within ``mounted_links``).
- The board: a box on the table under the food, moved with :meth:`place_board`.
  The utensil touches the food on purpose, so only the arm's links are checked
  against the board, not the tool frame's link.
- A tool (:class:`ToolBox`, an arm's fork or spoon): a box fixed to the tool frame, checked
  against the table, the board and every link not on the tool's joint or the one
  before it. Its last ``free_tip`` metres (the prongs, which go into the food) are
  left out of it.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from forkful.robots.models.collision_matrix import collision_geometry, srdf_path
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.models.utensils import ToolBox

__all__ = ["Board", "CollisionChecker", "ToolBox"]


@dataclass(frozen=True)
class Board:
    """A cutting board on the table: size (x, y, thickness) [m]."""

    size: tuple[float, float, float] = (0.30, 0.30, 0.02)


class CollisionChecker:
    """Answers "does configuration q touch anything?" for one robot and scene."""

    def __init__(self, robot: RobotModel, table_z: float = 0.0, board: Board | None = None,
                 srdf: Path | None = None, mounted_links: int = 1, scene: bool = True,
                 tool: ToolBox | None = None) -> None:
        """``scene=False`` checks the arm against itself only (a recording's own place,
        whose table is not known). ``tool``: a tool box on the tool frame."""
        self.robot = robot
        geom = collision_geometry(robot)  # meshes as convex hulls (what PyBullet collides)
        robot_ids = list(range(len(geom.geometryObjects)))
        self.table_id = geom.addGeometryObject(pin.GeometryObject(
            "table", 0, pin.SE3(np.eye(3), np.array([0.0, 0.0, table_z - 0.05])),
            coal.Box(4.0, 4.0, 0.1)))
        self.board = board or Board()
        self.table_z = table_z
        self.board_id = geom.addGeometryObject(pin.GeometryObject(
            "board", 0, pin.SE3.Identity(), coal.Box(*self.board.size)))
        parents = robot.model.parents
        tool_joint = robot.model.frames[robot.model.getFrameId(robot.tool_frame)].parentJoint

        def related(a: int, b: int) -> bool:
            return a == b or parents[a] == b or parents[b] == a

        for i in robot_ids:
            ji = geom.geometryObjects[i].parentJoint
            for j in robot_ids[i + 1:]:
                if not related(ji, geom.geometryObjects[j].parentJoint):
                    geom.addCollisionPair(pin.CollisionPair(i, j))
            if scene and ji > mounted_links:
                geom.addCollisionPair(pin.CollisionPair(i, self.table_id))
            if scene and ji > mounted_links and ji != tool_joint:
                geom.addCollisionPair(pin.CollisionPair(i, self.board_id))
        srdf = srdf if srdf is not None else srdf_path(robot)  # the arm's own matrix
        if srdf.is_file():
            pin.removeCollisionPairs(robot.model, geom, str(srdf))
        if tool is not None:  # after the SRDF, which does not know it
            frame = robot.model.frames[robot.model.getFrameId(robot.tool_frame)]
            T_box, size = tool.placement()
            T = frame.placement.homogeneous @ T_box
            tool_id = geom.addGeometryObject(pin.GeometryObject(
                "tool", tool_joint, pin.SE3(T[:3, :3], T[:3, 3]), coal.Box(*size)))
            for i in robot_ids:
                if not related(tool_joint, geom.geometryObjects[i].parentJoint):
                    geom.addCollisionPair(pin.CollisionPair(i, tool_id))
            if scene:
                geom.addCollisionPair(pin.CollisionPair(tool_id, self.table_id))
                geom.addCollisionPair(pin.CollisionPair(tool_id, self.board_id))
        self.geom = geom
        self.data = robot.model.createData()
        self.geom_data = self._geometry_data()
        # The same pairs behind an AABB tree: pairs whose boxes are apart cost nothing.
        self._broad = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            robot.model, geom, self.geom_data)
        self._board_xy = (np.nan, np.nan)
        self.pair_names = [(geom.geometryObjects[p.first].name,
                            geom.geometryObjects[p.second].name)
                           for p in geom.collisionPairs]
        self.place_board(np.array([10.0, 10.0]))  # out of the way until placed

    def place_board(self, xy: Sequence[float]) -> None:
        """Centre the board at (x, y) [m] on the table."""
        if (float(xy[0]), float(xy[1])) == self._board_xy:
            return
        z = self.table_z + self.board.size[2] / 2
        self.geom.geometryObjects[self.board_id].placement = pin.SE3(
            np.eye(3), np.array([float(xy[0]), float(xy[1]), z]))
        self._board_xy = (float(xy[0]), float(xy[1]))

    def _geometry_data(self) -> pin.GeometryData:
        """Fresh GeometryData whose GJK starts from its default guess every call.

        By default each pair warm-starts GJK from the last query's separating vector;
        after a query where a pair was apart, that missed the same pair overlapping
        1 cm in the next (the fork in the board). Every answer must stand alone."""
        data = pin.GeometryData(self.geom)
        with warnings.catch_warnings():  # coal deprecates the switch, yet still obeys it
            warnings.simplefilter("ignore", DeprecationWarning)
            for request in data.collisionRequests:
                request.enable_cached_gjk_guess = False
                request.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
        return data

    @property
    def board_top(self) -> float:
        """Height of the board's top face [m]."""
        return self.table_z + self.board.size[2]

    def collides(self, q: np.ndarray) -> bool:
        """Whether q touches anything: the pairs of :meth:`check`, through the AABB tree
        (about half the time of checking every pair on a free configuration)."""
        pin.updateGeometryPlacements(self.robot.model, self.data, self.geom, self.geom_data,
                                     np.asarray(q, dtype=float))
        self._broad.update(False)
        return bool(pin.computeCollisions(self._broad, True))

    def check(self, q: np.ndarray) -> str | None:
        """None when q is free; else a reason: ``self_collision:a/b``, ``table:a``, ``board:a``."""
        if not self.collides(q):
            return None
        if not pin.computeCollisions(self.robot.model, self.data, self.geom, self.geom_data,
                                     np.asarray(q, dtype=float), True):
            return None
        for k, result in enumerate(self.geom_data.collisionResults):
            if result.isCollision():
                a, b = self.pair_names[k]
                if "table" in (a, b):
                    return f"table:{a if b == 'table' else b}"
                if "board" in (a, b):
                    return f"board:{a if b == 'board' else b}"
                return f"self_collision:{a}/{b}"
        return "collision"  # pragma: no cover

    def any_collision(self, path: np.ndarray, hot: tuple[int, ...] = ()
                      ) -> tuple[int, str] | None:
        """A waypoint of ``path`` (n, dof) that collides, or None when every one is free.

        Checks the ``hot`` waypoints first (where a collision is likely: the pick, where
        the tool meets the board), then coarse to fine (every 16th, 8th, ..., each), so
        a colliding path is usually found in a few checks; a free one costs n checks."""
        for i in check_order(len(path), hot):
            reason = self.check(path[i])
            if reason is not None:
                return int(i), reason
        return None

    def first_collision(self, path: np.ndarray, stride: int = 1) -> tuple[int, str] | None:
        """The first waypoint of ``path`` (n, dof) that collides, checked every ``stride``."""
        for i in range(0, len(path), stride):
            reason = self.check(path[i])
            if reason is not None:
                return i, reason
        if stride > 1 and (len(path) - 1) % stride:
            reason = self.check(path[-1])
            if reason is not None:
                return len(path) - 1, reason
        return None


@lru_cache(maxsize=64)
def check_order(n: int, hot: tuple[int, ...] = ()) -> np.ndarray:
    """The indices 0..n-1, ``hot`` ones first, then the ends, then coarse to fine."""
    order, seen = [], np.zeros(n, dtype=bool)
    stride = 1 << max(0, (n - 1).bit_length() - 1)
    for i in [*hot, 0, n - 1]:
        if 0 <= i < n and not seen[i]:
            order.append(i)
            seen[i] = True
    while stride >= 1:
        for i in range(0, n, stride):
            if not seen[i]:
                order.append(i)
                seen[i] = True
        stride //= 2
    out = np.array(order, dtype=np.int64)
    out.flags.writeable = False
    return out
