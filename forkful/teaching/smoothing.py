"""The exact PSPS optimisation step: the smoothest trajectory within δ of the demonstration.

Given samples y (n, k) at times t, weights w and a distance δ, find

    minimise  ∫ ‖g''(t)‖² dt   subject to   Σᵢ wᵢ ‖yᵢ − g(tᵢ)‖² ≤ n δ².

The answer is the natural cubic smoothing spline through the sample times whose
smoothing parameter λ makes the constraint active (Reinsch 1967): g minimises
Σ wᵢ ‖yᵢ − gᵢ‖² + λ ∫ ‖g''‖². In Reinsch's form, with γ the second derivatives at
the interior knots, Q the (n, n-2) second-difference matrix and R the (n-2, n-2)
tridiagonal spline matrix (Green & Silverman 1994, section 2.3),

    (R + λ Qᵀ W⁻¹ Q) γ = Qᵀ y,        g = y − λ W⁻¹ Q γ,        ∫ g''² = γᵀ R γ,

a pentadiagonal SPD solve: O(n) per λ, one factorisation shared by all k columns
(compiled kernels in :mod:`forkful.teaching.banded`).
The weighted residual F(λ) = λ² γᵀ Qᵀ W⁻¹ Q γ rises monotonically from 0 (λ = 0: the
demonstration) to the least-squares straight line's (λ → ∞). λ is found by Newton's
method on F(λ)^(-1/2) = (nδ²)^(-1/2), started from a point that is provably left of
the root and safeguarded by a bracket, so it converges in a handful of solves.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from forkful.errors import SmoothingError
from forkful.teaching.banded import (
    PentaCholesky,
    second_differences,
    spline_matrices,
    spline_residual,
    spread,
)
from forkful.teaching.step_cache import StepCache

Status = Literal["demonstration", "exact", "line"]
MAX_STEP = 1e4  # the λ search's largest step, as a factor
LOG_MAX_STEP = float(np.log(MAX_STEP))


@dataclass(frozen=True)
class SmoothingResult:
    """One δ-step's answer: ``values`` (n, k), the λ used (0 = the demonstration,
    inf = the least-squares line), the distance reached, Newton iterations, and how
    the answer was found."""

    values: np.ndarray
    lam: float
    distance: float
    iterations: int
    status: Status


class SplineSystem:
    """The banded matrices of a natural cubic smoothing spline on fixed times and weights."""

    def __init__(self, times: np.ndarray, weights: np.ndarray | None = None) -> None:
        t = np.asarray(times, dtype=float)
        if t.ndim != 1 or t.size < 4:
            raise SmoothingError(f"the smoothing step needs at least 4 samples, got {t.size}")
        h = np.diff(t)
        if not (h.min() > 0 and h.max() < np.inf):  # (False for a NaN)
            i = int(np.flatnonzero(~(h > 0))[0])
            raise SmoothingError(
                f"times must be strictly increasing (repeated or decreasing at index {i + 1})"
            )
        w = np.ones(t.size) if weights is None else np.asarray(weights, dtype=float)
        if w.shape != t.shape or not (w.min() > 0 and w.max() < np.inf):
            raise SmoothingError("weights must be one positive finite number per sample")
        self.times, self.weights, self.n = t, w, t.size
        self.d = 1.0 / w  # W⁻¹
        # Q's three non-zero diagonals (column j has entries at rows j, j+1, j+2); R,
        # tridiagonal, (h_j + h_{j+1}) / 3 on the diagonal and h_{j+1} / 6 beside it; and
        # M = Qᵀ W⁻¹ Q, pentadiagonal.
        (self.q0, self.q1, self.q2, self.r0, self.r1,
         self.m0, self.m1, self.m2) = spline_matrices(h, self.d)

    # Internally columns are rows: arrays are (k, n) C-contiguous, so every column's
    # recurrences in the banded solves run over contiguous memory.

    def qt(self, y: np.ndarray) -> np.ndarray:
        """Qᵀ y for yᵀ (k, n): the scaled second differences, (k, n-2)."""
        return second_differences(self.q0, self.q1, self.q2, np.ascontiguousarray(y))

    def q(self, gamma: np.ndarray) -> np.ndarray:
        """Q γ for γᵀ (k, n-2), (k, n)."""
        return spread(self.q0, self.q1, self.q2, np.ascontiguousarray(gamma))

    def factor(self, lam: float) -> PentaCholesky:
        """The Cholesky factor of R + λ M (pentadiagonal, SPD for every λ >= 0)."""
        return PentaCholesky(self.r0 + lam * self.m0, self.r1 + lam * self.m1, lam * self.m2)

    def solve(self, lam: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Smoothing spline at λ for yᵀ (k, n): knot values gᵀ (k, n) and γᵀ (k, n-2)."""
        gamma = self.factor(lam).solve(self.qt(y))
        return self.values(lam, y, gamma), gamma

    def residual(self, lam: float, b: np.ndarray) -> tuple[float, float, np.ndarray]:
        """F(λ) = Σ wᵢ‖rᵢ‖², dF/dλ and γ, for b = Qᵀ y.

        With A = R + λM = L Lᵀ, F = λ² γᵀMγ and dF/dλ = 2λ γᵀMγ − 2λ² ‖L⁻¹ Mγ‖²: one
        factorisation, one solve and one triangular half-solve, in one compiled call.
        """
        b = np.ascontiguousarray(b, dtype=float)
        gamma = np.empty_like(b)
        positive, gmg, zz = spline_residual(self.r0, self.r1, self.m0, self.m1, self.m2,
                                            self.d, self.q0, self.q1, self.q2, float(lam),
                                            b, gamma)
        if not positive:
            raise SmoothingError("the spline system is not positive definite (bad weights?)")
        if lam == 0.0:
            return 0.0, 0.0, gamma
        return lam**2 * gmg, 2 * lam * gmg - 2 * lam**2 * zz, gamma

    def values(self, lam: float, y: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """Knot values g = y − λ W⁻¹ Q γ from a solved γ (all (k, ·))."""
        return y - lam * self.d * self.q(gamma)


def _columns(values: np.ndarray) -> np.ndarray:
    """(n,) or (n, k) values as a (k, n) C-contiguous array."""
    y = np.asarray(values, dtype=float)
    return np.ascontiguousarray((y[:, None] if y.ndim == 1 else y).T)


def smoothing_spline(times: np.ndarray, values: np.ndarray, weights: np.ndarray | None,
                     lam: float) -> np.ndarray:
    """Knot values of the natural cubic spline minimising Σ wᵢ‖yᵢ − gᵢ‖² + λ ∫‖g''‖²."""
    if not np.isfinite(lam) or lam < 0:
        raise SmoothingError(f"lam must be finite and >= 0, got {lam}")
    system = SplineSystem(times, weights)
    return system.solve(lam, _columns(values))[0].T.reshape(np.shape(values))


def least_squares_line(times: np.ndarray, values: np.ndarray,
                       weights: np.ndarray | None = None) -> np.ndarray:
    """The weighted least-squares straight line through (t, y), column by column."""
    t = np.asarray(times, dtype=float)
    w = np.ones(t.size) if weights is None else np.asarray(weights, dtype=float)
    return _line_fit(t, _columns(values), w)[0].T.reshape(np.shape(values))


@njit(cache=True, nogil=True)
def _line_fit(t: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, float]:
    """The weighted least-squares line ℓ through each row of y (k, n) at times t, and
    its weighted residual Σ wᵢ ‖yᵢ − ℓᵢ‖²."""
    k, n = y.shape
    sw = tw = 0.0
    for i in range(n):
        sw += w[i]
        tw += w[i] * t[i]
    tm = tw / sw
    sdd = 0.0
    for i in range(n):
        sdd += w[i] * (t[i] - tm) ** 2
    line = np.empty((k, n))
    f = 0.0
    for r in range(k):
        yw = 0.0
        for i in range(n):
            yw += w[i] * y[r, i]
        ym = yw / sw
        sdy = 0.0
        for i in range(n):
            sdy += w[i] * (t[i] - tm) * (y[r, i] - ym)
        slope = sdy / sdd
        for i in range(n):
            line[r, i] = ym + (t[i] - tm) * slope
            e = y[r, i] - line[r, i]
            f += w[i] * e * e
    return line, f


def spline_energy(times: np.ndarray, values: np.ndarray) -> float:
    """∫‖g''‖² dt of the natural cubic spline interpolating ``values`` at ``times``.

    Among all twice-differentiable curves through those values this one has the least
    energy, so it is the fair roughness of any set of knot values.
    """
    system = SplineSystem(times)
    b = system.qt(_columns(values))
    gamma = system.factor(0.0).solve(b)
    return float(np.sum(gamma * b))  # γᵀ R γ with R γ = Qᵀ y


@dataclass(frozen=True)
class _Prepared:
    """What a δ-step computes before its λ search: the spline system, the values as
    columns ``y`` (k, n), b = Qᵀ y, and the least-squares line with its residual F."""

    system: SplineSystem
    y: np.ndarray
    b: np.ndarray
    line: np.ndarray
    f_line: float


def _prepare(times: np.ndarray, values: np.ndarray, weights: np.ndarray | None) -> _Prepared:
    y = _columns(values)
    system = SplineSystem(times, weights)
    if y.shape[1] != system.n or not np.all(np.isfinite(y)):
        raise SmoothingError(f"values must be finite with {system.n} rows, got shape "
                             f"{np.shape(values)}")
    line, f_line = _line_fit(system.times, y, system.weights)
    b = system.qt(y)
    for array in (y, b, line):  # shared by the steps that find them kept
        array.flags.writeable = False
    return _Prepared(system, y, b, line, f_line)


#: The preparations of the last few demonstrations' steps (see step_cache.py).
_PREPARED: StepCache[_Prepared] = StepCache()


def smooth_to_distance(times: np.ndarray, values: np.ndarray, weights: np.ndarray | None,
                       delta: float, rtol: float = 1e-8, max_iterations: int = 100,
                       lam0: float | None = None) -> SmoothingResult:
    """The exact PSPS step: least ∫‖g''‖² subject to sqrt(Σ wᵢ‖yᵢ − gᵢ‖² / n) ≤ δ.

    ``delta`` ≤ 0 returns the demonstration; a ``delta`` at or beyond the
    least-squares line's distance returns that line. Otherwise the distance equals
    ``delta`` to ``rtol`` (relative, on the squared distance), or as closely as F can be
    computed where that is coarser: at large λ, R + λM is ill-conditioned, and on a
    2000-sample, 100 Hz demonstration F is good to about 2·10⁻⁵ (checked against
    extended precision). The search stops once the best λ's F is within the rounding
    seen in F's computed values (where they fall out of order) of the target, instead of
    bisecting that rounding (it took up to 30 solves where 7 do). It also stops after a
    Newton step taken from within √(rtol/100) of the target that lands within that too:
    were F exact, the step would have landed within rtol (Newton's error is quadratic,
    taken with a constant up to 100), so what it missed by is rounding (ten steps of a
    session on a 2000 x 5 demonstration, where F is good to about 10⁻⁷-10⁻⁶: 43 solves
    instead of 71). ``lam0``
    is an optional first guess of λ (the previous proposal's): the answer is the same,
    only sooner. What does not depend on δ (the spline system, the line) is kept for the
    next step of the same read-only times and values under equal weights (a session's:
    ``step_cache.py``).
    """
    shape = np.shape(values)
    prepared = _PREPARED.get(times, values, weights, _prepare)
    system, y = prepared.system, prepared.y
    n = system.n
    if not np.isfinite(delta):
        raise SmoothingError(f"delta must be a finite number, got {delta}")

    def result(g: np.ndarray, lam: float, it: int, status: Status) -> SmoothingResult:
        dist = float(np.sqrt(np.sum(system.weights * (y - g) ** 2) / n))
        return SmoothingResult(g.T.reshape(shape), lam, dist, it, status)

    if delta <= 0:
        return result(y.copy(), 0.0, 0, "demonstration")
    target = n * delta**2
    f_line = prepared.f_line
    if f_line <= target:
        status: Status = "line" if f_line > 0 else "demonstration"
        return result((prepared.line if f_line > 0 else y).copy(), float("inf"), 0, status)

    b = prepared.b
    if lam0 is not None and np.isfinite(lam0) and lam0 > 0:
        lam = float(lam0)
    else:
        # F(λ) <= λ² γ(0)ᵀ M γ(0) (γᵀMγ falls as λ grows): this guess is left of the root.
        gamma0 = system.factor(0.0).solve(b)
        lam = float(np.sqrt(target / float(np.sum(system.d * system.q(gamma0) ** 2))))
    lo, hi = 0.0, float("inf")
    f_lo, f_hi = 0.0, float("inf")  # F as computed at lo and hi
    noise = 0.0  # how far computed values of F have been seen out of their order, relative
    best: tuple[float, float, np.ndarray | None] = (float("inf"), lam, None)
    near = float(np.sqrt(rtol / 100))  # a Newton step from within this lands within rtol
    newton_from_near = False  # whether this λ is a Newton step from within ``near``
    for iteration in range(1, max_iterations + 1):
        f, df, gamma = system.residual(lam, b)
        if abs(f - target) < best[0]:
            best = (abs(f - target), lam, gamma)
        # F rises with λ; a computed value that does not (below the bracket's lower end
        # or above its upper end) is rounding: R + λM is ill-conditioned at large λ. By
        # how much, relative to F, tells how closely F can be computed.
        off = max(f_lo - f, f - f_hi, 0.0)
        noise = max(noise, off / max(f, f_lo)) if off > 0 else noise
        if f < target:
            lo, f_lo = lam, f
        else:
            hi, f_hi = lam, f
        # Done when δ is met, as closely as F can be computed, or the bracket is tight.
        # Rounding alone is not enough: seen near the line's plateau, far from δ, it
        # once ended the search at a quarter of δ.
        f_near = abs(f - target) <= near * target
        if (best[0] <= max(rtol, noise) * target or (newton_from_near and f_near)
                or (np.isfinite(hi) and hi - lo <= 1e-11 * hi)):
            _, lam, best_gamma = best
            assert best_gamma is not None
            return result(system.values(lam, y, best_gamma), lam, iteration, "exact")
        # Newton on log F against log λ, at most a factor MAX_STEP a step (over a plateau
        # of F it would leap by 10^25) and inside the bracket; after rounding, or outside
        # the bracket, bisect in log λ.
        slope = lam * df / f if f > 0 else 0.0
        log_step = -float(np.log(f / target)) / slope if slope > 0 and off == 0.0 else np.nan
        step = lam * float(np.exp(min(max(log_step, -LOG_MAX_STEP), LOG_MAX_STEP)))
        newton = bool(np.isfinite(step)) and lo < step < hi
        newton_from_near = f_near and newton
        if newton:
            lam = step
        elif np.isfinite(hi):
            lam = float(np.sqrt(lo * hi)) if lo > 0 else hi / MAX_STEP
        else:
            lam = lam * MAX_STEP
    raise SmoothingError(
        f"the λ search did not reach δ = {delta} within {max_iterations} iterations"
    )
