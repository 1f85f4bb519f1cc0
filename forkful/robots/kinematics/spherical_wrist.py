"""Closed-form IK for arms with a spherical wrist (Pieper), such as the Niryo One.

Where joint 1 turns about the vertical, joints 2 and 3 are parallel to each other and
square to it, and the axes of joints 4, 5 and 6 meet in one point (the wrist centre),
the position of that centre depends on joints 1-3 only, and the rest is a rotation.
Written in the product-of-exponentials form, every step is one of Paden and Kahan's
subproblems, so no convention of the model's frames matters:

1. The wrist centre W = T_tip · w (w: the centre in the tip frame).
2. Joint 1: rotations about joints 2 and 3 keep W's component along their axis, so
   that component fixes q1 (two solutions: the shoulder left or right).
3. Joint 3: the distance from axis 2 to W fixes q3 (subproblem 3; elbow up or down),
   then joint 2 turns the point onto W (subproblem 1).
4. Joints 4-6: the remaining rotation, as two rotations taking joint 6's axis where
   it must go (subproblem 2; the wrist flipped or not), then joint 6 (subproblem 1).

That is 8 solutions for a reachable pose, each checked by forward kinematics (a NaN
row where a branch does not exist). :meth:`SphericalWrist.from_chain` returns None for
an arm without this structure (the MICO's 60° wrist, Pepper's five joints, the v2
Niryo whose wrist axes miss by 5.5 mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from forkful.robots.kinematics.chain_ik import Chain, _fk
from forkful.robots.kinematics.ur_ik import _wrap1

_TOL = 1e-9  # [m, rad] the structure's checks


@dataclass(frozen=True)
class SphericalWrist:
    """The chain at q = 0 in product-of-exponentials form: joint axes ``w`` (6, 3) and
    points on them ``r`` (6, 3) in the base frame, the tip's pose ``T0`` (4, 4), and
    the wrist centre in the base frame ``W0`` (3,) and in the tip frame ``w_tip``."""

    w: np.ndarray
    r: np.ndarray
    T0: np.ndarray
    W0: np.ndarray
    w_tip: np.ndarray
    chain: Chain

    @classmethod
    def from_chain(cls, chain: Chain) -> SphericalWrist | None:
        if chain.dof != 6:
            return None
        T = np.empty((4, 4))
        r, w = np.empty((6, 3)), np.empty((6, 3))
        _fk(np.zeros(6), chain.placements, chain.axes, chain.tool, T, r, w)
        w = w / np.linalg.norm(w, axis=1, keepdims=True)
        if abs(abs(w[0, 2]) - 1.0) > _TOL or np.linalg.norm(r[0, :2]) > _TOL:
            return None  # joint 1 is not the vertical through the base
        if np.linalg.norm(np.cross(w[1], w[2])) > _TOL or abs(w[0] @ w[1]) > _TOL:
            return None  # joints 2 and 3 not parallel, or not square to joint 1
        centre = _meeting_point(r[3:], w[3:])
        if centre is None:
            return None
        T0 = T.copy()
        w_tip = np.linalg.inv(T0) @ np.append(centre, 1.0)
        wrist = cls(w, r, T0, centre, w_tip[:3], chain)
        rng = np.random.default_rng(0)  # the solutions must reproduce random poses
        for _ in range(20):
            q = rng.uniform(chain.lower, chain.upper)
            target = chain.fk(q)
            sols = wrist.solve(target)
            if not any(np.allclose(chain.fk(s), target, atol=1e-7)
                       for s in sols if np.all(np.isfinite(s))):
                return None
        return wrist

    def solve(self, T_tip: np.ndarray) -> np.ndarray:
        """All 8 branches (..., 8, 6) [rad, in [-π, π)] for tip poses (..., 4, 4); a NaN
        row where a branch does not exist."""
        T = np.ascontiguousarray(T_tip, dtype=float)
        flat = T.reshape(-1, 4, 4)
        out = np.full((len(flat), 8, 6), np.nan)
        _solve_many(flat, self.w, self.r, self.T0, self.W0, self.w_tip,
                    self.chain.placements, self.chain.axes, self.chain.tool, out)
        return out.reshape(*T.shape[:-2], 8, 6)


def _meeting_point(r: np.ndarray, w: np.ndarray) -> np.ndarray | None:
    """The point where three lines (points r, directions w) all meet, or None."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for p, d in zip(r, w, strict=True):
        M = np.eye(3) - np.outer(d, d)
        A += M
        b += M @ p
    if np.linalg.matrix_rank(A, tol=1e-9) < 3:
        return None
    x = np.linalg.solve(A, b)
    for p, d in zip(r, w, strict=True):
        if np.linalg.norm(np.cross(x - p, d)) > 1e-7:
            return None
    return x


@njit(cache=True)
def _rodrigues(w: np.ndarray, theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


@njit(cache=True)
def _sp1(w: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
    """The angle about unit axis w (through the origin) taking u's direction to v's."""
    up = u - w * (w @ u)
    vp = v - w * (w @ v)
    return np.arctan2(w @ np.cross(up, vp), up @ vp)


@njit(cache=True)
def _solve(T: np.ndarray, w: np.ndarray, r: np.ndarray, T0: np.ndarray, W0: np.ndarray,
           w_tip: np.ndarray, P: np.ndarray, ax: np.ndarray, tool: np.ndarray,
           out: np.ndarray) -> None:
    RT = np.ascontiguousarray(T[:3, :3])
    W = RT @ w_tip + np.ascontiguousarray(T[:3, 3])
    # Joint 1 (vertical through the base): W's component along axis 2 is fixed.
    c = w[1] @ (W0 - r[1])
    v = W - r[0]
    vx, vy = v[0], v[1]
    rho = np.hypot(vx, vy)
    sign1 = w[0, 2]  # +1: joint 1 turns about +z
    cprime = c + w[1] @ (r[1] - r[0])
    if rho < 1e-12 or abs(cprime) > rho:
        return
    base = np.arctan2(vy, vx) - np.arctan2(w[1, 1], w[1, 0])
    spread = np.arccos(min(1.0, max(-1.0, cprime / rho)))
    Rtip0T = np.ascontiguousarray(T0[:3, :3].T)
    for a in range(2):
        q1 = sign1 * (base + (spread if a == 0 else -spread))
        R1 = _rodrigues(w[0], q1)
        W1 = R1.T @ (W - r[0]) + r[0]  # W seen with joint 1 undone
        # Joint 3 (subproblem 3 in the plane square to axes 2 and 3).
        n = w[2]
        u = W0 - r[2]
        u = u - n * (n @ u)
        t = r[1] - r[2]
        t = t - n * (n @ t)
        d = W1 - r[1]
        d = d - n * (n @ d)
        delta2 = d @ d
        # |R(q3) u - t|^2 = delta2: W's distance from axis 2 after joint 3 turns it
        vv = t
        nu, nv = np.sqrt(u @ u), np.sqrt(vv @ vv)
        if nu < 1e-12 or nv < 1e-12:
            continue
        kappa = (nu * nu + nv * nv - delta2) / (2 * nu * nv)
        if abs(kappa) > 1.0 + 1e-12:
            continue
        alpha = np.arctan2(n @ np.cross(u, vv), u @ vv)
        for e in range(2):
            q3 = alpha + (-1.0 if e == 0 else 1.0) * np.arccos(min(1.0, max(-1.0, kappa)))
            R3 = _rodrigues(w[2], q3)
            p3 = R3 @ (W0 - r[2]) + r[2]  # W0 turned by joint 3
            q2 = _sp1(w[1], p3 - r[1], W1 - r[1])
            R2 = _rodrigues(w[1], q2)
            # Joints 4-6: R4 R5 R6 = Rrem, rotations about the wrist centre.
            Rrem = np.ascontiguousarray((R1 @ R2 @ R3).T) @ RT @ Rtip0T
            p = w[5]
            q = Rrem @ w[5]
            w1, w2 = w[3], w[4]
            c12 = w1 @ w2
            den = c12 * c12 - 1.0
            if abs(den) < 1e-12:
                continue
            al = (c12 * (w2 @ p) - (w1 @ q)) / den
            be = (c12 * (w1 @ q) - (w2 @ p)) / den
            cr = np.cross(w1, w2)
            g2 = ((p @ p) - al * al - be * be - 2 * al * be * c12) / (cr @ cr)
            if g2 < -1e-9:
                continue
            g = np.sqrt(max(0.0, g2))
            for f in range(2):
                z = al * w1 + be * w2 + (g if f == 0 else -g) * cr
                q5 = _sp1(w2, p, z)  # e^{w2 q5} p = z
                q4 = _sp1(w1, z, q)  # e^{w1 q4} z = q
                R45 = _rodrigues(w1, q4) @ _rodrigues(w2, q5)
                rest = R45.T @ Rrem  # = e^{w6 q6}
                x = np.cross(w[5], np.array([1.0, 0.0, 0.0]))
                if x @ x < 1e-6:
                    x = np.cross(w[5], np.array([0.0, 1.0, 0.0]))
                q6 = _sp1(w[5], x, rest @ x)
                k = 4 * a + 2 * e + f
                sol = np.array([q1, q2, q3, q4, q5, q6])
                for j in range(6):
                    out[k, j] = _wrap1(sol[j])
    # keep only branches that reproduce the pose
    Tk = np.empty((4, 4))
    o, aw = np.empty((6, 3)), np.empty((6, 3))
    for k in range(8):
        if np.isnan(out[k, 0]):
            continue
        _fk(out[k], P, ax, tool, Tk, o, aw)
        err = 0.0
        for i in range(3):
            for j in range(4):
                err = max(err, abs(Tk[i, j] - T[i, j]))
        if err > 1e-6:
            for j in range(6):
                out[k, j] = np.nan


@njit(cache=True)
def _solve_many(T: np.ndarray, w: np.ndarray, r: np.ndarray, T0: np.ndarray,
                W0: np.ndarray, w_tip: np.ndarray, P: np.ndarray, ax: np.ndarray,
                tool: np.ndarray, out: np.ndarray) -> None:
    for i in range(T.shape[0]):
        _solve(T[i], w, r, T0, W0, w_tip, P, ax, tool, out[i])
