"""Damped-least-squares inverse kinematics in Pinocchio, for any of Forkful's arms.

Solves ``fk(q) = T_base_tool`` from a seed, stepping along
Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e with e the tool's 6-D pose error (log map, local frame),
clipped to the joint limits after every step. A solve from the previous waypoint's
answer converges in a few steps, which is what following a path needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from forkful.robots.models.robot_model import RobotModel


@dataclass(frozen=True)
class IKResult:
    """``q`` [rad], whether it converged, the remaining error [m or rad], iterations."""

    q: np.ndarray
    converged: bool
    error: float
    iterations: int


class DLSIK:
    """Damped least squares on one robot's tool frame."""

    def __init__(self, robot: RobotModel, damping: float = 1e-3, tolerance: float = 1e-6,
                 max_iterations: int = 100, max_step: float = 0.5) -> None:
        self.robot = robot
        self.damping = damping  # [-] λ, damping of the pseudo-inverse
        self.tolerance = tolerance  # [m, rad] on the pose error norm
        self.max_iterations = max_iterations
        self.max_step = max_step  # [rad] largest joint change per iteration
        self._frame = robot.model.getFrameId(robot.tool_frame)

    def solve(self, T_target: np.ndarray, seed: np.ndarray) -> IKResult:
        """The configuration nearest ``seed`` (by descent) with ``fk(q) = T_target``."""
        model, data = self.robot.model, self.robot.data
        target = pin.SE3(np.asarray(T_target, dtype=float))
        q = self.robot.clip(seed)
        eye = np.eye(6)
        err_norm = np.inf
        for it in range(1, self.max_iterations + 1):
            pin.framesForwardKinematics(model, data, q)
            current = data.oMf[self._frame]
            err = pin.log6(current.actInv(target)).vector  # in the tool frame
            err_norm = float(np.linalg.norm(err))
            if err_norm < self.tolerance:
                return IKResult(q, True, err_norm, it)
            J = pin.computeFrameJacobian(model, data, q, self._frame, pin.ReferenceFrame.LOCAL)
            dq = J.T @ np.linalg.solve(J @ J.T + self.damping**2 * eye, err)
            scale = np.max(np.abs(dq)) / self.max_step
            if scale > 1.0:
                dq /= scale
            q = self.robot.clip(q + dq)
        return IKResult(q, False, err_norm, self.max_iterations)
