"""Compiled kinematics of a serial revolute arm, and batched damped-least-squares IK.

For the arms whose wrist axes do not meet (the MICO's 60° wrist, the Niryo One's
offsets) or that have five joints (Pepper's arm), there is no closed form. Here the
chain is read once from the Pinocchio model (each joint's fixed placement and axis, and
the tool frame), and forward kinematics, the Jacobian and Levenberg-Marquardt steps
run compiled, many poses per call.

- Step: Δq = (JᵀJ + λ²I)⁻¹ Jᵀ e, with e the pose error in the base frame (position [m],
  rotation vector [rad]) and λ² = ‖e‖² + 10⁻⁹ (error-adaptive damping: robust far from
  a solution, Gauss-Newton near it). Steps are capped at ``max_step`` [rad] and the
  result clipped to the joint limits.
- Five joints: the tool's roll about its own +x axis (the utensil) is left free, so e
  keeps only the rotation that turns the tool's x axis onto the target's.
- Converged when ‖e‖ < ``tolerance`` (10⁻⁶, as :class:`~forkful.robots.kinematics.dls.DLSIK`).

:class:`Chain` checks itself against Pinocchio's forward kinematics when it is built.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from forkful.errors import RobotModelError
from forkful.robots.models.robot_model import RobotModel

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class Chain:
    """A serial revolute arm: joint placements (n, 4, 4) in their parents, joint axes
    (n, 3) in their own frames, the tool frame in the last joint's frame (4, 4), joint
    limits (n,) [rad], and a bound on the tool's distance from the first joint [m]."""

    placements: np.ndarray
    axes: np.ndarray
    tool: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    reach: float

    @property
    def dof(self) -> int:
        return int(self.axes.shape[0])

    @property
    def free_roll(self) -> bool:
        """Five joints or fewer: the roll about the tool's x axis is not constrained."""
        return self.dof < 6

    @classmethod
    def from_robot(cls, robot: RobotModel, T_tool_tip: np.ndarray | None = None) -> Chain:
        """The arm's chain, ending at its tool frame, or at a utensil's tip ``T_tool_tip``
        (4x4) held by it (so a free roll is about the utensil)."""
        model = robot.model
        n = model.njoints - 1
        placements, axes = np.zeros((n, 4, 4)), np.zeros((n, 3))
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if model.parents[j] != j - 1:
                raise RobotModelError(f"{robot.name}: joint {j} is not in one serial chain")
            name = joint.shortname()
            if name in _AXES:
                axes[j - 1] = _AXES[name]
            elif name == "JointModelRevoluteUnaligned":
                axes[j - 1] = np.asarray(joint.extract().axis, dtype=float)
            else:
                raise RobotModelError(f"{robot.name}: joint {j} is {name}; only revolute "
                                      "joints (RX, RY, RZ, unaligned) are supported")
            placements[j - 1] = model.jointPlacements[j].homogeneous
        frame = model.frames[model.getFrameId(robot.tool_frame)]
        if frame.parentJoint != n:
            raise RobotModelError(f"{robot.name}: the tool frame is not on the last joint")
        tool = frame.placement.homogeneous
        if T_tool_tip is not None:
            tool = tool @ np.asarray(T_tool_tip, dtype=float)
        reach = float(sum(np.linalg.norm(p[:3, 3]) for p in placements[1:])
                      + np.linalg.norm(tool[:3, 3]))
        chain = cls(placements, axes, tool, robot.lower.copy(), robot.upper.copy(), reach)
        rng = np.random.default_rng(0)
        for _ in range(3):  # the same forward kinematics as Pinocchio's, or refuse
            q = robot.random_configuration(rng)
            expected = robot.fk(q) @ (np.eye(4) if T_tool_tip is None else T_tool_tip)
            if not np.allclose(chain.fk(q), expected, atol=1e-9):
                raise RobotModelError(f"{robot.name}: the compiled chain disagrees with "
                                      "Pinocchio's forward kinematics")
        return chain

    def fk(self, q: np.ndarray) -> np.ndarray:
        """``T_base_tool`` (4, 4) at q (dof,) [rad]."""
        T = np.empty((4, 4))
        origins, axes = np.empty((self.dof, 3)), np.empty((self.dof, 3))
        _fk(np.asarray(q, dtype=float), self.placements, self.axes, self.tool, T, origins,
            axes)
        return T

    def solve(self, T_target: np.ndarray, seed: np.ndarray, tolerance: float = 1e-6,
              max_iterations: int = 100, max_step: float = 0.5
              ) -> tuple[np.ndarray, bool, float]:
        """One solve from ``seed``: (q [rad], converged, remaining error)."""
        q = np.clip(np.asarray(seed, dtype=float), self.lower, self.upper)
        err = _solve(np.ascontiguousarray(T_target, dtype=float), q, self.placements,
                     self.axes, self.tool, self.lower, self.upper, self.free_roll,
                     tolerance, max_iterations, max_step, scratch(self.dof))
        return q, bool(err < tolerance), float(err)


def scratch(dof: int) -> tuple[np.ndarray, ...]:
    """Scratch arrays for the compiled solver (no allocation inside its loops)."""
    return (np.empty((4, 4)), np.empty((dof, 3)), np.empty((dof, 3)), np.empty((6, dof)),
            np.empty((dof, dof)), np.empty(dof), np.empty(6))


@njit(cache=True)
def _rot(axis: np.ndarray, angle: float, out: np.ndarray) -> None:
    """Rodrigues: the rotation by ``angle`` about unit ``axis`` into out[:3, :3]."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    v = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + x * x * v, x * y * v - z * s, x * z * v + y * s
    out[1, 0], out[1, 1], out[1, 2] = y * x * v + z * s, c + y * y * v, y * z * v - x * s
    out[2, 0], out[2, 1], out[2, 2] = z * x * v - y * s, z * y * v + x * s, c + z * z * v


@njit(cache=True)
def _fk(q: np.ndarray, P: np.ndarray, ax: np.ndarray, tool: np.ndarray, T: np.ndarray,
        origins: np.ndarray, axes_w: np.ndarray) -> None:
    """The tool pose into T, and each joint's origin and axis in the base frame."""
    R = np.empty((3, 3))
    W = np.eye(4)  # the running product
    tmp = np.empty((4, 4))
    for i in range(q.shape[0]):
        for r in range(3):  # W = W @ P[i]
            for c in range(4):
                tmp[r, c] = W[r, 0] * P[i, 0, c] + W[r, 1] * P[i, 1, c] + W[r, 2] * P[i, 2, c]
            tmp[r, 3] += W[r, 3]
        for r in range(3):
            origins[i, r] = tmp[r, 3]
            axes_w[i, r] = tmp[r, 0] * ax[i, 0] + tmp[r, 1] * ax[i, 1] + tmp[r, 2] * ax[i, 2]
        _rot(ax[i], q[i], R)
        for r in range(3):  # W = tmp @ Rot(q_i)
            for c in range(3):
                W[r, c] = tmp[r, 0] * R[0, c] + tmp[r, 1] * R[1, c] + tmp[r, 2] * R[2, c]
            W[r, 3] = tmp[r, 3]
    for r in range(3):  # T = W @ tool
        for c in range(4):
            T[r, c] = W[r, 0] * tool[0, c] + W[r, 1] * tool[1, c] + W[r, 2] * tool[2, c]
        T[r, 3] += W[r, 3]
    T[3, 0], T[3, 1], T[3, 2], T[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _error(T: np.ndarray, target: np.ndarray, free_roll: bool, e: np.ndarray) -> float:
    """Pose error target - T into e (position, rotation vector; base frame); its norm."""
    for r in range(3):
        e[r] = target[r, 3] - T[r, 3]
    if free_roll:  # turn the tool's x axis onto the target's
        a0, a1, a2 = T[0, 0], T[1, 0], T[2, 0]
        b0, b1, b2 = target[0, 0], target[1, 0], target[2, 0]
        c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
        sin_t = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        angle = np.arctan2(sin_t, a0 * b0 + a1 * b1 + a2 * b2)
        k = angle / sin_t if sin_t > 1e-12 else 1.0
        e[3], e[4], e[5] = c0 * k, c1 * k, c2 * k
    else:  # the rotation vector of target · Tᵀ
        m = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                m[r, c] = (target[r, 0] * T[c, 0] + target[r, 1] * T[c, 1]
                           + target[r, 2] * T[c, 2])
        cos_t = min(1.0, max(-1.0, (m[0, 0] + m[1, 1] + m[2, 2] - 1.0) / 2.0))
        angle = np.arccos(cos_t)
        v0, v1, v2 = m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]
        if angle < 1e-6:
            k = 0.5
        elif np.pi - angle < 1e-4:  # near a half turn: the axis from the diagonal
            d = np.array([m[0, 0], m[1, 1], m[2, 2]])
            i = int(np.argmax(d))
            axis = np.empty(3)
            for r in range(3):
                axis[r] = (m[r, i] + m[i, r]) / 2.0 if r != i else m[i, i] + 1.0
            axis /= np.sqrt(np.sum(axis * axis))
            e[3], e[4], e[5] = axis[0] * angle, axis[1] * angle, axis[2] * angle
            return np.sqrt(np.sum(e * e))
        else:
            k = angle / (2.0 * np.sin(angle))
        e[3], e[4], e[5] = v0 * k, v1 * k, v2 * k
    return np.sqrt(np.sum(e * e))


@njit(cache=True)
def _solve(target: np.ndarray, q: np.ndarray, P: np.ndarray, ax: np.ndarray,
           tool: np.ndarray, lower: np.ndarray, upper: np.ndarray, free_roll: bool,
           tolerance: float, max_iterations: int, max_step: float, work: tuple) -> float:
    """Damped least squares from q (updated in place); the remaining error."""
    T, origins, axes_w, J, A, g, e = work
    n = q.shape[0]
    err = np.inf
    for _ in range(max_iterations):
        _fk(q, P, ax, tool, T, origins, axes_w)
        err = _error(T, target, free_roll, e)
        if err < tolerance:
            return err
        for i in range(n):  # the geometric Jacobian at the tool point, base frame
            dx, dy, dz = T[0, 3] - origins[i, 0], T[1, 3] - origins[i, 1], T[2, 3] - origins[i, 2]
            wx, wy, wz = axes_w[i, 0], axes_w[i, 1], axes_w[i, 2]
            J[0, i], J[1, i], J[2, i] = wy * dz - wz * dy, wz * dx - wx * dz, wx * dy - wy * dx
            if free_roll:  # only the part that moves the tool's x axis counts
                dot = wx * T[0, 0] + wy * T[1, 0] + wz * T[2, 0]
                wx, wy, wz = wx - dot * T[0, 0], wy - dot * T[1, 0], wz - dot * T[2, 0]
            J[3, i], J[4, i], J[5, i] = wx, wy, wz
        damping = err * err + 1e-9
        for r in range(n):  # A = JᵀJ + λ²I, g = Jᵀe
            g[r] = 0.0
            for k in range(6):
                g[r] += J[k, r] * e[k]
            for c in range(r + 1):
                s = 0.0
                for k in range(6):
                    s += J[k, r] * J[k, c]
                A[r, c] = s
            A[r, r] += damping
        for r in range(n):  # Cholesky, in place in the lower triangle
            for c in range(r + 1):
                s = A[r, c]
                for k in range(c):
                    s -= A[r, k] * A[c, k]
                A[r, c] = np.sqrt(max(s, 1e-300)) if r == c else s / A[c, c]
        for r in range(n):  # forward, then back substitution: g <- A⁻¹ g
            s = g[r]
            for k in range(r):
                s -= A[r, k] * g[k]
            g[r] = s / A[r, r]
        for r in range(n - 1, -1, -1):
            s = g[r]
            for k in range(r + 1, n):
                s -= A[k, r] * g[k]
            g[r] = s / A[r, r]
        biggest = 0.0
        for r in range(n):
            biggest = max(biggest, abs(g[r]))
        scale = max_step / biggest if biggest > max_step else 1.0
        for r in range(n):
            q[r] = min(upper[r], max(lower[r], q[r] + scale * g[r]))
    _fk(q, P, ax, tool, T, origins, axes_w)
    return _error(T, target, free_roll, e)


class SeedAtlas:
    """Seeds for a far start: the sampled configurations whose tool pose is nearest.

    ``samples`` random configurations (seeded) are stored with their tool position and
    x axis; a query returns the ``k`` whose (position [m], ``weight`` × x axis) is
    nearest the target's. Near an arm's limits (Pepper's straight elbow) the region of
    solutions is small, and random seeds seldom fall into it; a near sample does."""

    def __init__(self, chain: Chain, samples: int = 4096, weight: float = 0.1,
                 seed: int = 0) -> None:
        from scipy.spatial import cKDTree

        rng = np.random.default_rng(seed)
        self.q = rng.uniform(chain.lower, chain.upper, size=(samples, chain.dof))
        feats = np.empty((samples, 6))
        for i, q in enumerate(self.q):
            T = chain.fk(q)
            feats[i, :3], feats[i, 3:] = T[:3, 3], weight * T[:3, 0]
        self.weight = weight
        self._tree = cKDTree(feats)

    def near(self, targets: np.ndarray, k: int = 4) -> np.ndarray:
        """(len(targets), k, dof) configurations near each target pose (…, 4, 4)."""
        targets = np.asarray(targets, dtype=float).reshape(-1, 4, 4)
        feats = np.hstack([targets[:, :3, 3], self.weight * targets[:, :3, 0]])
        _, idx = self._tree.query(feats, k=k)
        return self.q[np.asarray(idx).reshape(len(targets), k)]
