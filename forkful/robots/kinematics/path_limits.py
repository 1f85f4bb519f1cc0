"""Joint limits, speed limits and cost of many joint paths at once, compiled.

A followed path is judged in the order the transfer reports: within the joint limits
(a joint whose range spans more than a turn may be shifted by 2πk as a whole, as the
closed-form IK returns angles in [-π, π); the k nearest to centring it is used), then
within the velocity limits, and its cost, the joint-space path length Σ‖Δq‖ [rad].
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Verdict codes of :func:`judge_paths`.
WITHIN, OUT_OF_LIMITS, TOO_FAST = 0, 1, 2


@njit(cache=True)
def _judge(q: np.ndarray, dt: np.ndarray, lower: np.ndarray, upper: np.ndarray,
           vlimit: np.ndarray, code: np.ndarray, joint: np.ndarray, index: np.ndarray,
           value: np.ndarray, cost: np.ndarray, lo_out: np.ndarray, hi_out: np.ndarray
           ) -> None:
    S, n, dof = q.shape
    two_pi = 2.0 * np.pi
    for s in range(S):
        code[s] = WITHIN
        for j in range(dof):
            lo, hi = np.inf, -np.inf
            for i in range(n):
                lo = min(lo, q[s, i, j])
                hi = max(hi, q[s, i, j])
            lo_out[s, j], hi_out[s, j] = lo, hi
            k_min = np.ceil((lower[j] - lo) / two_pi - 1e-12)
            k_max = np.floor((upper[j] - hi) / two_pi + 1e-12)
            if k_min > k_max:
                if code[s] == WITHIN:
                    code[s], joint[s] = OUT_OF_LIMITS, j
                continue
            k = min(max(np.round(-(lo + hi) / 2.0 / two_pi), k_min), k_max)
            if k != 0.0:
                for i in range(n):
                    q[s, i, j] += two_pi * k
        if code[s] != WITHIN:
            cost[s] = np.inf
            continue
        total = 0.0
        for i in range(n - 1):
            norm2 = 0.0
            for j in range(dof):
                step = q[s, i + 1, j] - q[s, i, j]
                norm2 += step * step
                speed = abs(step) / dt[i]
                if speed > vlimit[j] and code[s] == WITHIN:
                    code[s], joint[s], index[s], value[s] = TOO_FAST, j, i, speed
            total += np.sqrt(norm2)
        cost[s] = np.inf if code[s] != WITHIN else total


def judge_paths(q: np.ndarray, dt: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                velocity_limits: np.ndarray) -> dict[str, np.ndarray]:
    """Judge paths ``q`` (S, n, dof) [rad] sampled ``dt`` (n-1,) [s] apart.

    Returns ``q`` (shifted by whole turns where that fits the limits), ``code``
    (``WITHIN``, ``OUT_OF_LIMITS``, ``TOO_FAST``), the offending ``joint``, for speed its
    step ``index`` and ``speed`` [rad/s], ``cost`` [rad] (inf unless within), and each
    joint's ``lo`` / ``hi`` over the path [rad]."""
    q = np.array(q, dtype=float, order="C")
    S, _, dof = q.shape
    out = {"q": q, "code": np.zeros(S, np.int64), "joint": np.zeros(S, np.int64),
           "index": np.zeros(S, np.int64), "speed": np.zeros(S), "cost": np.zeros(S),
           "lo": np.zeros((S, dof)), "hi": np.zeros((S, dof))}
    _judge(q, np.ascontiguousarray(dt, dtype=float), np.asarray(lower, dtype=float),
           np.asarray(upper, dtype=float), np.asarray(velocity_limits, dtype=float),
           out["code"], out["joint"], out["index"], out["speed"], out["cost"], out["lo"],
           out["hi"])
    return out
