"""The smoothing step's compiled pentadiagonal kernels against LAPACK and dense algebra."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import cholesky_banded, solve_triangular, solveh_banded

from forkful.errors import SmoothingError
from forkful.teaching.banded import (
    PentaCholesky,
    _forward,
    second_differences,
    spline_residual,
    spread,
)
from forkful.teaching.smoothing import SplineSystem


def _spd(m: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random symmetric positive definite pentadiagonal matrix's three diagonals."""
    rng = np.random.default_rng(seed)
    a1, a2 = rng.uniform(-1, 1, m - 1), rng.uniform(-1, 1, m - 2)
    return 4.0 + rng.uniform(0, 1, m), a1, a2


def _dense(a0: np.ndarray, a1: np.ndarray, a2: np.ndarray) -> np.ndarray:
    return np.diag(a0) + np.diag(a1, -1) + np.diag(a1, 1) + np.diag(a2, -2) + np.diag(a2, 2)


def _q(system: SplineSystem) -> np.ndarray:
    """Q (n, n-2) as a dense matrix."""
    q = np.zeros((system.n, system.n - 2))
    for j in range(system.n - 2):
        q[j:j + 3, j] = system.q0[j], system.q1[j], system.q2[j]
    return q


@pytest.mark.parametrize("m", [3, 4, 50, 997])
def test_solves_agree_with_lapack(m: int) -> None:
    a0, a1, a2 = _spd(m, seed=m)
    b = np.random.default_rng(1).normal(size=(3, m))
    chol = PentaCholesky(a0, a1, a2)
    lower = np.vstack([a0, np.append(a1, 0.0), np.append(a2, [0.0, 0.0])])
    np.testing.assert_allclose(chol.solve(b), solveh_banded(lower, b.T, lower=True).T,
                               rtol=1e-12, atol=1e-14)
    factor = cholesky_banded(lower, lower=True)  # L's diagonals, as LAPACK's dpbtrf
    np.testing.assert_allclose(chol.l0, factor[0], rtol=1e-13)
    l_dense = np.diag(factor[0]) + np.diag(factor[1, :-1], -1) + np.diag(factor[2, :-2], -2)
    half = np.empty_like(b)  # L⁻¹ b, the forward half the fused residual runs
    _forward(chol.inv0, chol.l1, chol.l2, b, half)
    np.testing.assert_allclose(half, solve_triangular(l_dense, b.T, lower=True).T,
                               rtol=1e-12, atol=1e-14)


def test_a_matrix_that_is_not_positive_definite_is_refused() -> None:
    a0, a1, a2 = _spd(20, seed=3)
    a0[7] = -1.0
    with pytest.raises(SmoothingError, match="positive definite"):
        PentaCholesky(a0, a1, a2)
    assert not spline_residual(a0, a1, np.zeros(20), np.zeros(19), np.zeros(18), np.ones(22),
                               np.ones(20), np.ones(20), np.ones(20), 0.0,
                               np.ones((1, 20)), np.empty((1, 20)))[0]


def test_second_differences_and_spread_are_q_transposed_and_q() -> None:
    rng = np.random.default_rng(5)
    system = SplineSystem(np.cumsum(rng.uniform(0.01, 0.1, 40)), rng.uniform(0.5, 2.0, 40))
    q = _q(system)
    y, g = rng.normal(size=(2, 40)), rng.normal(size=(2, 38))
    np.testing.assert_allclose(second_differences(system.q0, system.q1, system.q2, y),
                               (q.T @ y.T).T, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(spread(system.q0, system.q1, system.q2, g), (q @ g.T).T,
                               rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize("lam", [0.0, 1e-4, 0.3, 50.0])
def test_one_call_residual_is_the_step_by_step_one(lam: float) -> None:
    """γ, γᵀMγ and ‖L⁻¹Mγ‖² from the fused kernel equal dense algebra's."""
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.01, 0.05, 60))
    system = SplineSystem(t, rng.uniform(0.5, 2.0, 60))
    y = rng.normal(size=(3, 60))
    b = system.qt(y)
    gamma = np.empty_like(b)
    positive, gmg, zz = spline_residual(system.r0, system.r1, system.m0, system.m1,
                                        system.m2, system.d, system.q0, system.q1,
                                        system.q2, lam, b, gamma)
    q, w_inv = _q(system), np.diag(system.d)
    r = _dense(system.r0, system.r1, np.zeros(system.n - 4))
    m = q.T @ w_inv @ q
    a = r + lam * m
    expected = np.linalg.solve(a, b.T)
    assert positive
    np.testing.assert_allclose(gamma, expected.T, rtol=1e-9, atol=1e-12)
    assert gmg == pytest.approx(float(np.sum(expected * (m @ expected))), rel=1e-9)
    z = solve_triangular(np.linalg.cholesky(a), m @ expected, lower=True)
    assert zz == pytest.approx(float(np.sum(z * z)), rel=1e-8)
    f, df, _ = system.residual(lam, b)
    assert f == pytest.approx(lam**2 * gmg, rel=1e-12)
    if lam > 0:  # dF/dλ against a central difference
        h = lam * 1e-5
        slope = (system.residual(lam + h, b)[0] - system.residual(lam - h, b)[0]) / (2 * h)
        assert df == pytest.approx(slope, rel=1e-3)  # (F nears the line at 50: rounding)
