"""Finding the next slice: rendered frames through the real segmentation, and the
thesis's own wrist-camera frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.perception.segmentation import ColorSegmenter, polygon_mask, read_image
from forkful.plating.fork_rule import SliceWorld
from forkful.plating.layout import PlatingLayout, spread
from forkful.plating.plating_world import PlatingWorld
from forkful.plating.slice_finder import SliceFinder, teach_from_frame
from forkful.plating.wrist_camera import WristCamera
from forkful.robots.models.registry import load_robot

LAYOUT = PlatingLayout()


@pytest.fixture(scope="module")
def scene():
    model, camera = load_robot("ur5"), WristCamera()
    slices = SliceWorld(LAYOUT, spread(LAYOUT, 6, np.random.default_rng(4)))
    world = PlatingWorld(model, LAYOUT, slices, camera)
    q = camera.look_pose(model, LAYOUT)
    yield model, camera, slices, world, q
    world.close()


def test_the_look_pose_sees_board_and_plate_from_above(scene) -> None:
    model, camera, _, _, q = scene
    T = camera.pose(model, q)
    assert T[:3, 2] == pytest.approx([0, 0, -1], abs=1e-6)  # straight down
    finder = SliceFinder(ColorSegmenter({"x": [np.zeros((2, 2, 3), np.uint8)]},
                                        [np.ones((2, 2, 3), np.uint8)]), model, LAYOUT, camera)
    board, plate = finder.board_roi(q), finder.plate_roi(q)
    assert board.any() and plate.any() and not (board & plate).any()
    # the whole board is inside the frame (its corners are)
    assert (board > 0).sum() > 0.15 * board.size


def test_rendered_slices_are_found_and_put_on_the_table_within_2_px(scene) -> None:
    model, camera, slices, world, q = scene
    image = world.render(q)
    seg = teach_from_frame(image, model, LAYOUT, q, [(s.kind, s.xy, s.top) for s in
                                                     slices.slices], camera)
    found = SliceFinder(seg, model, LAYOUT, camera).on_board(image, q)
    assert sorted(d.kind for d in found) == sorted(s.kind for s in slices.slices)
    for s in slices.slices:
        nearest = min(np.linalg.norm(d.xy - s.xy) for d in found if d.kind == s.kind)
        assert nearest < 0.0045  # 2 px of ~2.2 mm


def test_the_thesis_samples_segment_the_rendered_frame(scene, shared_data: Path) -> None:
    """The scene's colours are the real samples' colours."""
    model, camera, slices, world, q = scene
    d = shared_data / "food_images"
    seg = ColorSegmenter({"tomato": [read_image(d / "DemoTomatoSmall.png")],
                          "mozzarella": [read_image(d / "DemoMozzSmall.png")]},
                         [read_image(d / "DemoBlueBlackBackgroundSmall.png")])
    found = SliceFinder(seg, model, LAYOUT, camera).on_board(world.render(q), q)
    assert sorted(f.kind for f in found) == sorted(s.kind for s in slices.slices)


def test_a_slice_is_seen_where_it_lies(scene) -> None:
    model, camera, slices, world, q = scene
    image = world.render(q)
    seg = teach_from_frame(image, model, LAYOUT, q, [(s.kind, s.xy, s.top) for s in
                                                     slices.slices], camera)
    finder = SliceFinder(seg, model, LAYOUT, camera)
    s = slices.slices[0]
    assert finder.seen_at(image, q, s.kind, s.xy, s.top)
    assert not finder.seen_at(image, q, s.kind, np.asarray(LAYOUT.plate_center), 0.02)


# -- the thesis's wrist-camera frames ---------------------------------------------------
def test_real_frames_give_the_slice_inside_the_boards_roi(shared_data: Path) -> None:
    """TodayBackground.jpg: four tomato slices, three at the left edge outside the region
    of interest drawn inside the board, one in it; TestImage.jpg: one slice."""
    d = shared_data / "food_images"
    model = load_robot("ur5")
    today = SliceFinder(ColorSegmenter({"tomato": [read_image(d / "TodayTomatoSmall.png")]},
                                       [read_image(d / "TodayBackgroundSmall.png")]),
                        model, LAYOUT)
    board = read_image(d / "TodayBackground.jpg")
    roi = polygon_mask(board.shape[:2], np.array([[145, 140], [385, 145], [390, 355],
                                                  [140, 350]]))
    (target,) = today.found_in(board, roi)
    assert target.label == "tomato" and target.center == pytest.approx((256, 228), abs=5)
    everything = today.found_in(board, np.full(board.shape[:2], 255, np.uint8))
    assert len([f for f in everything if f.area > 3000]) == 4  # the left edge's too
    demo = SliceFinder(ColorSegmenter({"tomato": [read_image(d / "DemoTomatoSmall.png")]},
                                      [read_image(d / "DemoBlueBlackBackgroundSmall.png")]),
                       model, LAYOUT)
    test = read_image(d / "TestImage.jpg")
    plate = polygon_mask(test.shape[:2], np.array([[90, 95], [200, 95], [200, 175], [90, 175]]))
    (one,) = demo.found_in(test, plate)
    assert 100 <= one.center[0] <= 160 and 111 <= one.center[1] <= 161
