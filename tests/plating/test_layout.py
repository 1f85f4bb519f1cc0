"""The scene's layout: slices spread without overlap, places on the plate."""

from __future__ import annotations

import numpy as np
import pytest

from forkful.errors import ForkfulError
from forkful.plating.layout import KINDS, Pattern, PlatingLayout, alternating, spread

LAYOUT = PlatingLayout()


@pytest.mark.parametrize("seed", range(10))
def test_slices_lie_on_the_board_and_overlap_nothing(seed: int) -> None:
    slices = spread(LAYOUT, 6, np.random.default_rng(seed))
    assert [s.kind for s in slices] == alternating(6) == ["tomato", "mozzarella"] * 3
    for i, a in enumerate(slices):
        r = KINDS[a.kind].radius
        assert LAYOUT.on_board(a.xy + r) and LAYOUT.on_board(a.xy - r)
        for b in slices[i + 1:]:
            assert np.linalg.norm(a.xy - b.xy) > r + KINDS[b.kind].radius
    assert not np.allclose(slices[0].xy, spread(LAYOUT, 6, np.random.default_rng(seed + 1))[0].xy)


def test_too_many_slices_is_a_clear_error() -> None:
    with pytest.raises(ForkfulError, match="do not fit"):
        spread(LAYOUT, 20, np.random.default_rng(0), tries=200)


def test_ring_and_row_overlap_on_the_plate_and_stay_inside_it() -> None:
    ring = Pattern("ring", radius=0.05).places(LAYOUT, 6)
    steps = np.linalg.norm(np.diff(np.vstack([ring, ring[:1]]), axis=0), axis=1)
    assert np.allclose(steps, steps[0]) and steps[0] < 2 * KINDS["mozzarella"].radius
    row = Pattern("row", spacing=0.035).places(LAYOUT, 4)
    assert np.allclose(np.diff(row[:, 1]), 0.035) and np.allclose(row.mean(0), LAYOUT.plate_center)
    assert all(LAYOUT.on_plate(p) for p in np.vstack([ring, row]))
    with pytest.raises(ForkfulError, match="rim"):
        Pattern("row", spacing=0.06).places(LAYOUT, 6)
