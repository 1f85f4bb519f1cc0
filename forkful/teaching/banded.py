"""Compiled kernels for the smoothing step's symmetric pentadiagonal systems (numba).

LAPACK's general banded routines (``dpbtrf`` / ``dpbtrs``) spend most of their time
on per-call and per-column overhead at bandwidth 2: about 100-150 µs each for
n = 2000. These loops do the same arithmetic in a few microseconds. A matrix is its
three diagonals: ``a0`` (m), ``a1`` (m-1, A[i+1, i]) and ``a2`` (m-2, A[i+2, i]).
Right-hand sides are rows of a (k, m) array. ``tests/teaching/test_banded.py``
checks every kernel against LAPACK (SciPy's ``solveh_banded``). They release the GIL:
a replica's other requests go on while one computes its next proposal.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from forkful.errors import SmoothingError


@njit(cache=True, nogil=True)
def _cholesky(a0: np.ndarray, a1: np.ndarray, a2: np.ndarray,
              l0: np.ndarray, l1: np.ndarray, l2: np.ndarray) -> bool:
    """A = L Lᵀ with L lower triangular, bandwidth 2; False if A is not positive definite."""
    m = a0.size
    for i in range(m):
        d = a0[i]
        if i >= 2:
            l2[i - 2] = a2[i - 2] / l0[i - 2]
            d -= l2[i - 2] * l2[i - 2]
        if i >= 1:
            s = a1[i - 1]
            if i >= 2:
                s -= l2[i - 2] * l1[i - 2]
            l1[i - 1] = s / l0[i - 1]
            d -= l1[i - 1] * l1[i - 1]
        if not d > 0.0:
            return False
        l0[i] = np.sqrt(d)
    return True


@njit(cache=True, nogil=True)
def _factor(a0: np.ndarray, a1: np.ndarray, a2: np.ndarray
            ) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """L's diagonals (l0, l1, l2) and 1 / l0, and whether A was positive definite."""
    m = a0.size
    l0, l1, l2 = np.empty(m), np.empty(max(m - 1, 0)), np.empty(max(m - 2, 0))
    if not _cholesky(a0, a1, a2, l0, l1, l2):
        return False, l0, l1, l2, l0  # (L unfinished: nothing to invert)
    return True, l0, l1, l2, 1.0 / l0


# The solves walk i outermost and the k right-hand sides innermost: each column's
# recurrence is latency-bound, and interleaving k independent ones keeps the pipeline
# full. Reciprocals of the diagonal turn every division into a multiplication.

@njit(cache=True, nogil=True)
def _forward(inv0: np.ndarray, l1: np.ndarray, l2: np.ndarray, b: np.ndarray,
             out: np.ndarray) -> None:
    """out = L⁻¹ b for the rows of b (k, m)."""
    k, m = b.shape
    for i in range(m):
        for r in range(k):
            s = b[r, i]
            if i >= 1:
                s -= l1[i - 1] * out[r, i - 1]
            if i >= 2:
                s -= l2[i - 2] * out[r, i - 2]
            out[r, i] = s * inv0[i]


@njit(cache=True, nogil=True)
def _backward(inv0: np.ndarray, l1: np.ndarray, l2: np.ndarray, y: np.ndarray,
              out: np.ndarray) -> None:
    """out = L⁻ᵀ y for the rows of y (k, m)."""
    k, m = y.shape
    for i in range(m - 1, -1, -1):
        for r in range(k):
            s = y[r, i]
            if i + 1 < m:
                s -= l1[i] * out[r, i + 1]
            if i + 2 < m:
                s -= l2[i] * out[r, i + 2]
            out[r, i] = s * inv0[i]


@njit(cache=True, nogil=True)
def second_differences(q0: np.ndarray, q1: np.ndarray, q2: np.ndarray,
                       y: np.ndarray) -> np.ndarray:
    """Qᵀ y for the rows of y (k, n): (k, n-2), Q's columns being (q0, q1, q2) at rows
    j, j+1, j+2."""
    k, n = y.shape
    out = np.empty((k, n - 2))
    for r in range(k):
        for j in range(n - 2):
            out[r, j] = q0[j] * y[r, j] + q1[j] * y[r, j + 1] + q2[j] * y[r, j + 2]
    return out


@njit(cache=True, nogil=True)
def spread(q0: np.ndarray, q1: np.ndarray, q2: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Q γ for the rows of γ (k, n-2): (k, n)."""
    k, m = g.shape
    out = np.zeros((k, m + 2))
    for r in range(k):
        for j in range(m):
            v = g[r, j]
            out[r, j] += q0[j] * v
            out[r, j + 1] += q1[j] * v
            out[r, j + 2] += q2[j] * v
    return out


@njit(cache=True, nogil=True)
def spline_matrices(h: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, ...]:
    """The diagonals of Q (q0, q1, q2: column j at rows j, j+1, j+2), of R (r0, r1) and
    of M = Qᵀ W⁻¹ Q (m0, m1, m2), from the time steps ``h`` (n-1) [s] and W⁻¹'s
    diagonal ``d`` (n): the same arithmetic as the numpy expressions in their comments."""
    m = h.size - 1
    q0, q1, q2, r0, m0 = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    r1, m1, m2 = np.empty(max(m - 1, 0)), np.empty(max(m - 1, 0)), np.empty(max(m - 2, 0))
    for j in range(m):
        q0[j] = 1.0 / h[j]  # 1 / h[:-1]
        q2[j] = 1.0 / h[j + 1]  # 1 / h[1:]
        q1[j] = -q0[j] - q2[j]
        r0[j] = (h[j] + h[j + 1]) / 3.0  # (h[:-1] + h[1:]) / 3
        # d[:-2] q0² + d[1:-1] q1² + d[2:] q2²
        m0[j] = d[j] * (q0[j] * q0[j]) + d[j + 1] * (q1[j] * q1[j]) + d[j + 2] * (q2[j] * q2[j])
    for j in range(m - 1):
        r1[j] = h[j + 1] / 6.0  # h[1:-1] / 6
        # d[1:-2] q1[:-1] q0[1:] + d[2:-1] q2[:-1] q1[1:]
        m1[j] = d[j + 1] * q1[j] * q0[j + 1] + d[j + 2] * q2[j] * q1[j + 1]
    for j in range(m - 2):
        m2[j] = d[j + 2] * q2[j] * q0[j + 2]  # d[2:-2] q2[:-2] q0[2:]
    return q0, q1, q2, r0, r1, m0, m1, m2


@njit(cache=True, nogil=True)
def spline_residual(r0: np.ndarray, r1: np.ndarray, m0: np.ndarray, m1: np.ndarray,
                    m2: np.ndarray, d: np.ndarray, q0: np.ndarray, q1: np.ndarray,
                    q2: np.ndarray, lam: float, b: np.ndarray, gamma: np.ndarray
                    ) -> tuple[bool, float, float]:
    """One λ of the smoothing step in one call: γ = (R + λM)⁻¹ b into ``gamma`` (k, m),
    then γᵀMγ = ‖W^(-1/2) Q γ‖² and ‖L⁻¹ M γ‖² (L Lᵀ = R + λM). False (and zeros) if
    R + λM is not positive definite. The same arithmetic as :class:`PentaCholesky` and
    the kernels above called one by one (seven calls, and the arrays between them), only
    the two sums run in order where numpy's are pairwise."""
    positive, _, l1, l2, inv0 = _factor(r0 + lam * m0, r1 + lam * m1, lam * m2)
    if not positive:
        return False, 0.0, 0.0
    m = r0.size
    y = np.empty_like(b)
    _forward(inv0, l1, l2, b, y)
    _backward(inv0, l1, l2, y, gamma)
    qg = spread(q0, q1, q2, gamma)
    k, n = qg.shape
    gmg = 0.0
    for r in range(k):
        for i in range(n):
            v = qg[r, i]
            gmg += d[i] * (v * v)  # γᵀMγ = Σ dᵢ (Qγ)ᵢ², dᵢ = 1/wᵢ
            qg[r, i] = d[i] * v  # W⁻¹ Q γ, for M γ = Qᵀ W⁻¹ Q γ
    _forward(inv0, l1, l2, second_differences(q0, q1, q2, qg), y)
    zz = 0.0
    for r in range(k):
        for i in range(m):
            zz += y[r, i] * y[r, i]
    return True, gmg, zz


class PentaCholesky:
    """The Cholesky factor of a symmetric positive definite pentadiagonal matrix."""

    def __init__(self, a0: np.ndarray, a1: np.ndarray, a2: np.ndarray) -> None:
        positive, self.l0, self.l1, self.l2, self.inv0 = _factor(
            *(np.ascontiguousarray(a, dtype=float) for a in (a0, a1, a2)))
        if not positive:
            raise SmoothingError("the spline system is not positive definite (bad weights?)")

    def solve(self, b: np.ndarray) -> np.ndarray:
        """A⁻¹ b for right-hand sides in the rows of b (k, m)."""
        b = np.ascontiguousarray(b, dtype=float)
        y = np.empty_like(b)
        _forward(self.inv0, self.l1, self.l2, b, y)
        x = np.empty_like(b)
        _backward(self.inv0, self.l1, self.l2, y, x)
        return x
