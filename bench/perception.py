"""Benchmark: colour segmentation + components + table localisation on 640x480 frames.

    python bench/perception.py [--json] [--frames 60]

Each frame is labelled, cleaned (erode/dilate), split into components, and its
target's pixel located on the table plane through a camera model. That is the whole
§2.3 + §2.2 path. The frames are ``TodayBackground.jpg`` from ``../shared/data``
(synthetic discs when it is absent), each with fresh pixel noise, so colours never
seen before keep arriving as in a live stream. Baseline, in the same run: the same
labels by brute-force nearest neighbour over every sample colour (one frame, timed in
full). Goal: >= 100 frames/s.

Not measured yet, because issue 5 has not built them: ICP registration rate, spoon check time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from server.perception.camera import PinholeCamera, locate_on_table
from server.perception.segmentation import (
    ColorSegmenter,
    label_brute_force,
    largest_per_class,
    polygon_mask,
    read_image,
)

GOAL_FPS = 100.0
DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "food_images"


def _inputs() -> tuple[str, np.ndarray, ColorSegmenter, np.ndarray]:
    if (DATA / "TodayBackground.jpg").is_file():
        image = read_image(DATA / "TodayBackground.jpg")
        seg = ColorSegmenter({"tomato": [read_image(DATA / "TodayTomatoSmall.png")]},
                             [read_image(DATA / "TodayBackgroundSmall.png")])
        roi = polygon_mask(image.shape[:2], np.array([[145, 140], [385, 145], [390, 355],
                                                      [140, 350]]))
        return "TodayBackground.jpg (real)", image, seg, roi
    rng = np.random.default_rng(0)
    image = np.full((480, 640, 3), (170, 60, 20), np.uint8)
    for x, y in ((200, 200), (420, 260)):
        cv2.circle(image, (x, y), 40, (40, 40, 200), -1)
    patch = lambda c: np.clip(np.array(c) + rng.integers(-12, 13, (4, 4, 3)), 0,  # noqa: E731
                              255).astype(np.uint8)
    seg = ColorSegmenter({"tomato": [patch((40, 40, 200))]}, [patch((170, 60, 20))])
    return "synthetic discs", image, seg, np.full(image.shape[:2], 255, np.uint8)


def run(frames: int) -> dict:
    source, image, seg, roi = _inputs()
    camera = PinholeCamera.from_fov(640, 480, np.radians(55))
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down from 0.5 m
    T[2, 3] = 0.5
    rng = np.random.default_rng(1)
    stream = [np.clip(image.astype(np.int16) + rng.integers(-8, 9, image.shape), 0,
                      255).astype(np.uint8) for _ in range(frames)]
    located = 0
    t0 = time.perf_counter()
    for frame in stream:
        targets = largest_per_class(seg.instances(frame, roi))
        if "tomato" in targets:
            locate_on_table(camera, T, np.array([targets["tomato"].center]), height=0.005)
            located += 1
    ours = (time.perf_counter() - t0) / frames
    t0 = time.perf_counter()
    reference = label_brute_force(stream[0], seg.samples)
    brute = time.perf_counter() - t0
    same = bool(np.array_equal(reference, seg.label(stream[0])))
    return {"benchmark": "perception", "source": source, "frames": frames,
            "frame": [image.shape[1], image.shape[0]], "fps": 1.0 / ours,
            "ms_per_frame": ours * 1e3, "baseline_labels_ms": brute * 1e3,
            "ratio": brute / ours, "labels_equal_brute_force": same,
            "target_located_frames": located, "goal_fps": GOAL_FPS, "met": 1.0 / ours >= GOAL_FPS,
            "ambiguous_lut_cells": seg.ambiguous_fraction,
            "not_measured_yet": ["icp_registration_rate", "spoon_check_time"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--frames", type=int, default=60)
    args = parser.parse_args(argv)
    r = run(args.frames)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"colour segmentation + components + localisation, {r['frame'][0]}x{r['frame'][1]}, "
          f"{r['source']}, {r['frames']} noisy frames")
    print(f"{'method':<40} {'ms/frame':>9} {'frames/s':>9}")
    print(f"{'ours (exact LUT + remembered colours)':<40} {r['ms_per_frame']:>9.2f} "
          f"{r['fps']:>9.1f}")
    print(f"{'brute-force nearest neighbour (labels)':<40} {r['baseline_labels_ms']:>9.0f} "
          f"{1000 / r['baseline_labels_ms']:>9.2f}")
    print(f"ratio {r['ratio']:.0f}x; labels identical to brute force: "
          f"{r['labels_equal_brute_force']}")
    print(f"goal: >= {GOAL_FPS:g} frames/s: {'met' if r['met'] else 'NOT met'}")
    print("not measured yet: ICP registration rate, spoon check time (issue 5 is still open)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
