"""Benchmark: colour segmentation + components + table localisation on 640x480 frames.

    python bench/perception.py [--json] [--frames 60]

Each frame is labelled, cleaned (erode/dilate), split into components, and its
target's pixel located on the table plane through a camera model. That is the whole
§2.3 + §2.2 path. The frames are ``TodayBackground.jpg`` from ``../shared/data``
(synthetic discs when it is absent), each with fresh pixel noise, so colours never
seen before keep arriving as in a live stream. Baseline, in the same run: the same
labels by brute-force nearest neighbour over every sample colour (one frame, timed in
full). Goal: >= 100 frames/s.

Also, in the same run: the ICP registration rate, tracking a head model against
noisy partial clouds of it (a 15-iteration warm start per frame, as the tracker runs)
and from a cold start 20 degrees and 5 cm off; and the time of one spoon check
(score + decision) on a 160 x 120 spoon image.

Mouth registration against Open3D (``icp``), when Open3D is installed (the ``bench``
extra; skipped otherwise, with ``open3d_ms: null``): 36 PyBullet-rendered head clouds
(12 poses x front, oblique, occluded views), each from the same starts:
- 20 degrees / 5 cm off, moved by ``coarse_start``: ours (``register``) against Open3D's
  point-to-plane ``registration_icp`` with the same gate schedule (one iteration per
  gate value), and with one 2 cm gate; time per registration and mouth error;
- a raw guess 30 degrees / 6 cm off, nothing else: ours (``locate``) against Open3D
  point-to-plane with a Tukey kernel and the same schedule. Success: mouth within 1 cm;
- Open3D's configurations (``OPEN3D_CONFIGS``: one gate, two gates, our schedule, each
  plain and with Tukey's kernel), each timed from the same starts and run from the raw
  guesses too. ``open3d_best``: the fastest that reaches our median mouth error within
  5 % and >= 90 % success from a raw guess (null when none does), against ours as
  ``ratio_to_open3d_best``; ``open3d_fastest_same_error``: the fastest with our error
  alone. Times are each method's best of 3 passes over the clouds.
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

from forkful.perception.camera import PinholeCamera, locate_on_table
from forkful.perception.registration import (
    coarse_start,
    make_head_model,
    register,
)
from forkful.perception.segmentation import (
    ColorSegmenter,
    label_brute_force,
    largest_per_class,
    polygon_mask,
    read_image,
)
from forkful.perception.spoon_check import SpoonChecker, calibrate
from forkful.perception.spoon_images import spoon_image

GOAL_FPS = 100.0
GOAL_TRACK_HZ = 15.0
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
    reference = label_brute_force(stream[0], seg.samples, seg.max_distance)
    brute = time.perf_counter() - t0
    same = bool(np.array_equal(reference, seg.label(stream[0])))
    icp = _icp()
    spoon_ms = _spoon()
    return {"benchmark": "perception", "source": source, "frames": frames,
            **icp, "icp": compare_icp(), "spoon_check_ms": spoon_ms,
            "frame": [image.shape[1], image.shape[0]], "fps": 1.0 / ours,
            "ms_per_frame": ours * 1e3, "baseline_labels_ms": brute * 1e3,
            "ratio": brute / ours, "labels_equal_brute_force": same,
            "target_located_frames": located, "goal_fps": GOAL_FPS, "met": 1.0 / ours >= GOAL_FPS,
            "ambiguous_lut_cells": seg.ambiguous_fraction}


def _partial_cloud(model, T: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The model's camera-facing side (camera along -x of the world), with 2 mm noise."""
    world = model.points @ T[:3, :3].T + T[:3, 3]
    normals = model.normals @ T[:3, :3].T
    front = normals[:, 0] < -0.2
    pts = world[front][::2]
    return pts + rng.normal(0, 0.002, pts.shape)


def _icp() -> dict:
    from scipy.spatial.transform import Rotation

    model = make_head_model()
    rng = np.random.default_rng(2)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", np.pi).as_matrix()
    T[:3, 3] = [0.6, 0.0, 0.35]
    eye = np.array([0.0, 0.0, 0.35])
    clouds = []
    poses = []
    for k in range(30):
        Tk = T.copy()
        Tk[:3, :3] = Rotation.from_euler("z", np.pi + 0.01 * k).as_matrix()
        Tk[0, 3] += 0.002 * k
        poses.append(Tk)
        clouds.append(_partial_cloud(model, Tk, rng))
    current = poses[0]
    errors = []
    t0 = time.perf_counter()
    for Tk, cloud in zip(poses, clouds, strict=True):
        result = register(model, cloud, current, iterations=15, gate=(0.03, 0.01))
        current = result.T_world_head
        errors.append(np.linalg.norm(result.mouth - (Tk[:3, :3] @ model.mouth + Tk[:3, 3])))
    track_hz = len(poses) / (time.perf_counter() - t0)
    off = T.copy()
    off[:3, :3] = off[:3, :3] @ Rotation.from_rotvec(np.radians(20) * np.array([0, 0.6, 0.8])
                                                     ).as_matrix()
    off[:3, 3] += [0.03, -0.03, 0.028]
    t0 = time.perf_counter()
    cold = register(model, clouds[0], coarse_start(model, clouds[0], off, eye))
    cold_ms = (time.perf_counter() - t0) * 1e3
    cold_err = np.linalg.norm(cold.mouth - (T[:3, :3] @ model.mouth + T[:3, 3]))
    return {"icp_tracking_hz": track_hz, "icp_tracking_max_mouth_error_mm": max(errors) * 1e3,
            "icp_cold_start_ms": cold_ms, "icp_cold_start_mouth_error_mm": cold_err * 1e3,
            "icp_cloud_points": len(clouds[0]), "goal_tracking_hz": GOAL_TRACK_HZ}


def _open3d_icp(o3d, target, cloud: np.ndarray, T_init: np.ndarray,
                steps: tuple[tuple[float, int], ...], kernel: float | None = None
                ) -> np.ndarray:
    """Open3D point-to-plane ICP, one ``registration_icp`` call per ``(gate [m],
    iterations)`` step, Tukey's kernel (k [m]) when given; returns T_head_world."""
    reg = o3d.pipelines.registration
    source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud))
    method = (reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=kernel)) if kernel
              else reg.TransformationEstimationPointToPlane())
    T = T_init
    for gate, iterations in steps:
        T = reg.registration_icp(source, target, gate, T, method,
                                 reg.ICPConvergenceCriteria(max_iteration=iterations)
                                 ).transformation
    return np.asarray(T)


def _schedule(iterations: int = 30) -> tuple[tuple[float, int], ...]:
    """Our default gate schedule as Open3D calls: 5 -> 1 cm over the first half, one
    iteration a gate, then the rest at 1 cm (a run of equal gates is one call)."""
    gates = [round(0.05 + (0.01 - 0.05) * min(1.0, k / (iterations // 2)), 6)
             for k in range(iterations)]
    steps: list[tuple[float, int]] = []
    for g in gates:
        steps = [*steps[:-1], (g, steps[-1][1] + 1)] if steps and steps[-1][0] == g \
            else [*steps, (g, 1)]
    return tuple(steps)


#: Open3D's configurations tried: one gate, two gates, our schedule, each plain and with
#: Tukey's kernel (k = the last gate). name -> (steps of (gate [m], iterations), kernel).
OPEN3D_CONFIGS: dict[str, tuple[tuple[tuple[float, int], ...], float | None]] = {
    "one gate 2 cm x 30": (((0.02, 30),), None),
    "one gate 1 cm x 30": (((0.01, 30),), None),
    "one gate 3 cm x 30": (((0.03, 30),), None),
    "two gates 3 cm x 10, 1 cm x 20": (((0.03, 10), (0.01, 20)), None),
    "two gates 5 cm x 10, 1 cm x 20": (((0.05, 10), (0.01, 20)), None),
    "our schedule 5 -> 1 cm, 30": (_schedule(), None),
    "Tukey, one gate 2 cm x 30": (((0.02, 30),), 0.02),
    "Tukey, two gates 5 cm x 10, 1 cm x 20": (((0.05, 10), (0.01, 20)), 0.01),
    "Tukey, our schedule 5 -> 1 cm, 30": (_schedule(), 0.01),
}
#: What ``open3d_best`` must reach: our median mouth error within 5 %, and this share of
#: raw guesses within 1 cm of the mouth.
SAME_ERROR, SAME_SUCCESS = 1.05, 0.90


def _timed(work, repeats: int) -> tuple[list, float, float]:
    """``work()``'s answers, and its best wall and CPU time [s] over ``repeats`` runs."""
    best_wall = best_cpu = float("inf")
    answers: list = []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        answers = work()
        best_wall = min(best_wall, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return answers, best_wall, best_cpu


def compare_icp(poses: int = 12, repeats: int = 3) -> dict:
    """Ours against Open3D on rendered head clouds (see the module's docstring).

    Times are each method's best of ``repeats`` passes over every cloud, per cloud."""
    from forkful.perception.head_scene import HeadScene, perturbed
    from forkful.perception.registration import locate

    model = make_head_model()
    with HeadScene() as scene:
        cases = scene.cases(poses=poses, seed=0)
    rng = np.random.default_rng(5)
    coarse = [coarse_start(model, c.cloud, perturbed(c.T_true, rng, 20.0, 0.05), c.eye)
              for c in cases]
    raw = [perturbed(c.T_true, rng, 30.0, 0.06) for c in cases]
    n = len(cases)

    def err(c, T_world_head) -> float:
        return float(np.linalg.norm((T_world_head[:3, :3] @ model.mouth + T_world_head[:3, 3])
                                    - (c.T_true[:3, :3] @ model.mouth + c.T_true[:3, 3])))

    def median_mm(found: list) -> float:
        return 1e3 * float(np.median([err(c, T) for c, T in zip(cases, found, strict=True)]))

    def success(found: list) -> float:
        return float(np.mean([err(c, T) <= 0.01 for c, T in zip(cases, found, strict=True)]))

    ours, wall, cpu = _timed(lambda: [register(model, c.cloud, s).T_world_head
                                      for c, s in zip(cases, coarse, strict=True)], repeats)
    ours_ms, ours_cpu_ms = wall / n * 1e3, cpu / n * 1e3  # = wall: one thread
    ours_raw, wall, _ = _timed(lambda: [locate(model, c.cloud, g, c.eye).T_world_head
                                        for c, g in zip(cases, raw, strict=True)], 1)
    out = {"cases": n, "ours_ms": ours_ms, "ours_cpu_ms": ours_cpu_ms,
           "ours_raw_guess_ms": wall / n * 1e3,
           "open3d_ms": None, "open3d_one_gate_ms": None, "ratio": None,
           "median_mouth_error_mm": {"ours": median_mm(ours), "open3d": None},
           "success_raw_guess": {"ours": success(ours_raw), "open3d": None},
           "open3d_configs": [], "open3d_best": None, "ratio_to_open3d_best": None,
           "open3d_fastest_same_error": None}
    try:
        import open3d as o3d
    except ImportError:
        return out
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(model.points))
    target.normals = o3d.utility.Vector3dVector(model.normals)
    inv = np.linalg.inv
    for name, (steps, kernel) in OPEN3D_CONFIGS.items():
        found, wall, cpu = _timed(lambda steps=steps, kernel=kernel: [
            inv(_open3d_icp(o3d, target, c.cloud, inv(s), steps, kernel))
            for c, s in zip(cases, coarse, strict=True)], repeats)
        from_raw = [inv(_open3d_icp(o3d, target, c.cloud, inv(g), steps, kernel))
                    for c, g in zip(cases, raw, strict=True)]
        row = {"config": name, "ms": wall / n * 1e3, "cpu_ms": cpu / n * 1e3,
               "median_mouth_error_mm": median_mm(found), "success_raw_guess": success(from_raw)}
        row["same_accuracy"] = bool(
            row["median_mouth_error_mm"] <= SAME_ERROR * out["median_mouth_error_mm"]["ours"]
            and row["success_raw_guess"] >= SAME_SUCCESS)
        out["open3d_configs"].append(row)
    rows = {r["config"]: r for r in out["open3d_configs"]}
    same, one = rows["our schedule 5 -> 1 cm, 30"], rows["one gate 2 cm x 30"]
    out.update(open3d_ms=same["ms"], open3d_one_gate_ms=one["ms"], ratio=same["ms"] / ours_ms)
    out["median_mouth_error_mm"]["open3d"] = same["median_mouth_error_mm"]
    out["success_raw_guess"]["open3d"] = rows["Tukey, our schedule 5 -> 1 cm, 30"][
        "success_raw_guess"]
    keys = ("config", "ms", "median_mouth_error_mm", "success_raw_guess")
    qualified = [r for r in out["open3d_configs"] if r["same_accuracy"]]
    if qualified:
        best = min(qualified, key=lambda r: r["ms"])
        out["open3d_best"] = {k: best[k] for k in keys}
        out["ratio_to_open3d_best"] = best["ms"] / ours_ms
    # The fastest with our median error alone, whatever it does from a raw guess.
    same_error = [r for r in out["open3d_configs"] if r["median_mouth_error_mm"]
                  <= SAME_ERROR * out["median_mouth_error_mm"]["ours"]]
    if same_error:
        fastest = min(same_error, key=lambda r: r["ms"])
        out["open3d_fastest_same_error"] = {k: fastest[k] for k in keys}
    return out


def _spoon() -> float:
    rng = np.random.default_rng(0)
    checker = SpoonChecker(calibrate([spoon_image(rng)[0] for _ in range(5)]))
    images, grams = zip(*[spoon_image(rng, "rice", int(rng.integers(0, 40)))
                          for _ in range(60)], strict=True)
    checker.tune_enough(images, grams, 2.0)
    t0 = time.perf_counter()
    for image in images:
        checker.has_enough(image)
    return (time.perf_counter() - t0) / len(images) * 1e3


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--frames", type=int, default=60)
    args = parser.parse_args(argv)
    r = run(args.frames)
    r["met"] = bool(r["met"] and r["icp_tracking_hz"] >= GOAL_TRACK_HZ)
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
    print(f"ICP mouth tracking: {r['icp_tracking_hz']:.0f} Hz on {r['icp_cloud_points']}-point "
          f"clouds (goal >= {GOAL_TRACK_HZ:g} Hz), worst mouth error "
          f"{r['icp_tracking_max_mouth_error_mm']:.1f} mm; cold start 20 deg / 5 cm: "
          f"{r['icp_cold_start_ms']:.0f} ms, {r['icp_cold_start_mouth_error_mm']:.1f} mm")
    icp = r["icp"]
    print(f"mouth registration, {icp['cases']} rendered head clouds (front, oblique, "
          f"occluded):")
    print(f"{'':34} {'ours':>9} {'Open3D':>9}")

    def cell(v, fmt):
        return f"{'absent':>9}" if v is None else format(v, fmt)

    print(f"{'ms per registration (same gates)':<34} {icp['ours_ms']:>9.1f} "
          f"{cell(icp['open3d_ms'], '>9.1f')}")
    print(f"{'median mouth error [mm]':<34} {icp['median_mouth_error_mm']['ours']:>9.2f} "
          f"{cell(icp['median_mouth_error_mm']['open3d'], '>9.2f')}")
    print(f"{'success from a raw guess':<34} {icp['success_raw_guess']['ours']:>9.0%} "
          f"{cell(icp['success_raw_guess']['open3d'], '>9.0%')}")
    if icp["ratio"] is not None:
        print(f"Open3D / ours time: {icp['ratio']:.2f}x (Open3D with one gate: "
              f"{icp['open3d_one_gate_ms']:.1f} ms)")
        print(f"{'Open3D configuration':<40} {'ms':>7} {'CPU ms':>7} {'error mm':>9} "
              f"{'raw ok':>7}  same accuracy")
        for row in icp["open3d_configs"]:
            print(f"{row['config']:<40} {row['ms']:>7.1f} {row['cpu_ms']:>7.1f} "
                  f"{row['median_mouth_error_mm']:>9.3f} {row['success_raw_guess']:>7.0%}  "
                  f"{'yes' if row['same_accuracy'] else 'no'}")
        best, fastest = icp["open3d_best"], icp["open3d_fastest_same_error"]
        print("Open3D's fastest with our accuracy (error within 5 %, >= 90 % from a raw "
              "guess): " + ("none" if best is None else
                            f"{best['config']}, {best['ms']:.1f} ms: ours / it "
                            f"{1 / icp['ratio_to_open3d_best']:.2f}x the time"))
        print("Open3D's fastest with our median error alone: " + (
            "none" if fastest is None else f"{fastest['config']}, {fastest['ms']:.1f} ms, "
            f"{fastest['success_raw_guess']:.0%} from a raw guess (ours "
            f"{icp['ours_ms']:.1f} ms, {icp['success_raw_guess']['ours']:.0%})"))
    print(f"spoon check: {r['spoon_check_ms']:.2f} ms per image")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
