"""A δ-step's preparation is kept for the next step of the same read-only demonstration
and equal weights, and the step's answer is the same with it as without."""

from __future__ import annotations

import numpy as np

from forkful.teaching.costs import default_weights
from forkful.teaching.smoothing import _PREPARED, smooth_to_distance
from forkful.teaching.step_cache import StepCache
from forkful.teaching.worlds.synthetic import kinesthetic_demo


def _made(cache: StepCache, *args: object) -> object:
    return cache.get(*args, lambda t, v, w: object())  # type: ignore[arg-type]


def test_kept_for_the_same_read_only_arrays_and_equal_weights_only() -> None:
    cache: StepCache[object] = StepCache(size=2)
    times, values = np.arange(5.0), np.ones((5, 2))
    times.flags.writeable = values.flags.writeable = False
    w = np.ones(5)
    first = _made(cache, times, values, w)
    assert _made(cache, times, values, w.copy()) is first  # equal weights, another array
    assert _made(cache, times, values, w * 2) is not first  # other weights: made again
    assert _made(cache, times, values, None) is not _made(cache, times, values, w)
    assert _made(cache, times, values.copy(), w) is not _made(cache, times, values.copy(), w)
    writeable = np.arange(5.0)
    assert _made(cache, writeable, values, w) is not _made(cache, writeable, values, w)
    view = writeable.view()  # read-only, but its base can still change
    view.flags.writeable = False
    assert _made(cache, view, values, w) is not _made(cache, view, values, w)
    others = [np.arange(5.0) + k for k in range(2)]
    for t in others:
        t.flags.writeable = False
        _made(cache, t, values, w)
    made = cache.made
    _made(cache, times, values, w)  # pushed out by the two after it
    assert cache.made == made + 1


def test_a_step_answers_the_same_with_its_preparation_kept() -> None:
    """Two paths to one result: the same steps on a demonstration's read-only arrays
    (kept between steps) and on writeable copies of them (made afresh each time)."""
    demo = kinesthetic_demo(n=400, robot="pepper_left_arm", seed=5)
    assert not demo.times.flags.writeable and not demo.positions.flags.writeable
    w = default_weights(demo.n)
    made = _PREPARED.made
    kept = [smooth_to_distance(demo.times, demo.positions, w, d) for d in (0.01, 0.02, 0.015)]
    assert _PREPARED.made == made + 1  # one preparation for the three steps
    fresh = [smooth_to_distance(demo.times.copy(), demo.positions.copy(), w, d)
             for d in (0.01, 0.02, 0.015)]
    assert _PREPARED.made == made + 1
    for a, b in zip(kept, fresh, strict=True):
        assert (a.lam, a.distance, a.iterations, a.status) == (b.lam, b.distance,
                                                               b.iterations, b.status)
        np.testing.assert_array_equal(a.values, b.values)
        assert a.values.flags.writeable  # the answer is the caller's, not the cache's
    line = smooth_to_distance(demo.times, demo.positions, w, 10.0)  # beyond the line
    assert line.status == "line" and line.values.flags.writeable
