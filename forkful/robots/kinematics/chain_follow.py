"""Following many tool paths with the compiled damped-least-squares IK of a chain.

For each path (one rotation of a pickup at one food location), the start pose is
solved from every seed given for it; the distinct solutions (joint angles compared
modulo a turn) start one follower each. A follower solves waypoint i from waypoint
i - 1, predicted forward by the last step, and stops where IK fails (``unreachable``)
or a joint moves more than ``max_step`` [rad] (``joint_jump``): the status codes of
:func:`forkful.robots.kinematics.ur_ik.follow`.

A waypoint farther from the first joint than the chain's reach is unreachable without
a solve. The starts found are returned, so a workspace map can seed the next cell
with them (continuation across the grid).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from forkful.robots.kinematics.chain_ik import Chain, _solve, scratch
from forkful.robots.kinematics.ur_ik import FOLLOW_JUMP, FOLLOW_OK, FOLLOW_UNREACHABLE

#: Iterations allowed for a start from a far seed, and for a step along a path. A seed
#: that has not converged in 40 seldom gives a start the other seeds miss, and failing
#: seeds were most of a map's time: at 80, the MICO's 6400-cell map (bench/workspace.py)
#: took 30.2 s here, at 40 19.1 s, with the same feasible cells on the MICO, the Niryo One
#: and Pepper, and costs apart in 7 of the MICO's 1079 cells, 6 of them lower with 40
#: (by up to 0.025 rad) and one 1.4e-4 rad higher.
START_ITERATIONS, STEP_ITERATIONS = 40, 25


@njit(cache=True)
def same_start(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two configurations [rad] are one, joint by joint modulo a turn (1 mrad)."""
    for j in range(a.shape[0]):
        d = (a[j] - b[j] + np.pi) % (2 * np.pi) - np.pi
        if abs(d) > 1e-3:
            return False
    return True


@njit(cache=True)
def _follow_many(T: np.ndarray, seeds: np.ndarray, n_seeds: np.ndarray, P: np.ndarray,
                 ax: np.ndarray, tool: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 free_roll: bool, reach: float, max_step: float, tolerance: float,
                 work: tuple, paths: np.ndarray, status: np.ndarray, where: np.ndarray,
                 start_path: np.ndarray, starts: np.ndarray, n_starts: np.ndarray) -> int:
    R, n, dof = T.shape[0], T.shape[1], lower.shape[0]
    max_starts = starts.shape[1]
    q = np.empty(dof)
    count = 0
    for r in range(R):
        n_starts[r] = 0
        first_out = n  # the first waypoint beyond reach of the first joint
        for i in range(n):
            dx, dy, dz = T[r, i, 0, 3] - P[0, 0, 3], T[r, i, 1, 3] - P[0, 1, 3], \
                T[r, i, 2, 3] - P[0, 2, 3]
            if dx * dx + dy * dy + dz * dz > reach * reach:
                first_out = i
                break
        if first_out == 0:
            continue
        for s in range(n_seeds[r]):
            for j in range(dof):
                q[j] = min(upper[j], max(lower[j], seeds[r, s, j]))
            err = _solve(T[r, 0], q, P, ax, tool, lower, upper, free_roll, tolerance,
                         START_ITERATIONS, 0.5, work)
            if err >= tolerance:
                continue
            new = True
            for k in range(n_starts[r]):
                if same_start(q, starts[r, k]):
                    new = False
                    break
            if new and n_starts[r] < max_starts:
                starts[r, n_starts[r]] = q
                n_starts[r] += 1
        for k in range(n_starts[r]):
            s = count
            count += 1
            start_path[s] = r
            paths[s, 0] = starts[r, k]
            status[s], where[s] = FOLLOW_OK, 0
            for i in range(1, n):
                if i >= first_out:
                    status[s], where[s] = FOLLOW_UNREACHABLE, i
                    break
                for j in range(dof):  # predicted by the last step
                    step = paths[s, i - 1, j] - paths[s, i - 2, j] if i >= 2 else 0.0
                    q[j] = min(upper[j], max(lower[j], paths[s, i - 1, j] + step))
                err = _solve(T[r, i], q, P, ax, tool, lower, upper, free_roll, tolerance,
                             STEP_ITERATIONS, max_step, work)
                if err >= tolerance:  # once more, from the last waypoint itself
                    for j in range(dof):
                        q[j] = paths[s, i - 1, j]
                    err = _solve(T[r, i], q, P, ax, tool, lower, upper, free_roll,
                                 tolerance, STEP_ITERATIONS, max_step, work)
                if err >= tolerance:
                    status[s], where[s] = FOLLOW_UNREACHABLE, i
                    break
                jump = 0.0
                for j in range(dof):
                    jump = max(jump, abs(q[j] - paths[s, i - 1, j]))
                    paths[s, i, j] = q[j]
                if jump > max_step:
                    status[s], where[s] = FOLLOW_JUMP, i
                    break
    return count


def follow_chain(chain: Chain, T: np.ndarray, seeds: np.ndarray, n_seeds: np.ndarray,
                 max_step: float, max_starts: int = 8, tolerance: float = 1e-6
                 ) -> tuple[np.ndarray, ...]:
    """Follow tool paths ``T`` (R, n, 4, 4) from ``seeds`` (R, K, dof) [rad], of which
    the first ``n_seeds[r]`` are used for path r.

    Returns the followed paths (S, n, dof) [rad], their status and stopping waypoint,
    the path each follows (S,), and the distinct starts found (R, max_starts, dof) with
    their count per path (R,)."""
    T = np.ascontiguousarray(T, dtype=float)
    R, n = T.shape[:2]
    dof = chain.dof
    paths = np.full((R * max_starts, n, dof), np.nan)
    status = np.zeros(R * max_starts, dtype=np.int64)
    where = np.zeros(R * max_starts, dtype=np.int64)
    start_path = np.zeros(R * max_starts, dtype=np.int64)
    starts = np.full((R, max_starts, dof), np.nan)
    n_starts = np.zeros(R, dtype=np.int64)
    count = _follow_many(T, np.ascontiguousarray(seeds, dtype=float),
                         np.ascontiguousarray(n_seeds, dtype=np.int64), chain.placements,
                         chain.axes, chain.tool, chain.lower, chain.upper, chain.free_roll,
                         chain.reach, float(max_step), float(tolerance), scratch(dof),
                         paths, status, where, start_path, starts, n_starts)
    return (paths[:count], status[:count], where[:count], start_path[:count], starts,
            n_starts)
