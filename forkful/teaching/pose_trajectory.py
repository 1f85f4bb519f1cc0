"""Task-space tool trajectories: timed positions [m] plus orientations (wxyz quaternions).

Recorded spoon and fork poses (``*_poses.txt``), uploaded Cartesian paths and the
input of cross-robot transfer are :class:`PoseTrajectory` objects. Quaternions are
stored wxyz (``docs/conventions.md``) and normalised; a quaternion whose norm is far
from 1 is rejected rather than silently rescaled.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from forkful.errors import TrajectoryError
from forkful.robots.models.registry import robot_spec
from forkful.robots.transforms import matrix_to_pose, pose_to_matrix
from forkful.teaching.trajectory import (
    Source,
    Trajectory,
    parse_source,
    validate_times,
    validate_values,
)

#: How far from 1 a quaternion's norm may be before it is an error (rounding in files).
QUAT_NORM_TOLERANCE = 1e-2


@dataclass(frozen=True, eq=False)
class PoseTrajectory:
    """Timed poses of a tool frame: ``T_base_tool`` at each time.

    ``times`` (n,) [s]; ``positions`` (n, 3) [m]; ``quaternions`` (n, 4) wxyz;
    ``frame`` the tool frame's name; ``robot`` whose base the poses are in (or None).
    """

    times: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    frame: str = "tool"
    robot: str | None = None
    source: Source = Source.UPLOAD
    name: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        times = validate_times(self.times)
        positions = validate_values(self.positions, times.size, "positions")
        if positions.shape[1] != 3:
            raise TrajectoryError(f"positions need 3 columns (x, y, z), got {positions.shape[1]}")
        quats = np.array(validate_values(self.quaternions, times.size, "quaternions"))
        if quats.shape[1] != 4:
            raise TrajectoryError(f"quaternions need 4 columns (w, x, y, z), got {quats.shape[1]}")
        norms = np.linalg.norm(quats, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > QUAT_NORM_TOLERANCE)
        if bad.size:
            i = int(bad[0])
            raise TrajectoryError(f"quaternions[{i}] has norm {norms[i]:.4g}; a rotation needs 1")
        quats /= norms[:, None]
        quats.flags.writeable = False
        if self.robot is not None:
            robot_spec(self.robot)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "quaternions", quats)
        object.__setattr__(self, "source", parse_source(self.source))

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.times.size)

    def matrices(self) -> np.ndarray:
        """``T_base_tool`` for every sample, (n, 4, 4)."""
        return pose_to_matrix(self.positions, self.quaternions)

    @classmethod
    def from_matrices(cls, times: Any, matrices: np.ndarray, **kwargs: Any) -> PoseTrajectory:
        """Build from (n, 4, 4) transforms ``T_base_tool``."""
        positions, quats = matrix_to_pose(np.asarray(matrices, dtype=float))
        return cls(times=times, positions=positions, quaternions=quats, **kwargs)

    def position_trajectory(self) -> Trajectory:
        """The tool position alone, as a task-space :class:`Trajectory` (x, y, z) [m]."""
        return Trajectory(self.times, self.positions, ("x", "y", "z"), robot=self.robot,
                          source=self.source, space="task", name=self.name)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (``kind: pose_trajectory``)."""
        return {
            "kind": "pose_trajectory",
            "name": self.name,
            "robot": self.robot,
            "frame": self.frame,
            "source": self.source.value,
            "times": self.times.tolist(),
            "positions": self.positions.tolist(),
            "quaternions_wxyz": self.quaternions.tolist(),
            "meta": self.meta,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PoseTrajectory:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict):
            raise TrajectoryError("a pose trajectory must be a JSON object")
        missing = [k for k in ("times", "positions", "quaternions_wxyz") if k not in data]
        if missing:
            raise TrajectoryError(f"pose trajectory is missing {', '.join(missing)}")
        return cls(
            times=data["times"], positions=data["positions"],
            quaternions=data["quaternions_wxyz"], frame=str(data.get("frame", "tool")),
            robot=data.get("robot"), source=data.get("source", Source.UPLOAD),
            name=str(data.get("name", "")), meta=dict(data.get("meta") or {}),
        )
