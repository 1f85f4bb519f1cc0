"""The fork-and-slice rule: pierce from above, held while level, off when tilted or shaken."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from forkful.plating.fork_rule import ForkRule, SliceWorld, prong_angles
from forkful.plating.layout import PlatingLayout, SliceSpec

LAYOUT = PlatingLayout()
TOP = LAYOUT.board_top


def tip(x: float, y: float, z: float, below: float) -> np.ndarray:
    """A tip pose with the prongs (+x) pointing along +x_world, ``below`` [rad] down."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("y", below).as_matrix()
    T[:3, 3] = [x, y, z]
    return T


def world(*specs: SliceSpec) -> SliceWorld:
    return SliceWorld(LAYOUT, list(specs), ForkRule())


def pierce(w: SliceWorld, xy=(0.55, -0.30)) -> None:
    for z in np.linspace(TOP + 0.05, TOP + 0.004, 12):
        w.update(tip(xy[0], xy[1], z, np.pi / 2), 0.02)


def test_prong_angles() -> None:
    assert prong_angles(tip(0, 0, 0, np.pi / 2)) == pytest.approx((np.pi / 2, 0.0))
    assert prong_angles(tip(0, 0, 0, 0.0)) == pytest.approx((0.0, np.pi / 2))


def test_pierced_from_above_near_the_centre_only() -> None:
    w = world(SliceSpec("tomato", np.array([0.55, -0.30])))
    pierce(w, (0.55 + 0.03, -0.30))  # 3 cm off a 3.2 cm slice: past 0.6 of its radius
    assert w.held is None
    w.update(tip(0.55, -0.30, TOP + 0.004, 0.0), 0.02)  # prongs level: no piercing
    assert w.held is None
    pierce(w)
    assert w.held is not None and w.slices[0].history == ["pierced"]


def test_held_level_and_lifted_it_stays_on() -> None:
    w = world(SliceSpec("mozzarella", np.array([0.55, -0.30])))
    pierce(w)
    for a in np.linspace(np.pi / 2, 0.35, 20):  # turn at the board: any angle
        w.update(tip(0.55, -0.30, TOP + 0.006, a), 0.05)
    for z in np.linspace(TOP + 0.006, TOP + 0.12, 40):  # lift slowly, 20° below level
        w.update(tip(0.55, -0.30, z, 0.35), 0.05)
    s = w.held
    assert s is not None and s.z == pytest.approx(TOP + 0.12)
    # it lies behind the tip, along the prongs: seat × radius × cos(0.35)
    assert s.xy[0] == pytest.approx(0.55 - 0.5 * s.radius * np.cos(0.35), abs=1e-9)


def test_lifted_with_the_prongs_vertical_it_slides_off_onto_the_board() -> None:
    w = world(SliceSpec("tomato", np.array([0.55, -0.30])))
    pierce(w)
    for z in np.linspace(TOP + 0.004, TOP + 0.06, 20):
        w.update(tip(0.55, -0.30, z, np.pi / 2), 0.05)
    assert w.held is None
    s = w.slices[0]
    assert s.where == "board" and s.z == pytest.approx(TOP) and "slid off" in s.history[-1]


def test_too_fast_shakes_it_off() -> None:
    w = world(SliceSpec("tomato", np.array([0.55, -0.30])))
    pierce(w)
    w.update(tip(0.55, -0.30, TOP + 0.004, 0.3), 0.05)
    w.update(tip(0.55, -0.30, TOP + 0.05, 0.3), 0.05)  # 0.9 m/s
    assert w.held is None and "shaken off" in w.slices[0].history[-1]


def test_tilted_over_the_plate_it_lands_there_on_top_of_another() -> None:
    px, py = LAYOUT.plate_center
    w = world(SliceSpec("tomato", np.array([0.55, -0.30])),
              SliceSpec("mozzarella", np.array([0.60, -0.22])))
    w.slices[1].xy, w.slices[1].z, w.slices[1].where = np.array([px, py]), \
        LAYOUT.plate_height, "plate"
    pierce(w)
    for z in np.linspace(TOP + 0.004, TOP + 0.1, 40):
        w.update(tip(0.55, -0.30, z, 0.3), 0.05)
    for step in np.linspace(0, 1, 200):  # carried slowly to over the plate, 2.5 cm up
        w.update(tip(0.55 + (px + 0.01 - 0.55) * step, -0.30 + (py + 0.30) * step,
                     TOP + 0.1 + (LAYOUT.plate_height + 0.025 - TOP - 0.1) * step, 0.3), 0.05)
    assert w.held is not None
    for a in np.linspace(0.3, 1.3, 10):
        w.update(tip(px + 0.01, py, LAYOUT.plate_height + 0.025, a), 0.05)
    s = w.slices[0]
    assert s.state == "free" and s.where == "plate"
    assert s.z == pytest.approx(w.slices[1].top)  # on the mozzarella it overlaps
