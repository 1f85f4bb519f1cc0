"""The exact PSPS step against scipy, against its own constraint, and against all rivals."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import make_smoothing_spline

from forkful.errors import SmoothingError
from forkful.teaching.costs import default_weights, weighted_rms_distance
from forkful.teaching.smoothing import (
    least_squares_line,
    smooth_to_distance,
    smoothing_spline,
    spline_energy,
)
from forkful.teaching.worlds.synthetic import kinesthetic_demo


def _data(n: int, dof: int, seed: int = 0, uneven: bool = True):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.02, 0.2, n)) if uneven else np.arange(n) * 0.05
    y = np.column_stack([np.sin(t * (k + 1)) + 0.1 * rng.normal(size=n) for k in range(dof)])
    return t, y


@pytest.mark.parametrize("lam", [1e-6, 1e-3, 1e-1, 10.0, 1e3])
@pytest.mark.parametrize("dof", [1, 3])
def test_same_lambda_gives_scipys_curve(lam: float, dof: int) -> None:
    t, y = _data(150, dof, seed=dof)
    w = default_weights(t.size) * np.random.default_rng(9).uniform(0.5, 2.0, t.size)
    ours = smoothing_spline(t, y, w, lam)
    ref = make_smoothing_spline(t, y, w=w, lam=lam, axis=0)(t)
    assert np.max(np.abs(ours - ref)) <= 1e-8
    one = smoothing_spline(t, y[:, 0], w, lam)
    assert one.shape == (t.size,)
    np.testing.assert_allclose(one, ours[:, 0], atol=1e-12)


CASES = [
    ("uneven 1-D", *_data(60, 1, seed=1)),
    ("uneven 3-D", *_data(300, 3, seed=2)),
    ("kinesthetic 5 x 2000", kinesthetic_demo(n=2000, dof=5, rate_hz=100).times,
     np.array(kinesthetic_demo(n=2000, dof=5, rate_hz=100).positions)),
]


@pytest.mark.parametrize(("label", "t", "y"), CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("fraction", [1e-5, 1e-3, 0.01, 0.1, 0.5, 0.9, 0.999])
def test_distance_hits_delta(label: str, t: np.ndarray, y: np.ndarray, fraction: float) -> None:
    w = default_weights(t.size)
    line_distance = weighted_rms_distance(least_squares_line(t, y, w), y, w)
    delta = fraction * line_distance
    result = smooth_to_distance(t, y, w, delta)
    assert result.status == "exact"
    assert result.values.shape == y.shape
    reached = weighted_rms_distance(result.values, y, w)
    # 1e-8 on F where the arithmetic allows it; on the long, fast-sampled demonstration at
    # large λ, F itself is computed only to about 1e-5 (R + λM is ill-conditioned), and
    # the search stops there instead of bisecting rounding noise.
    assert abs(reached - delta) <= 1e-5 * delta
    assert result.distance == pytest.approx(reached, rel=1e-12)
    # All columns share one λ: the answer is the smoothing spline at that λ.
    np.testing.assert_allclose(smoothing_spline(t, y, w, result.lam), result.values,
                               atol=1e-9 * max(1.0, float(np.abs(y).max())))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_delta_is_reached_across_the_noise_plateau(seed: int) -> None:
    """A noisy kinesthetic demonstration's F(λ) climbs to the noise's level, stays flat
    over decades of λ, then climbs to the line's: Newton from the plateau leaps far past
    the root. Whatever δ, cold or from the previous δ's λ, the step reaches δ (it used
    to stop at the noise's distance, a quarter of δ, or above δ, and call it exact)."""
    demo = kinesthetic_demo(n=2000, robot="pepper_left_arm", rate_hz=100.0, seed=seed)
    t, y = demo.times, np.asarray(demo.positions)
    w = default_weights(t.size)
    line_distance = weighted_rms_distance(least_squares_line(t, y, w), y, w)
    for delta in np.geomspace(1e-3, 0.99 * line_distance, 12):
        for lam0 in (None, smooth_to_distance(t, y, w, delta / 2).lam):
            result = smooth_to_distance(t, y, w, delta, lam0=lam0)
            assert result.status == "exact"
            assert abs(result.distance - delta) <= 1e-5 * delta, (delta, lam0)
            assert result.iterations <= 30


@pytest.mark.parametrize(("label", "t", "y"), CASES[:2], ids=[c[0] for c in CASES[:2]])
def test_where_f_is_exact_the_step_reaches_rtol(label: str, t: np.ndarray,
                                                 y: np.ndarray) -> None:
    """Stopping after a Newton step from near the target does not stop short where F is
    computed exactly: the squared distance is n δ² to rtol (1e-8)."""
    w = default_weights(t.size)
    line_distance = weighted_rms_distance(least_squares_line(t, y, w), y, w)
    for fraction in (1e-3, 0.1, 0.5, 0.9, 0.999):
        delta = fraction * line_distance
        result = smooth_to_distance(t, y, w, delta)
        assert abs(result.distance**2 / delta**2 - 1) <= 1e-8, fraction


def test_a_sessions_steps_stop_at_the_rounding() -> None:
    """A session's steps on a 2000 x 5 demonstration, δ doubled until a failure and then
    bisected, each from the last λ: F there is good to about 1e-7 to 1e-6, and a Newton
    step from within √(rtol/100) ends the search. It used to bisect the rounding: 71
    solves, 12 in one step, where 43 reach δ as closely."""
    demo = kinesthetic_demo(n=2000, robot="pepper_left_arm", rate_hz=100.0, seed=1)
    t, y = demo.times, np.asarray(demo.positions)
    delta, lam, ok, failed = 0.05, None, None, None
    solves = []
    for success in (True, True, False, True, False, True, True, False, True, True):
        result = smooth_to_distance(t, y, None, delta, lam0=lam)
        assert result.status == "exact"
        assert abs(result.distance - delta) <= 1e-6 * delta
        solves.append(result.iterations)
        lam = result.lam
        ok, failed = (delta, failed) if success else (ok, delta)
        delta = 2 * delta if failed is None else (ok + failed) / 2
    assert max(solves[1:]) <= 6 and sum(solves) <= 50, solves


def test_larger_delta_is_never_rougher() -> None:
    t, y = _data(200, 2, seed=4)
    w = default_weights(t.size)
    energies = [spline_energy(t, smooth_to_distance(t, y, w, d).values)
                for d in (0.01, 0.02, 0.05, 0.1, 0.2)]
    assert all(a > b for a, b in itertools.pairwise(energies))
    assert spline_energy(t, y) > energies[0]


def test_zero_or_negative_delta_returns_the_demonstration() -> None:
    t, y = _data(30, 2)
    for delta in (0.0, -1.0):
        result = smooth_to_distance(t, y, None, delta)
        assert result.status == "demonstration" and result.lam == 0.0
        np.testing.assert_array_equal(result.values, y)


def test_huge_delta_returns_the_least_squares_line() -> None:
    t, y = _data(40, 2)
    w = default_weights(t.size)
    result = smooth_to_distance(t, y, w, 1e6)
    assert result.status == "line" and result.lam == float("inf")
    for k in range(2):
        coef = np.polyfit(t, y[:, k], 1, w=np.sqrt(w))
        np.testing.assert_allclose(result.values[:, k], np.polyval(coef, t), atol=1e-10)
    straight = np.column_stack([2 * t + 1, -t])
    already = smooth_to_distance(t, straight, w, 0.1)  # the data is its own line
    np.testing.assert_allclose(already.values, straight, atol=1e-12)


@pytest.mark.parametrize(
    ("t", "message"),
    [
        (np.array([0.0, 1.0, 1.0, 2.0, 3.0]), "strictly increasing"),
        (np.array([0.0, 1.0, 2.0]), "at least 4 samples"),
        (np.array([0.0, 2.0, 1.0, 3.0]), "strictly increasing"),
    ],
)
def test_bad_times_raise(t: np.ndarray, message: str) -> None:
    with pytest.raises(SmoothingError, match=message):
        smooth_to_distance(t, np.zeros(t.size), None, 0.1)


def test_bad_weights_values_and_delta_raise() -> None:
    t, y = _data(10, 1)
    with pytest.raises(SmoothingError, match="weights"):
        smooth_to_distance(t, y, -np.ones(10), 0.1)
    with pytest.raises(SmoothingError, match="finite"):
        smooth_to_distance(t, np.full(10, np.nan), None, 0.1)
    with pytest.raises(SmoothingError, match="delta"):
        smooth_to_distance(t, y, None, float("nan"))
    with pytest.raises(SmoothingError, match="lam"):
        smoothing_spline(t, y, None, -1.0)


@st.composite
def problems(draw):
    n = draw(st.integers(4, 12))
    dof = draw(st.integers(1, 3))
    steps = draw(st.lists(st.floats(0.05, 1.0), min_size=n, max_size=n))
    t = np.cumsum(steps)
    y = np.array(draw(st.lists(st.lists(st.floats(-5, 5), min_size=dof, max_size=dof),
                               min_size=n, max_size=n)))
    w = np.array(draw(st.lists(st.floats(0.2, 5.0), min_size=n, max_size=n)))
    fraction = draw(st.floats(0.05, 0.95))
    seed = draw(st.integers(0, 2**31 - 1))
    return t, y, w, fraction, seed


@settings(max_examples=150, deadline=None)
@given(problems())
def test_no_feasible_perturbation_is_smoother(problem) -> None:
    """Optimality: every curve within δ has at least the step's roughness ∫g''²."""
    t, y, w, fraction, seed = problem
    line_distance = weighted_rms_distance(least_squares_line(t, y, w), y, w)
    if line_distance < 1e-6:
        return  # already a straight line: nothing to smooth
    delta = fraction * line_distance
    best = smooth_to_distance(t, y, w, delta)
    best_energy = spline_energy(t, best.values)
    rng = np.random.default_rng(seed)
    scale = np.abs(y).max() + 1.0
    for sigma in (1e-4, 1e-2, 1e-1, 1.0):
        for _ in range(10):
            candidate = best.values + sigma * scale * rng.normal(size=y.shape)
            d = weighted_rms_distance(candidate, y, w)
            if d > delta:  # pull it back inside the constraint, towards the demonstration
                candidate = y + (candidate - y) * (delta / d)
            assert spline_energy(t, candidate) >= best_energy * (1 - 1e-7) - 1e-10
