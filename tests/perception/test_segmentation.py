"""Colour segmentation: exact against brute force, on synthetic truth and real images."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from forkful.perception.segmentation import (
    ColorSegmenter,
    PerceptionError,
    label_brute_force,
    overlay,
    polygon_mask,
    read_image,
)

FORKFUL = Path(sys.executable).with_name("forkful")
RED, WHITE, BLUE = (40, 40, 200), (235, 235, 230), (170, 60, 20)  # BGR


def _patch(color: tuple[int, int, int], rng: np.random.Generator, spread: int = 12) -> np.ndarray:
    return np.clip(np.array(color) + rng.integers(-spread, spread + 1, (4, 4, 3)), 0,
                   255).astype(np.uint8)


def _scene(rng: np.random.Generator) -> tuple[np.ndarray, list[tuple[str, tuple[int, int], int]]]:
    image = np.zeros((240, 320, 3), np.uint8)
    image[:] = BLUE
    truth = [("tomato", (80, 90), 30), ("mozzarella", (200, 120), 25), ("tomato", (250, 60), 12)]
    for name, centre, radius in truth:
        cv2.circle(image, centre, radius, RED if name == "tomato" else WHITE, -1)
    noise = rng.integers(-10, 11, image.shape)
    return np.clip(image.astype(int) + noise, 0, 255).astype(np.uint8), truth


@pytest.fixture
def segmenter() -> ColorSegmenter:
    rng = np.random.default_rng(0)
    return ColorSegmenter({"tomato": [_patch(RED, rng)], "mozzarella": [_patch(WHITE, rng)]},
                          [_patch(BLUE, rng)])


def test_lookup_labels_equal_brute_force(segmenter: ColorSegmenter) -> None:
    rng = np.random.default_rng(1)
    random = rng.integers(0, 256, (200, 300, 3)).astype(np.uint8)  # every kind of colour
    scene, _ = _scene(rng)
    for image in (random, scene, random):  # the third time from the remembered colours
        np.testing.assert_array_equal(segmenter.label(image),
                                      label_brute_force(image, segmenter.samples,
                                                        segmenter.max_distance))
    assert 0 < segmenter.ambiguous_fraction < 0.5


def test_instances_on_synthetic_truth(segmenter: ColorSegmenter) -> None:
    image, truth = _scene(np.random.default_rng(2))
    found = segmenter.instances(image)
    assert len(found) == 3
    for name, (cx, cy), radius in truth:
        match = [f for f in found if f.label == name and abs(f.center[0] - cx) < 1.0
                 and abs(f.center[1] - cy) < 1.0]
        assert match, (name, cx, cy)
        assert match[0].area == pytest.approx(np.pi * radius**2, rel=0.06)
    targets = segmenter.targets(image)
    assert targets["tomato"].center == pytest.approx((80, 90), abs=1.0)  # the largest one
    roi = polygon_mask(image.shape[:2], np.array([[150, 80], [260, 80], [260, 170],
                                                  [150, 170]]))
    assert [f.label for f in segmenter.instances(image, roi)] == ["mozzarella"]
    assert overlay(image, segmenter, found, roi).shape == image.shape


def test_bad_inputs(tmp_path: Path) -> None:
    with pytest.raises(PerceptionError, match="cannot read image"):
        read_image(tmp_path / "missing.png")
    patch = np.zeros((2, 2, 3), np.uint8)
    with pytest.raises(PerceptionError, match="background"):
        ColorSegmenter({"a": [patch]}, [])
    with pytest.raises(PerceptionError, match="reserved"):
        ColorSegmenter({"background": [patch]}, [patch])
    with pytest.raises(PerceptionError, match="3 corners"):
        polygon_mask((10, 10), np.array([[0, 0], [1, 1]]))


# -- real wrist-camera images ------------------------------------------------------------
def _today(shared: Path) -> ColorSegmenter:
    d = shared / "food_images"
    return ColorSegmenter({"tomato": [read_image(d / "TodayTomatoSmall.png")]},
                          [read_image(d / "TodayBackgroundSmall.png")])


def test_tomato_where_a_person_puts_it(shared_data: Path) -> None:
    """Checked by eye on the images: the slice inside the ROI drawn on the board, and the
    slice on the plate of TestImage.jpg."""
    seg = _today(shared_data)
    board = read_image(shared_data / "food_images/TodayBackground.jpg")
    roi = polygon_mask(board.shape[:2], np.array([[145, 140], [385, 145], [390, 355],
                                                  [140, 350]]))
    (tomato,) = seg.instances(board, roi)
    assert tomato.center == pytest.approx((256, 228), abs=5)
    x, y, w, h = tomato.box
    assert abs(x - 213) <= 5 and abs(y - 191) <= 5 and abs(w - 85) <= 6 and abs(h - 75) <= 6
    everything = seg.instances(board)  # without the ROI: the three slices at the left too
    assert sum(1 for f in everything if f.area > 3000) == 4
    plate = seg.targets(read_image(shared_data / "food_images/TestImage.jpg"))["tomato"]
    assert 100 <= plate.center[0] <= 160 and 111 <= plate.center[1] <= 161
    close = seg.instances(read_image(shared_data / "food_images/JustTomato.jpg"))
    assert len(close) == 1 and close[0].area > 0.8 * 64 * 49


def test_no_tomato_on_the_board(shared_data: Path) -> None:
    seg = _today(shared_data)
    image = read_image(shared_data / "food_images/NoTomato.jpg")  # a crop of the bare board
    # The board as a person outlines it (the beige wall and the gripper at the left edge
    # are not board, and no background sample teaches them).
    board = polygon_mask(image.shape[:2], np.array([[20, 16], [92, 16], [95, 32], [18, 32]]))
    assert seg.instances(image, board) == []
    # Without the ROI too: the wall and the gripper are no taught colour, so no food.
    assert seg.instances(image) == []


def test_a_real_frame_with_one_tomato_gives_one_tomato(shared_data: Path) -> None:
    d = shared_data / "food_images"
    seg = ColorSegmenter({"tomato": [read_image(d / "DemoTomatoSmall.png")]},
                         [read_image(d / "DemoBlueBlackBackgroundSmall.png")])
    (found,) = seg.instances(read_image(d / "TestImage.jpg"))  # no ROI: plate, robots, fork
    assert found.label == "tomato" and 1000 < found.area < 4000
    x, y, w, h = found.box
    assert x >= 95 and x + w <= 165 and y >= 105 and y + h <= 165  # the slice on the plate
    assert seg.instances(read_image(d / "MosaicView.jpg")) == []  # red markers, no tomato


def test_the_four_slices_of_today(shared_data: Path) -> None:
    seg = _today(shared_data)
    found = seg.instances(read_image(shared_data / "food_images/TodayBackground.jpg"))
    assert [f.label for f in found] == ["tomato"] * 4
    centres = sorted(f.center for f in found)
    assert sum(c[0] < 100 for c in centres) == 3  # three at the left edge, one in the middle
    assert 200 < max(c[0] for c in centres) < 300


def test_a_blob_many_times_a_slice_is_never_the_target(shared_data: Path) -> None:
    """Issue 30, finding 10: a board in the food's colour (18,687 px on a real plating
    photo) became the "tomato" to pick. Here the four real slices of today's board, and a
    155 × 120 px patch of the real tomato sample's own pixels (18,600 px) laid over the
    board's right side: the patch is rejected, the slices stay, the target is a slice."""
    seg = _today(shared_data)
    d = shared_data / "food_images"
    board = read_image(d / "TodayBackground.jpg").copy()
    sample = read_image(d / "TodayTomatoSmall.png")
    reps = (120 // sample.shape[0] + 1, 155 // sample.shape[1] + 1, 1)
    board[300:420, 420:575] = np.tile(sample, reps)[:120, :155]
    rejected: list = []
    found = seg.instances(board, rejected=rejected)
    assert [f.label for f in found] == ["tomato"] * 4
    assert max(f.area for f in found) < 6000
    ((patch, why),) = rejected
    assert patch.area > 15_000 and "× the median of the other tomato items" in why
    target = seg.targets(board)["tomato"]
    assert target.area < 6000 and target.center[0] < 420  # a slice, not the patch
    # Alone, a large item is not judged: there is nothing to compare it with.
    alone = read_image(d / "JustTomato.jpg")
    assert len(seg.instances(alone)) == 1


def test_detect_cli(shared_data: Path, tmp_path: Path) -> None:
    d = shared_data / "food_images"
    out = subprocess.run([str(FORKFUL), "detect", str(d / "TodayBackground.jpg"),
                          "--sample", f"tomato={d / 'TodayTomatoSmall.png'}",
                          "--background", str(d / "TodayBackgroundSmall.png"),
                          "--roi", "145,140;385,145;390,355;140,350", "--json",
                          "--overlay", str(tmp_path / "o.png")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert [i["class"] for i in data["instances"]] == ["tomato"]
    assert data["targets"]["tomato"]["center"] == pytest.approx([256, 228], abs=5)
    assert (tmp_path / "o.png").is_file()
    bad = subprocess.run([str(FORKFUL), "detect", str(d / "TodayBackground.jpg"),
                          "--sample", "tomato"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "CLASS=PATH" in bad.stderr
