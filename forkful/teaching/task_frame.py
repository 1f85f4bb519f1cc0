"""The task frame: the pose of the food, bowl or plate a motion acts on.

A skill's motion is stored relative to its task frame, so the same scoop can be made
wherever the food is. A frame is a position [m] and a wxyz quaternion in the robot's
base frame, and travels as seven numbers ``[x, y, z, qw, qx, qy, qz]``.

Where nobody says where the food was, :meth:`TaskFrame.under_deepest_point` puts it
where the demonstration went deepest: the frame's origin lies ``bottom`` [m] under
the tool's lowest point, level, so the recorded scoop dips into food laid there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forkful.errors import TrajectoryError
from forkful.robots.models.registry import skill_robot
from forkful.robots.transforms import matrix_to_pose, pose_to_matrix

#: How far above the plate the deepest point of a scoop passes [m] (the spoon's bowl
#: bottom just clear of the plate), as in :func:`forkful.robots.simulation.food.scoop_stroke`.
SCOOP_BOTTOM = 0.004


@dataclass(frozen=True, eq=False)
class TaskFrame:
    """``position`` (3,) [m] and ``quaternion`` (4,) wxyz, in the robot's base frame."""

    position: np.ndarray
    quaternion: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=float).reshape(-1)
        q = np.asarray(self.quaternion, dtype=float).reshape(-1)
        if p.shape != (3,) or q.shape != (4,) or not (np.all(np.isfinite(p))
                                                       and np.all(np.isfinite(q))):
            raise TrajectoryError("a task frame is [x, y, z, qw, qx, qy, qz]: 7 finite numbers")
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > 1e-2:
            raise TrajectoryError(f"the task frame's quaternion has norm {norm:.4g}; "
                                  "a rotation needs 1")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quaternion", q / norm)

    @classmethod
    def from_list(cls, values: list[float] | np.ndarray) -> TaskFrame:
        v = np.asarray(values, dtype=float).reshape(-1)
        if v.shape != (7,):
            raise TrajectoryError(f"a task frame is 7 numbers [x, y, z, qw, qx, qy, qz], "
                                  f"got {v.size}")
        return cls(v[:3], v[3:])

    @classmethod
    def at(cls, x: float, y: float, z: float) -> TaskFrame:
        """A level frame at (x, y, z) [m]."""
        return cls(np.array([x, y, z]), np.array([1.0, 0.0, 0.0, 0.0]))

    @classmethod
    def from_matrix(cls, T: np.ndarray) -> TaskFrame:
        position, quaternion = matrix_to_pose(T)
        return cls(position, quaternion)

    @classmethod
    def under_deepest_point(cls, tool_positions: np.ndarray,
                            bottom: float = SCOOP_BOTTOM) -> TaskFrame:
        """Level, ``bottom`` [m] under the lowest of ``tool_positions`` (n, 3) [m]."""
        p = np.asarray(tool_positions, dtype=float)
        low = p[int(np.argmin(p[:, 2]))]
        return cls.at(float(low[0]), float(low[1]), float(low[2] - bottom))

    @classmethod
    def of_joints(cls, robot: str, joints: np.ndarray) -> TaskFrame:
        """The default frame of ``robot``'s joint motion (n, dof) [rad]: under its tool's
        deepest point."""
        model = skill_robot(robot)
        return cls.under_deepest_point(np.array([model.fk(q)[:3, 3] for q in joints]))

    def to_list(self) -> list[float]:
        return [*map(float, self.position), *map(float, self.quaternion)]

    def matrix(self) -> np.ndarray:
        """``T_base_frame`` (4x4)."""
        return pose_to_matrix(self.position, self.quaternion)

    def relative(self, T_base: np.ndarray) -> np.ndarray:
        """Poses ``T_base_x`` (..., 4, 4) expressed in this frame: ``T_frame_x``."""
        return np.linalg.inv(self.matrix()) @ np.asarray(T_base, dtype=float)

    def points_in(self, points: np.ndarray) -> np.ndarray:
        """Base-frame points (n, 3) [m] in this frame's coordinates."""
        T = np.linalg.inv(self.matrix())
        return np.asarray(points, dtype=float) @ T[:3, :3].T + T[:3, 3]

    def shifted(self, offset: np.ndarray) -> TaskFrame:
        """The same frame moved by ``offset`` (3,) [m] along its own axes."""
        T = self.matrix()
        T[:3, 3] = T[:3, 3] + T[:3, :3] @ np.asarray(offset, dtype=float)
        return TaskFrame.from_matrix(T)

    def same_as(self, other: TaskFrame, tolerance: float = 1e-9) -> bool:
        return bool(np.allclose(self.matrix(), other.matrix(), atol=tolerance))
