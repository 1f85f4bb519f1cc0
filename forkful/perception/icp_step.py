"""One point-to-plane ICP step, compiled: weighted normal equations and their solve.

For matched pairs (source point s, model point q with normal n) the residual is
r = (s - q)·n, and a small motion (ω, t) changes it by (s × n)·ω + n·t. Each pair is
weighted by Tukey's biweight w = (1 - (r/c)²)² for |r| < c, else 0, so a wrong match
far from the surface pulls nothing; the 6 × 6 system Σ w aaᵀ δ = -Σ w a r is solved by
Cholesky. No BLAS call: nothing here spawns threads for a solve this small.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def transform(T: np.ndarray, points: np.ndarray, out: np.ndarray) -> None:
    """out = points (m, 3) moved by the rigid transform T (4, 4)."""
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        for r in range(3):
            out[i, r] = T[r, 0] * x + T[r, 1] * y + T[r, 2] * z + T[r, 3]


@njit(cache=True)
def step(src: np.ndarray, dist: np.ndarray, idx: np.ndarray, model_points: np.ndarray,
         model_normals: np.ndarray, keep_below: float, c: float, delta: np.ndarray
         ) -> tuple[float, int]:
    """The Tukey-weighted Gauss-Newton step δ = (ω, t) into ``delta``; returns the RMS
    residual [m] of the pairs used and their count. Pairs farther apart than
    ``keep_below`` [m] (the trimmed share and the gate) are left out."""
    A = np.zeros((6, 6))
    b = np.zeros(6)
    a = np.empty(6)
    sq, used = 0.0, 0
    for i in range(src.shape[0]):
        d = dist[i]
        if not d <= keep_below:  # also drops the inf of unmatched points
            continue
        j = idx[i]
        sx, sy, sz = src[i, 0], src[i, 1], src[i, 2]
        nx, ny, nz = model_normals[j, 0], model_normals[j, 1], model_normals[j, 2]
        r = ((sx - model_points[j, 0]) * nx + (sy - model_points[j, 1]) * ny
             + (sz - model_points[j, 2]) * nz)
        u = r / c
        if u * u >= 1.0:
            continue
        w = (1.0 - u * u) ** 2
        a[0], a[1], a[2] = sy * nz - sz * ny, sz * nx - sx * nz, sx * ny - sy * nx
        a[3], a[4], a[5] = nx, ny, nz
        for p in range(6):
            wa = w * a[p]
            b[p] -= wa * r
            for q in range(p + 1):
                A[p, q] += wa * a[q]
        sq += r * r
        used += 1
    if used < 6:
        delta[:] = 0.0
        return np.inf, used
    for p in range(6):  # Cholesky of the (symmetric) lower triangle, then two solves
        for q in range(p + 1):
            s = A[p, q]
            for k in range(q):
                s -= A[p, k] * A[q, k]
            A[p, q] = np.sqrt(max(s, 1e-18)) if p == q else s / A[q, q]
    for p in range(6):
        s = b[p]
        for k in range(p):
            s -= A[p, k] * delta[k]
        delta[p] = s / A[p, p]
    for p in range(5, -1, -1):
        s = delta[p]
        for k in range(p + 1, 6):
            s -= A[k, p] * delta[k]
        delta[p] = s / A[p, p]
    return np.sqrt(sq / used), used


@njit(cache=True)
def motion(delta: np.ndarray, out: np.ndarray) -> None:
    """The rigid transform (4, 4) of rotation vector delta[:3] [rad], translation
    delta[3:] [m] (Rodrigues)."""
    wx, wy, wz = delta[0], delta[1], delta[2]
    theta = np.sqrt(wx * wx + wy * wy + wz * wz)
    out[:, :] = 0.0
    out[3, 3] = 1.0
    if theta < 1e-12:
        out[0, 0] = out[1, 1] = out[2, 2] = 1.0
    else:
        x, y, z = wx / theta, wy / theta, wz / theta
        c, s = np.cos(theta), np.sin(theta)
        v = 1.0 - c
        out[0, 0], out[0, 1], out[0, 2] = c + x * x * v, x * y * v - z * s, x * z * v + y * s
        out[1, 0], out[1, 1], out[1, 2] = y * x * v + z * s, c + y * y * v, y * z * v - x * s
        out[2, 0], out[2, 1], out[2, 2] = z * x * v - y * s, z * y * v + x * s, c + z * z * v
    out[0, 3], out[1, 3], out[2, 3] = delta[3], delta[4], delta[5]
