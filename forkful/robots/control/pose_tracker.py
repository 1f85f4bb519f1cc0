"""The gradient-based pose tracker of thesis §3.1.3 and appendix A.6.

Each cycle moves the tool one small step toward the current target pose: at most
``translation_step`` [m] and ``rotation_step`` [rad] away from where it is. It solves

    [J_c; J_r] Δq = [Δc; Δr]                                     (thesis eq. 3.1)

by damped least squares, Δq = Aᵀ (A Aᵀ + λ² I)⁻¹ b, which penalises large joint moves
and stays finite near singularities. Joints that would leave their limits are
locked and the step is solved again without them, so the limits always hold.

With ``cylindrical=True`` the translation is planned in (r, θ, z) about the base's
z axis (eq. A.1): the step is Δcyl = (Δr, r Δθ, Δz), and J_cyl J_c maps joint changes
into it. The straight line in (r, θ, z) keeps the tool at least as far from the base
as the nearer end point, where joint limits would trap a Cartesian straight line.

The target may change at every cycle (a moving mouth is tracked without replanning).
When the error stops shrinking while the target stands still, the tracker says it is
stuck and why (a joint at its limit, or a local minimum). It then holds still until
the target moves. It does not spin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from forkful.robots.models.robot_model import RobotModel


@dataclass(frozen=True)
class TrackerConfig:
    translation_step: float = 0.005  # [m] largest tool move per cycle
    rotation_step: float = 0.03  # [rad] largest tool rotation per cycle
    damping: float = 0.01  # [-] λ of the damped least squares
    rotation_weight: float = 1.0  # [-] weight of the rotation rows (< 1 favours position)
    cylindrical: bool = False  # plan the translation in (r, θ, z) about the base axis
    position_tolerance: float = 0.001  # [m] "reached" when closer than this ...
    rotation_tolerance: float = 0.01  # [rad] ... and turned less than this
    stall_cycles: int = 60  # cycles over which the error must shrink ...
    stall_progress: float = 1e-4  # [m] ... by at least this, or it is stuck
    limit_margin: float = 1e-3  # [rad] a joint this close to a limit counts as "at" it


@dataclass(frozen=True)
class TrackerStep:
    """One cycle's result: the new joints [rad] and how far the tool still is."""

    q: np.ndarray
    status: str  # moving | reached | stuck
    position_error: float  # [m]
    rotation_error: float  # [rad]
    reason: str = ""  # why it is stuck


class PoseTracker:
    """Steps one arm's tool toward a target pose ``T_base_tool`` (4x4, metres)."""

    def __init__(self, model: RobotModel, config: TrackerConfig | None = None) -> None:
        self.model, self.config = model, config or TrackerConfig()
        self._pin, self._data = model.model, model.model.createData()
        self._frame = model.model.getFrameId(model.tool_frame)
        self._history: list[float] = []
        self._targets: list[np.ndarray] = []
        self._stuck_target: np.ndarray | None = None
        self._stuck_reason = ""

    def reset(self) -> None:
        """Forget progress history (e.g. after a stop)."""
        self._history, self._targets = [], []
        self._stuck_target, self._stuck_reason = None, ""

    def _jacobian_and_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        J = pin.computeFrameJacobian(self._pin, self._data, q, self._frame,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        T = pin.updateFramePlacement(self._pin, self._data, self._frame)
        return J, T.translation, T.rotation

    def _translation_rows(self, J: np.ndarray, p: np.ndarray, p_target: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
        """The step's translation rows of A and b, Cartesian or cylindrical."""
        c = self.config
        if not c.cylindrical:
            delta = p_target - p
        else:
            r = max(float(np.hypot(p[0], p[1])), 1e-6)
            r_t = float(np.hypot(p_target[0], p_target[1]))
            dtheta = float(np.angle(np.exp(1j * (np.arctan2(p_target[1], p_target[0])
                                                  - np.arctan2(p[1], p[0])))))
            delta = np.array([r_t - r, r * dtheta, p_target[2] - p[2]])
            c_, s_ = p[0] / r, p[1] / r
            J_cyl = np.array([[c_, s_, 0.0], [-s_, c_, 0.0], [0.0, 0.0, 1.0]])  # metric rows
            J = np.vstack([J_cyl @ J[:3], J[3:]])
        norm = float(np.linalg.norm(delta))
        if norm > c.translation_step:
            delta = delta * (c.translation_step / norm)
        return J[:3], delta

    def step(self, q: np.ndarray, T_target: np.ndarray) -> TrackerStep:
        """One cycle from joints ``q`` [rad] toward ``T_target``; returns the new joints."""
        c, m = self.config, self.model
        q = np.asarray(q, dtype=float)
        J, p, R = self._jacobian_and_pose(q)
        p_t, R_t = T_target[:3, 3], T_target[:3, :3]
        rot = pin.log3(R_t @ R.T)  # world-frame angle-axis from here to the target
        pos_err, rot_err = float(np.linalg.norm(p_t - p)), float(np.linalg.norm(rot))
        if pos_err < c.position_tolerance and rot_err < c.rotation_tolerance:
            self._history.clear()
            self._targets.clear()
            return TrackerStep(q.copy(), "reached", pos_err, rot_err)
        if self._stuck_target is not None:
            if np.abs(T_target - self._stuck_target).max() < c.position_tolerance:
                return TrackerStep(q.copy(), "stuck", pos_err, rot_err, self._stuck_reason)
            self.reset()  # the target moved: try again
        Jt, dt = self._translation_rows(J, p, p_t)
        if rot_err > c.rotation_step:
            rot = rot * (c.rotation_step / rot_err)
        A = np.vstack([Jt, c.rotation_weight * J[3:]])
        b = np.concatenate([dt, c.rotation_weight * rot])
        free = np.ones(m.dof, dtype=bool)
        dq = np.zeros(m.dof)
        for _ in range(m.dof):  # lock joints that would leave their limits, re-solve
            Af = A[:, free]
            dq_free = Af.T @ np.linalg.solve(Af @ Af.T + c.damping**2 * np.eye(6), b)
            dq[:] = 0.0
            dq[free] = dq_free
            q_new = q + dq
            over = free & ((q_new < m.lower) | (q_new > m.upper))
            if not over.any():
                break
            free &= ~over
            if not free.any():
                break
        q_new = self._bounded(q, np.clip(q + dq, m.lower, m.upper) - q, p, R)
        return self._progress(q_new, pos_err, rot_err, T_target)

    def _bounded(self, q: np.ndarray, dq: np.ndarray, p: np.ndarray, R: np.ndarray
                 ) -> np.ndarray:
        """``q + dq``, halved until the tool really moves within the step sizes.

        The Jacobian is a linearisation: near a singularity a small Cartesian step can
        need a large joint step that overshoots. Checking with FK keeps the promise.
        """
        c = self.config
        for _ in range(6):
            T = pin.SE3(self._pin_fk(q + dq))
            moved = float(np.linalg.norm(T.translation - p))
            turned = float(np.linalg.norm(pin.log3(T.rotation @ R.T)))
            if moved <= 1.02 * c.translation_step and turned <= 1.02 * c.rotation_step:
                break
            dq = dq / 2
        return q + dq

    def _pin_fk(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self._pin, self._data, q)
        return pin.updateFramePlacement(self._pin, self._data, self._frame).homogeneous

    def _progress(self, q_new: np.ndarray, pos_err: float, rot_err: float,
                  T_target: np.ndarray) -> TrackerStep:
        """Keep the error history; declare "stuck" when it stopped shrinking."""
        c, m = self.config, self.model
        error = pos_err + 0.1 * rot_err  # [m], 0.1 m per radian
        self._history.append(error)
        self._targets.append(T_target[:3, 3].copy())
        if len(self._history) > c.stall_cycles:
            self._history.pop(0)
            self._targets.pop(0)
            target_moved = float(np.linalg.norm(self._targets[-1] - self._targets[0]))
            # A target on the move (a mouth) keeps a steady lag: that is tracking, not stuck.
            if (self._history[0] - min(self._history) < c.stall_progress
                    and target_moved < c.stall_progress):
                at_limit = [name for name, qi, lo, hi in zip(
                    m.joint_names, q_new, m.lower, m.upper, strict=True)
                    if qi - lo < c.limit_margin or hi - qi < c.limit_margin]
                where = f"{pos_err * 100:.1f} cm and {np.degrees(rot_err):.0f}° from the target"
                self._stuck_reason = (
                    f"stuck: {', '.join(at_limit)} at {'its' if len(at_limit) == 1 else 'their'}"
                    f" limit, {where}" if at_limit else
                    f"stuck in a local minimum: no progress in {c.stall_cycles} steps, {where}")
                self._stuck_target = T_target.copy()
                return TrackerStep(q_new, "stuck", pos_err, rot_err, self._stuck_reason)
        return TrackerStep(q_new, "moving", pos_err, rot_err)

    def track(self, q: np.ndarray, T_target: np.ndarray, max_cycles: int = 2000
              ) -> tuple[np.ndarray, TrackerStep]:
        """Step until reached or stuck (or ``max_cycles``); returns joints and last step."""
        result = TrackerStep(np.asarray(q, dtype=float), "moving", np.inf, np.inf)
        for _ in range(max_cycles):
            result = self.step(result.q, T_target)
            if result.status != "moving":
                break
        return result.q, result
