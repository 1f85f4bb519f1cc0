"""A robot arm's kinematics, in Pinocchio: limits, forward kinematics and the tool Jacobian.

Frames follow ``docs/conventions.md``: ``fk(q)`` is ``T_base_tool``, the pose of the
tool frame in the model's root (base) frame as a 4x4 array, +z up, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from forkful.errors import RobotModelError


@dataclass(frozen=True)
class RobotSpec:
    """What the registry knows of one robot before its model is built."""

    name: str
    description: str
    urdf_path: Path
    tool_frame: str
    home: tuple[float, ...]
    #: Joint acceleration limits [rad/s^2]; where the vendor gives none, a stated default.
    acceleration_limits: tuple[float, ...]
    #: Folders PyBullet searches for ``package://`` meshes.
    mesh_search_paths: tuple[Path, ...] = field(default_factory=tuple)


class RobotModel:
    """Kinematics of one arm (one Pinocchio ``Model`` and its own ``Data``; not thread-safe).

    Attributes: ``name``, ``joint_names``, ``lower`` / ``upper`` [rad],
    ``velocity_limits`` [rad/s], ``acceleration_limits`` [rad/s^2], ``urdf_path``,
    ``tool_frame``, ``home`` [rad] and ``utensil`` (the utensil whose tip the tool frame
    is, when the model was loaded with one: ``"spoon"``, ``"fork"``, or None).
    """

    def __init__(self, spec: RobotSpec, model: pin.Model, utensil: str | None = None) -> None:
        self.spec = spec
        self.utensil = utensil
        self.name = spec.name
        self.urdf_path = spec.urdf_path
        self.tool_frame = spec.tool_frame
        self.model = model
        self.data = model.createData()
        if model.nq != model.nv:
            raise RobotModelError(f"{spec.name}: every joint must have one coordinate")
        self.joint_names: list[str] = [str(n) for n in model.names[1:]]
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.velocity_limits = np.array(model.velocityLimit, dtype=float)
        self.acceleration_limits = np.asarray(spec.acceleration_limits, dtype=float)
        self.home = np.asarray(spec.home, dtype=float)
        if not model.existFrame(spec.tool_frame):
            raise RobotModelError(f"{spec.name}: no frame {spec.tool_frame!r} in {spec.urdf_path}")
        self._tool_id = model.getFrameId(spec.tool_frame)
        for what, arr in (("acceleration_limits", self.acceleration_limits), ("home", self.home)):
            if arr.shape != (self.dof,):
                raise RobotModelError(f"{spec.name}: {what} needs {self.dof} values")
        if not self.within_limits(self.home):
            raise RobotModelError(f"{spec.name}: home configuration outside the joint limits")

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self.model.nq)

    @property
    def reach(self) -> float:
        """An upper bound [m] on the tool's distance from the base origin: the chain's
        joint offsets and the tool offset laid end to end."""
        joints = sum(float(np.linalg.norm(p.translation))
                     for p in self.model.jointPlacements[1:])
        return joints + float(np.linalg.norm(self.model.frames[self._tool_id].placement
                                             .translation))

    def _q(self, q: np.ndarray | list[float]) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.dof,):
            raise RobotModelError(
                f"{self.name} takes {self.dof} joint values ({', '.join(self.joint_names)}), "
                f"got shape {q.shape}"
            )
        return q

    def frame_pose(self, q: np.ndarray | list[float], frame: str) -> np.ndarray:
        """``T_base_frame`` (4x4) of any frame of the model at joint angles ``q`` [rad]."""
        if not self.model.existFrame(frame):
            names = [f.name for f in self.model.frames]
            raise RobotModelError(f"{self.name}: no frame {frame!r}; frames: {', '.join(names)}")
        q = self._q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.model.getFrameId(frame)].homogeneous.copy()

    def fk(self, q: np.ndarray | list[float]) -> np.ndarray:
        """``T_base_tool`` (4x4, metres) at joint angles ``q`` [rad]."""
        q = self._q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self._tool_id].homogeneous.copy()

    def jacobian(self, q: np.ndarray | list[float]) -> np.ndarray:
        """Tool Jacobian (6 x dof): rows are linear [m/s] then angular [rad/s] velocity of the
        tool origin, both expressed in the base frame (Pinocchio LOCAL_WORLD_ALIGNED)."""
        q = self._q(q)
        return pin.computeFrameJacobian(
            self.model, self.data, q, self._tool_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).copy()

    def within_limits(self, q: np.ndarray | list[float], tol: float = 0.0) -> bool:
        """Whether ``q`` [rad] lies inside the joint limits (widened by ``tol`` [rad])."""
        q = self._q(q)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def clip(self, q: np.ndarray | list[float]) -> np.ndarray:
        """``q`` [rad] clipped into the joint limits."""
        return np.clip(self._q(q), self.lower, self.upper)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly random configuration inside the joint limits [rad]."""
        return rng.uniform(self.lower, self.upper)

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, dof={self.dof}, tool={self.tool_frame!r})"
