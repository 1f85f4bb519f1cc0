"""Closed-form UR5 kinematics, vectorised over any number of poses (numpy).

The same closed-form solution ``ur_analytic_ik`` implements (Hawkins 2013, the ROS
``ur_kinematics`` package), written over arrays: all 8 solution branches of thousands
of poses in one call, for following a whole rotated trajectory at once. Tests check
it against ``ur_analytic_ik`` solution for solution.

Frames: these functions work in UR's ``base`` frame, as ``ur_analytic_ik`` does.
Forkful's UR5 model (Pinocchio) is rooted at ``base_link``, which is ``base`` turned
by pi about z: ``T_base_link_tool0 = FLIP @ T_base_tool0`` (see docs/conventions.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: UR5 (CB3) DH parameters [m, rad].
D = np.array([0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823])
A = np.array([0.0, -0.425, -0.39225, 0.0, 0.0, 0.0])
ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])
#: base_link <-> base (its own inverse).
FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])
#: Branch labels: (shoulder, wrist, elbow) sign choices, in solution order.
BRANCHES = [(s, w, e) for s in (0, 1) for w in (0, 1) for e in (0, 1)]


def dh(i: int, theta: np.ndarray) -> np.ndarray:
    """The DH transform of joint ``i`` at angles ``theta`` (...) -> (..., 4, 4)."""
    theta = np.asarray(theta, dtype=float)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(ALPHA[i]), np.sin(ALPHA[i])
    T = np.zeros((*theta.shape, 4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = ct, -st * ca, st * sa, A[i] * ct
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st, ct * ca, -ct * sa, A[i] * st
    T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, D[i]
    T[..., 3, 3] = 1.0
    return T


def dh_inv(i: int, theta: np.ndarray) -> np.ndarray:
    """Inverse of :func:`dh` (a rigid transform: transpose the rotation)."""
    T = dh(i, theta)
    R = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = R
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", R, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def forward(q: np.ndarray) -> np.ndarray:
    """``T_base_tool0`` for joint angles q (..., 6) [rad] -> (..., 4, 4)."""
    q = np.asarray(q, dtype=float)
    T = dh(0, q[..., 0])
    for i in range(1, 6):
        T = T @ dh(i, q[..., i])
    return T


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def inverse(T: np.ndarray) -> np.ndarray:
    """All 8 branches for target poses ``T_base_tool0`` (..., 4, 4) -> (..., 8, 6) [rad].

    Angles are in [-pi, pi). A branch with no solution (out of reach) is NaN. At a
    wrist singularity (sin q5 = 0) q6 is set to 0. Branch k has the signs
    ``BRANCHES[k]``.
    """
    T = np.asarray(T, dtype=float)
    shape = T.shape[:-2]
    out = np.full((*shape, 8, 6), np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        p5 = T[..., :3, 3] - D[5] * T[..., :3, 2]  # wrist centre: origin of frame 5
        r = np.hypot(p5[..., 0], p5[..., 1])
        phi = np.arccos(D[3] / r)  # NaN where the wrist centre is too close to the axis
        psi = np.arctan2(p5[..., 1], p5[..., 0])
        T60 = np.linalg.inv(T)
        for k, (s, w, e) in enumerate(BRANCHES):
            t1 = _wrap(psi + (phi if s == 0 else -phi) + np.pi / 2)
            s1, c1 = np.sin(t1), np.cos(t1)
            c5 = (T[..., 0, 3] * s1 - T[..., 1, 3] * c1 - D[3]) / D[5]
            c5 = np.where(np.abs(c5) <= 1.0 + 1e-12, np.clip(c5, -1.0, 1.0), np.nan)
            t5 = np.arccos(c5) * (1.0 if w == 0 else -1.0)
            s5 = np.sin(t5)
            num = -T60[..., 1, 0] * s1 + T60[..., 1, 1] * c1
            den = T60[..., 0, 0] * s1 - T60[..., 0, 1] * c1
            singular = np.abs(s5) < 1e-10
            t6 = np.where(singular, 0.0, np.arctan2(num / np.where(singular, 1.0, s5),
                                                    den / np.where(singular, 1.0, s5)))
            T14 = dh_inv(0, t1) @ T @ dh_inv(5, t6) @ dh_inv(4, t5)
            p13 = T14[..., :3, 3] - D[3] * T14[..., :3, 1]
            n13 = np.linalg.norm(p13, axis=-1)
            c3 = (n13**2 - A[1] ** 2 - A[2] ** 2) / (2 * A[1] * A[2])
            c3 = np.where(np.abs(c3) <= 1.0 + 1e-12, np.clip(c3, -1.0, 1.0), np.nan)
            t3 = np.arccos(c3) * (1.0 if e == 0 else -1.0)
            t2 = -np.arctan2(p13[..., 1], -p13[..., 0]) + np.arcsin(A[2] * np.sin(t3) / n13)
            T34 = dh_inv(2, t3) @ dh_inv(1, t2) @ T14
            t4 = np.arctan2(T34[..., 1, 0], T34[..., 0, 0])
            sol = np.stack([t1, t2, t3, t4, t5, t6], axis=-1)
            bad = ~np.all(np.isfinite(sol), axis=-1)
            sol[bad] = np.nan
            out[..., k, :] = _wrap(sol)
    return out


# -- compiled version: the same algorithm as `inverse`, one pose at a time --------------
_COS_ALPHA, _SIN_ALPHA = np.cos(ALPHA), np.sin(ALPHA)


@njit(cache=True)
def _dh_into(i: int, theta: float, out: np.ndarray) -> None:
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = _COS_ALPHA[i], _SIN_ALPHA[i]
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = ct, -st * ca, st * sa, A[i] * ct
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = st, ct * ca, -ct * sa, A[i] * st
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = 0.0, sa, ca, D[i]
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _dh_inv_into(i: int, ct: float, st: float, out: np.ndarray) -> None:
    """The inverse of joint ``i``'s DH transform at cos/sin of its angle, written out:
    Rx(-α) Tx(-a) Tz(-d) Rz(-θ)."""
    ca, sa = _COS_ALPHA[i], _SIN_ALPHA[i]
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = ct, st, 0.0, -A[i]
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = -st * ca, ct * ca, sa, -sa * D[i]
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = st * sa, -ct * sa, ca, -ca * D[i]
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _rigid_inv(T: np.ndarray, out: np.ndarray) -> None:
    for r in range(3):
        for c in range(3):
            out[r, c] = T[c, r]
    for r in range(3):
        out[r, 3] = -(T[0, r] * T[0, 3] + T[1, r] * T[1, 3] + T[2, r] * T[2, 3])
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _mul_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a @ b for rigid 4x4 transforms (last row 0 0 0 1), without BLAS."""
    for r in range(3):
        for c in range(4):
            out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c] + (
                a[r, 3] if c == 3 else 0.0)
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _wrap1(x: float) -> float:
    return (x + np.pi) % (2 * np.pi) - np.pi


@njit(cache=True)
def _inverse_one(T: np.ndarray, out: np.ndarray, a: np.ndarray, b: np.ndarray,
                 Ti: np.ndarray, T14: np.ndarray, tmp: np.ndarray) -> None:
    T1 = np.empty((4, 4))
    _rigid_inv(T, Ti)
    out[:, :] = np.nan
    p5x = T[0, 3] - D[5] * T[0, 2]
    p5y = T[1, 3] - D[5] * T[1, 2]
    r = np.hypot(p5x, p5y)
    if r < D[3]:
        return
    phi = np.arccos(D[3] / r)
    psi = np.arctan2(p5y, p5x)
    for s in range(2):
        t1 = _wrap1(psi + (phi if s == 0 else -phi) + np.pi / 2)
        s1, c1 = np.sin(t1), np.cos(t1)
        c5 = (T[0, 3] * s1 - T[1, 3] * c1 - D[3]) / D[5]
        if abs(c5) > 1.0 + 1e-12:
            continue
        c5 = min(1.0, max(-1.0, c5))
        _dh_inv_into(0, c1, s1, b)
        _mul_into(b, T, T1)  # A1^-1 T, shared by both wrist branches
        for w in range(2):
            t5 = np.arccos(c5) * (1.0 if w == 0 else -1.0)
            s5 = np.sin(t5)
            if abs(s5) < 1e-10:
                t6, c6, s6 = 0.0, 1.0, 0.0
            else:
                y6 = (-Ti[1, 0] * s1 + Ti[1, 1] * c1) / s5
                x6 = (Ti[0, 0] * s1 - Ti[0, 1] * c1) / s5
                t6 = np.arctan2(y6, x6)
                h6 = np.hypot(x6, y6)
                c6, s6 = (x6 / h6, y6 / h6) if h6 > 0 else (1.0, 0.0)
            # T14 = A1^-1 T A6^-1 A5^-1
            _dh_inv_into(5, c6, s6, b)
            _mul_into(T1, b, T14)
            _dh_inv_into(4, c5, s5, b)
            _mul_into(T14, b, tmp)
            T14[:, :] = tmp
            px = T14[0, 3] - D[3] * T14[0, 1]
            py = T14[1, 3] - D[3] * T14[1, 1]
            pz = T14[2, 3] - D[3] * T14[2, 1]
            n13 = np.sqrt(px * px + py * py + pz * pz)
            c3 = (n13 * n13 - A[1] ** 2 - A[2] ** 2) / (2 * A[1] * A[2])
            if abs(c3) > 1.0 + 1e-12:
                continue
            c3 = min(1.0, max(-1.0, c3))
            t234 = np.arctan2(T14[1, 0], T14[0, 0])  # joints 2-4 share one axis
            for e in range(2):
                t3 = np.arccos(c3) * (1.0 if e == 0 else -1.0)
                t2 = -np.arctan2(py, -px) + np.arcsin(A[2] * np.sin(t3) / n13)
                k = 4 * s + 2 * w + e
                out[k, 0] = t1
                out[k, 1] = _wrap1(t2)
                out[k, 2] = t3 if t3 < np.pi else t3 - 2 * np.pi  # in [-pi, pi] already
                out[k, 3] = _wrap1(t234 - t2 - t3)
                out[k, 4] = t5 if t5 < np.pi else t5 - 2 * np.pi
                out[k, 5] = t6 if t6 < np.pi else t6 - 2 * np.pi


@njit(cache=True)
def _inverse_many(T: np.ndarray, out: np.ndarray) -> None:
    a, b, Ti = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    T14, tmp = np.empty((4, 4)), np.empty((4, 4))
    for i in range(T.shape[0]):
        _inverse_one(T[i], out[i], a, b, Ti, T14, tmp)


def inverse_fast(T: np.ndarray) -> np.ndarray:
    """:func:`inverse`, compiled: about a microsecond per pose for all 8 branches."""
    T = np.ascontiguousarray(T, dtype=float)
    shape = T.shape[:-2]
    flat = T.reshape(-1, 4, 4)
    out = np.empty((flat.shape[0], 8, 6))
    _inverse_many(flat, out)
    return out.reshape(*shape, 8, 6)


#: Status codes of :func:`follow`.
FOLLOW_OK, FOLLOW_UNREACHABLE, FOLLOW_JUMP = 0, 1, 2


@njit(cache=True)
def _angle_diff(a: float, b: float) -> float:
    """a - b wrapped into [-pi, pi) (b may be unwrapped; a is in [-pi, pi))."""
    d = a - b
    return d - 2 * np.pi * np.floor((d + np.pi) / (2 * np.pi))


@njit(cache=True)
def _step(options: np.ndarray, prev: np.ndarray, out: np.ndarray, max_step: float,
          first: int = 0) -> int:
    """The closest of 8 ``options`` (8, 6) to ``prev`` into ``out``, unwrapped; a code.
    Option ``first`` (the branch taken last time) is measured first, so the others
    are given up on after a joint or two."""
    best, best_k = np.inf, -1
    for kk in range(8):
        k = (first + kk) % 8
        if np.isnan(options[k, 0]):
            continue
        dist = 0.0
        for j in range(6):
            d = _angle_diff(options[k, j], prev[j])
            dist += d * d
            if dist >= best:
                break
        if dist < best:
            best, best_k = dist, k
    if best_k < 0:
        return FOLLOW_UNREACHABLE
    jump = 0.0
    for j in range(6):
        d = _angle_diff(options[best_k, j], prev[j])
        out[j] = prev[j] + d  # continuous: no wrap at ±pi
        jump = max(jump, abs(d))
    if jump > max_step:
        return FOLLOW_JUMP
    return -1 - best_k  # followed, along branch best_k


@njit(cache=True)
def _follow(solutions: np.ndarray, starts: np.ndarray, start_path: np.ndarray,
            max_step: float, paths: np.ndarray, status: np.ndarray, where: np.ndarray) -> None:
    n = solutions.shape[1]
    for s in range(starts.shape[0]):
        r = start_path[s]
        for j in range(6):
            paths[s, 0, j] = starts[s, j]
        status[s] = FOLLOW_OK
        where[s] = 0
        branch = 0
        for i in range(1, n):
            code = _step(solutions[r, i], paths[s, i - 1], paths[s, i], max_step, branch)
            if code >= 0:
                status[s], where[s] = code, i
                break
            branch = -1 - code


@njit(cache=True)
def _follow_all(T: np.ndarray, max_step: float, solutions: np.ndarray, solved: np.ndarray,
                paths: np.ndarray, status: np.ndarray, where: np.ndarray,
                start_path: np.ndarray, branch: np.ndarray) -> int:
    a, b, Ti = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    T14, tmp = np.empty((4, 4)), np.empty((4, 4))
    n, count = T.shape[1], 0
    for r in range(T.shape[0]):
        _inverse_one(T[r, 0], solutions[r, 0], a, b, Ti, T14, tmp)
        solved[r, 0] = True
        for k in range(8):
            if np.isnan(solutions[r, 0, k, 0]):
                continue
            s = count
            count += 1
            start_path[s], branch[s] = r, k
            for j in range(6):
                paths[s, 0, j] = solutions[r, 0, k, j]
            status[s], where[s] = FOLLOW_OK, 0
            last = k
            for i in range(1, n):
                if not solved[r, i]:  # solved once, when a path first gets there
                    _inverse_one(T[r, i], solutions[r, i], a, b, Ti, T14, tmp)
                    solved[r, i] = True
                code = _step(solutions[r, i], paths[s, i - 1], paths[s, i], max_step, last)
                if code >= 0:
                    status[s], where[s] = code, i
                    break
                last = -1 - code
    return count


def follow_all(T: np.ndarray, max_step: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`follow` from every branch at the first pose of each of P paths ``T``
    (P, n, 4, 4), solving a pose only when a path gets there (a path stopped early
    costs none of the poses after it).

    Returns the paths (S, n, 6), their status and stopping waypoint, and for each the
    path it follows (S,) and its branch at the start (S,)."""
    T = np.ascontiguousarray(T, dtype=float)
    P, n = T.shape[:2]
    solutions = np.full((P, n, 8, 6), np.nan)
    solved = np.zeros((P, n), dtype=np.bool_)
    paths = np.full((8 * P, n, 6), np.nan)
    status = np.zeros(8 * P, dtype=np.int64)
    where = np.zeros(8 * P, dtype=np.int64)
    start_path = np.zeros(8 * P, dtype=np.int64)
    branch = np.zeros(8 * P, dtype=np.int64)
    count = _follow_all(T, float(max_step), solutions, solved, paths, status, where,
                        start_path, branch)
    return (paths[:count], status[:count], where[:count], start_path[:count],
            branch[:count])


def follow(solutions: np.ndarray, starts: np.ndarray, start_path: np.ndarray,
           max_step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous IK along paths: from each start, the closest solution at every step.

    ``solutions`` (P, n, 8, 6) from :func:`inverse_fast` for P paths of n poses;
    ``starts`` (S, 6) start configurations, ``start_path`` (S,) the path each follows.
    Joints are unwrapped as they go, so a path may pass ±pi smoothly. A step larger
    than ``max_step`` [rad] on any joint (a branch switch or a singularity) stops it.
    Returns the paths (S, n, 6), a status per start (``FOLLOW_*``) and the waypoint
    where it stopped.
    """
    S, n = starts.shape[0], solutions.shape[1]
    paths = np.full((S, n, 6), np.nan)
    status = np.zeros(S, dtype=np.int64)
    where = np.zeros(S, dtype=np.int64)
    _follow(np.ascontiguousarray(solutions), np.ascontiguousarray(starts, dtype=float),
            np.ascontiguousarray(start_path, dtype=np.int64), float(max_step), paths, status,
            where)
    return paths, status, where
