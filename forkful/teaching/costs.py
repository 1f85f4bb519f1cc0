"""PSPS's cost and distance (thesis sections 4.2-4.3), plus path length.

- **Roughness** C(φ): the sum of squared second derivatives, by finite differences,
  each weighted by the time it covers, so it approximates ∫‖y''(t)‖² dt. Units:
  [u²/s⁴ · s] = [u²/s³] for positions in u (rad for joints, m or px for paths).
- **Distance** d(φ): the weighted RMS difference to the demonstration,
  sqrt(Σᵢ wᵢ ‖yᵢ − gᵢ‖² / n), in the positions' own unit. The start and end samples
  weigh ×100 by default, and the teacher's failure intervals can raise the weights
  where the robot went wrong (Algorithm 1, lines 22-23).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numba import njit

from forkful.errors import TrajectoryError

#: Default multiplier of the first and last samples' squared error (thesis: ×100).
ENDPOINT_WEIGHT = 100.0
#: Default multiplier applied inside a failure interval the teacher marked.
FAILURE_WEIGHT = 10.0

Interval = tuple[float, float]


def _as_2d(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    return v[:, None] if v.ndim == 1 else v


def second_derivatives(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Finite-difference y'' at the interior samples, (n-2, dof) [u/s²] (non-uniform times)."""
    t, y = _checked(times, values)
    return _second_derivatives(t, y)


def roughness(times: np.ndarray, values: np.ndarray) -> float:
    """Σ over interior samples of ‖y''ᵢ‖² · Δtᵢ, with Δtᵢ = (tᵢ₊₁ − tᵢ₋₁)/2 [u²/s³]."""
    t, y = _checked(times, values)
    if t.size < 3:
        raise TrajectoryError("roughness needs at least 3 samples")
    return _roughness(t, y)


def _checked(times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) and values (n, dof) as float arrays, one row of values a time."""
    t, y = np.asarray(times, dtype=float), _as_2d(values)
    if t.ndim != 1 or y.shape[0] != t.size:
        raise TrajectoryError(f"{y.shape[0]} rows of values for {t.size} times")
    return t, y


@njit(cache=True, nogil=True)
def _second_derivatives(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """y'' (n-2, dof) of y (n, dof) at t (n): 2 (s₁ − s₀) / (h₀ + h₁) with the slopes
    s on either side (compiled: a proposal's roughness is taken at every label)."""
    n, dof = y.shape
    out = np.empty((max(n - 2, 0), dof))
    for i in range(n - 2):
        h0, h1 = t[i + 1] - t[i], t[i + 2] - t[i + 1]
        for j in range(dof):
            slope0 = (y[i + 1, j] - y[i, j]) / h0
            slope1 = (y[i + 2, j] - y[i + 1, j]) / h1
            out[i, j] = 2.0 * (slope1 - slope0) / (h0 + h1)
    return out


@njit(cache=True, nogil=True)
def _roughness(t: np.ndarray, y: np.ndarray) -> float:
    """:func:`roughness` of y (n, dof) at t (n)."""
    acc = _second_derivatives(t, y)
    total = 0.0
    for i in range(acc.shape[0]):
        row = 0.0
        for j in range(acc.shape[1]):
            row += acc[i, j] * acc[i, j]
        total += row * ((t[i + 2] - t[i]) / 2.0)
    return total


def path_length(values: np.ndarray) -> float:
    """Σ ‖yᵢ₊₁ − yᵢ‖: length of the polyline through the samples [u] (joint space: rad)."""
    y = _as_2d(values)
    return float(np.sum(np.linalg.norm(np.diff(y, axis=0), axis=1)))


def default_weights(n: int, endpoint_weight: float = ENDPOINT_WEIGHT) -> np.ndarray:
    """Per-sample weights: 1, with the first and last raised to ``endpoint_weight``."""
    if n < 2:
        raise TrajectoryError("weights need at least 2 samples")
    if not np.isfinite(endpoint_weight) or endpoint_weight <= 0:
        raise TrajectoryError(f"endpoint_weight must be positive, got {endpoint_weight}")
    w = np.ones(n)
    w[0] = w[-1] = endpoint_weight
    return w


def raise_weights(times: np.ndarray, weights: np.ndarray, intervals: Iterable[Interval],
                  factor: float = FAILURE_WEIGHT) -> np.ndarray:
    """A copy of ``weights`` multiplied by ``factor`` at every time in any ``[t0, t1]`` [s].

    This is how the teacher's "it failed here" feedback tightens the distance function,
    so the next proposal follows the demonstration more closely at those times.
    """
    t = np.asarray(times, dtype=float)
    w = np.array(weights, dtype=float)
    if not np.isfinite(factor) or factor < 1:
        raise TrajectoryError(f"failure weight factor must be >= 1, got {factor}")
    for interval in intervals:
        t0, t1 = (float(x) for x in interval)
        if not (np.isfinite(t0) and np.isfinite(t1)) or t1 < t0:
            raise TrajectoryError(f"failure interval [{t0}, {t1}] must be finite with t0 <= t1")
        w[(t >= t0) & (t <= t1)] *= factor
    return w


def weighted_rms_distance(values: np.ndarray, reference: np.ndarray,
                          weights: np.ndarray | None = None) -> float:
    """sqrt(Σᵢ wᵢ ‖yᵢ − gᵢ‖² / n) between two equally sampled trajectories [u]."""
    a, b = _as_2d(values), _as_2d(reference)
    if a.shape != b.shape:
        raise TrajectoryError(f"cannot compare trajectories of shapes {a.shape} and {b.shape}")
    w = np.ones(a.shape[0]) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (a.shape[0],):
        raise TrajectoryError(f"{w.size} weights for {a.shape[0]} samples")
    return float(np.sqrt(np.sum(w * np.sum((a - b) ** 2, axis=1)) / a.shape[0]))
