"""The height-field plate: scooping, capacity, holes, settling."""

from __future__ import annotations

import numpy as np
import pytest

from forkful.errors import ForkfulError
from forkful.robots.simulation.food import Plate, Spoon, food, scoop_stroke


def test_a_scoop_fills_the_spoon_and_the_plate_loses_exactly_that() -> None:
    plate = Plate(food("rice"))
    before = plate.grams
    got = plate.scoop(scoop_stroke(top=0.06), Spoon(capacity=6.0))
    assert got == pytest.approx(6.0)
    assert plate.grams == pytest.approx(before - got, rel=1e-9)


def test_a_scoop_never_takes_more_than_the_spoon_has_room_for() -> None:
    plate = Plate(food("nuts"))
    assert plate.scoop(scoop_stroke(top=0.06), Spoon(capacity=6.0), on_spoon=4.5) == (
        pytest.approx(1.5))
    assert plate.scoop(scoop_stroke(top=0.06), Spoon(capacity=6.0), on_spoon=6.0) == 0.0


def test_a_spoon_above_the_food_gets_nothing() -> None:
    plate = Plate(food("rice"), thickness=0.02)
    assert plate.scoop(scoop_stroke(bottom=0.03, top=0.05), Spoon()) == 0.0


def test_rice_keeps_its_hole_and_nuts_settle_into_it() -> None:
    stroke, spoon = scoop_stroke(top=0.06), Spoon()
    yields = {}
    for name in ("rice", "nuts"):
        plate = Plate(food(name), thickness=0.05)
        yields[name] = [plate.scoop(stroke, spoon) for _ in range(7)]
    assert yields["rice"][0] == pytest.approx(6.0)  # a full spoon from fresh food
    assert yields["rice"][-1] < 0.05  # the same place, scoops on: nothing left there
    assert yields["nuts"][-1] > 3.0  # the hole keeps filling in from around it
    assert sum(yields["nuts"]) > sum(yields["rice"])


def test_settling_conserves_mass_and_flattens_steep_slopes() -> None:
    plate = Plate(food("nuts", settle_iterations=400), thickness=0.03)
    plate.h[20:30, 20:30] = 0.0  # a deep square hole
    before = plate.grams
    plate.settle()
    assert plate.grams == pytest.approx(before, rel=1e-9)
    limit = np.tan(np.radians(plate.params.repose_deg)) * plate.cell
    steepest = max(np.abs(np.diff(plate.h, axis=a)).max() for a in (0, 1))
    assert steepest < 1.6 * limit  # relaxed close to the angle of repose
    rice = Plate(food("rice"))
    rice.h[20:30, 20:30] = 0.0
    hole = rice.h.copy()
    rice.settle()
    np.testing.assert_array_equal(rice.h, hole)  # rice does not move


def test_bad_inputs_name_the_choices() -> None:
    with pytest.raises(ForkfulError, match="choose one of: rice, nuts"):
        food("soup")
    with pytest.raises(ForkfulError, match=r"\(n, 3\)"):
        Plate(food("rice")).scoop(np.zeros((4, 2)), Spoon())
