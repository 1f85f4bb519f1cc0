"""A skill version's motion, relative to its task frame, replayable where the food is.

A **joint** skill keeps the joints [rad] the arm moved at the taught place; there it
replays them exactly, with no inverse kinematics. Anywhere else its tool path,
expressed in the task frame, is carried to the new frame and followed by damped
least squares IK, each sample seeded from the one before (the first from the taught
joints), so the arm keeps the same posture family. A **pose** skill has only tool
poses in the task frame (a human fork recording, the built-in sample stroke); the
feeding loop follows them with its pose tracker.

The tool is the skill's utensil: every arm holds its spoon (``SKILL_UTENSIL``,
:mod:`forkful.robots.models.utensils`), so a UR5's skill is the path of its spoon's
tip, not of its flange, in the transfer, the simulation check and feeding alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from forkful.errors import ForkfulError
from forkful.robots.control.trajectory_player import PoseRecording
from forkful.robots.kinematics.dls import DLSIK
from forkful.robots.models.registry import skill_robot
from forkful.robots.transforms import matrix_to_pose, pose_to_matrix, wxyz_to_xyzw
from forkful.teaching.costs import roughness
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.task_frame import TaskFrame

IK_TOLERANCE = 1e-3  # [m or rad] a replayed pose may be this far off


class SkillReachError(ForkfulError):
    """The skill's tool path cannot be followed at the asked place (out of reach)."""


@dataclass(frozen=True, eq=False)
class SkillMotion:
    """``times`` (n,) [s] from 0; ``tool`` (n, 4, 4) poses in ``frame``; ``joints``
    (n, dof) [rad] at the taught place (None for a pose skill)."""

    robot: str
    frame: TaskFrame
    times: np.ndarray
    tool: np.ndarray
    joints: np.ndarray | None = None
    name: str = ""

    @classmethod
    def from_joints(cls, robot: str, frame: TaskFrame, times: np.ndarray, joints: np.ndarray,
                    name: str = "") -> SkillMotion:
        model = skill_robot(robot)
        q = np.asarray(joints, dtype=float)
        tool = frame.relative(np.array([model.fk(row) for row in q]))
        return cls(robot, frame, np.asarray(times, float), tool, q, name)

    @classmethod
    def from_poses(cls, robot: str, frame: TaskFrame, times: np.ndarray, poses: np.ndarray,
                   name: str = "") -> SkillMotion:
        """``poses`` (n, 7) ``[x, y, z, qw, qx, qy, qz]`` in the task frame."""
        p = np.asarray(poses, dtype=float)
        return cls(robot, frame, np.asarray(times, float), pose_to_matrix(p[:, :3], p[:, 3:]),
                   None, name)

    @property
    def kind(self) -> str:
        return "pose" if self.joints is None else "joint"

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def samples(self) -> np.ndarray:
        """What the store keeps: the joints, or the (n, 7) poses of a pose skill."""
        if self.joints is not None:
            return self.joints
        position, quaternion = matrix_to_pose(self.tool)
        return np.column_stack([position, quaternion])

    @property
    def roughness(self) -> float:
        """Of the joints [rad²/s³], or of a pose skill's tool path [m²/s³]."""
        return roughness(self.times, self.joints if self.joints is not None
                         else self.tip_in_frame())

    def tip_in_frame(self) -> np.ndarray:
        """The tool's path (n, 3) [m] in the task frame."""
        return self.tool[:, :3, 3].copy()

    def base_path(self) -> PoseTrajectory:
        """The tool's poses in the robot's base frame (its spoon tip's), as the transfer
        and workspace maps take a path."""
        position, quaternion = matrix_to_pose(self.frame.matrix() @ self.tool)
        return PoseTrajectory(times=self.times, positions=position, quaternions=quaternion,
                              robot=self.robot, name=self.name)

    def recording(self) -> PoseRecording:
        """The tool poses in the task frame, for the pose tracker's player."""
        _, quaternion = matrix_to_pose(self.tool)
        return PoseRecording(self.times, self.tip_in_frame(),
                             Rotation.from_quat(wxyz_to_xyzw(quaternion)), name=self.name)

    def joints_at(self, frame: TaskFrame | None = None) -> np.ndarray:
        """Joints (n, dof) [rad] making the motion relative to ``frame`` (default: the
        taught one, replayed as taught). SkillReachError where IK cannot follow."""
        if self.joints is None:
            raise ForkfulError("a pose skill has no joints; follow its tool poses instead")
        if frame is None or frame.same_as(self.frame):
            return self.joints.copy()
        model = skill_robot(self.robot)
        ik = DLSIK(model, tolerance=1e-6, max_iterations=200)
        targets = frame.matrix() @ self.tool
        out = np.empty_like(self.joints)
        seed = self.joints[0]
        for k, T in enumerate(targets):
            result = ik.solve(T, seed)
            if result.error > IK_TOLERANCE:
                at = np.round(T[:3, 3], 3).tolist()
                raise SkillReachError(
                    f"{self.robot} cannot follow the skill at t = {self.times[k]:.2f} s "
                    f"(tool at {at} m, {result.error * 1000:.1f} mm or mrad off)")
            out[k] = seed = result.q
        return out
