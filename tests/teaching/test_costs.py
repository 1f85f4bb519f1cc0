from __future__ import annotations

import numpy as np
import pytest

from forkful.errors import TrajectoryError
from forkful.teaching.costs import (
    default_weights,
    path_length,
    raise_weights,
    roughness,
    second_derivatives,
    weighted_rms_distance,
)


def test_second_derivative_is_exact_for_quadratics_on_uneven_times() -> None:
    t = np.cumsum(np.random.default_rng(0).uniform(0.05, 0.2, 30))
    y = np.column_stack([3 * t**2 - t, -0.5 * t**2])
    np.testing.assert_allclose(second_derivatives(t, y), np.tile([6.0, -1.0], (28, 1)),
                               rtol=1e-8)


def test_roughness_approximates_the_integral() -> None:
    t = np.linspace(0.0, 1.0, 101)
    # y = t^2: y'' = 2, so each interior sample adds 4 * its time span.
    assert roughness(t, t**2) == pytest.approx(4.0 * (1.0 - 0.01))
    # sin(2 pi t): ∫ y''^2 = (2 pi)^4 / 2 over one period.
    t = np.linspace(0.0, 1.0, 2001)
    assert roughness(t, np.sin(2 * np.pi * t)) == pytest.approx((2 * np.pi) ** 4 / 2, rel=1e-3)
    # Units: positions in rad, times in s -> rad^2/s^3; doubling time halves... by 8.
    assert roughness(2 * t, np.sin(2 * np.pi * t)) == pytest.approx(
        roughness(t, np.sin(2 * np.pi * t)) / 8)
    assert roughness(t, 5 * t + 1) == pytest.approx(0.0, abs=1e-12)


def test_roughness_is_the_sum_over_second_derivatives() -> None:
    """The compiled sum equals the definition written with :func:`second_derivatives`,
    on uneven times, for a table, a transposed view and one column."""
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.005, 0.05, 500))
    y = rng.normal(size=(500, 5)).cumsum(axis=0)
    span = (t[2:] - t[:-2]) / 2.0
    for values in (y, np.ascontiguousarray(y.T).T, y[:, 2]):
        expected = float(np.sum(np.sum(second_derivatives(t, values) ** 2, axis=1) * span))
        assert roughness(t, values) == pytest.approx(expected, rel=1e-12)
    with pytest.raises(TrajectoryError, match="rows"):
        roughness(t, y[:-1])


def test_path_length() -> None:
    assert path_length(np.array([[0, 0], [3, 4], [3, 5]])) == pytest.approx(6.0)


def test_weighted_rms_distance_matches_the_thesis_formula() -> None:
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(544, 2)), rng.normal(size=(544, 2))
    w = default_weights(544)
    expected = np.sqrt(np.sum(w * np.sum((a - b) ** 2, axis=1)) / 544)
    assert weighted_rms_distance(a, b, w) == pytest.approx(expected)
    assert weighted_rms_distance(a, a) == 0.0
    with pytest.raises(TrajectoryError, match="shapes"):
        weighted_rms_distance(a, b[:10])


def test_default_and_raised_weights() -> None:
    w = default_weights(6)
    np.testing.assert_array_equal(w, [100, 1, 1, 1, 1, 100])
    t = np.arange(6.0)
    np.testing.assert_array_equal(raise_weights(t, w, [(1.0, 2.5), (2.0, 3.0)], 10),
                                  [100, 10, 100, 10, 1, 100])
    with pytest.raises(TrajectoryError, match="t0 <= t1"):
        raise_weights(t, w, [(3.0, 1.0)])
    with pytest.raises(TrajectoryError, match="positive"):
        default_weights(6, endpoint_weight=0)
