"""``forkful detect``, ``spoon``, ``proxy-classes`` and ``mouth``: perception (thesis chapter 2).

    forkful detect IMAGE --sample tomato=PATH --background PATH [--roi x,y;...] [--overlay OUT]
    forkful spoon IMAGE... --empty PATH... [--threshold T]
    forkful proxy-classes FILE.json
    forkful mouth CLOUD --guess X Y Z YAW --viewpoint X Y Z
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from forkful.errors import ForkfulError


def _detect(args: argparse.Namespace) -> int:
    import cv2
    import numpy as np

    from forkful.perception.segmentation import (
        ColorSegmenter,
        largest_per_class,
        overlay,
        polygon_mask,
        read_image,
    )

    samples: dict[str, list] = {}
    for item in args.sample or []:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ForkfulError(f"--sample takes CLASS=PATH, got {item!r}")
        samples.setdefault(name, []).append(read_image(path))
    if not args.background:
        raise ForkfulError("give at least one --background PATH sample of the table")
    segmenter = ColorSegmenter(samples, [read_image(p) for p in args.background],
                               kernel=args.kernel, min_area=args.min_area)
    image = read_image(args.image)
    roi = None
    if args.roi:
        try:
            corners = [tuple(float(v) for v in c.split(",")) for c in args.roi.split(";")]
            assert all(len(c) == 2 for c in corners)
        except (ValueError, AssertionError):
            raise ForkfulError(f"--roi takes x,y;x,y;... pixel corners, got {args.roi!r}") from None
        roi = polygon_mask(image.shape[:2], np.array(corners))
    found = segmenter.instances(image, roi)
    targets = largest_per_class(found)
    if args.overlay:
        cv2.imwrite(str(args.overlay), overlay(image, segmenter, found, roi))
    if args.json:
        print(json.dumps({"image": str(args.image), "size": [image.shape[1], image.shape[0]],
                          "instances": [i.to_dict() for i in found],
                          "targets": {k: v.to_dict() for k, v in targets.items()},
                          "overlay": str(args.overlay) if args.overlay else None}))
        return 0
    print(f"{args.image}: {len(found)} instance(s)")
    for inst in found:
        star = "*" if targets[inst.label] is inst else " "
        print(f" {star} {inst.label:<12} centre ({inst.center[0]:.1f}, {inst.center[1]:.1f}) px"
              f"  area {inst.area} px  box {inst.box}")
    if args.overlay:
        print(f"overlay written to {args.overlay}")
    return 0


def _spoon(args: argparse.Namespace) -> int:
    from forkful.perception.segmentation import read_image
    from forkful.perception.spoon_check import calibrate, food_score

    calibration = calibrate([read_image(p) for p in args.empty])
    rows = []
    for path in args.images:
        score = food_score(calibration, read_image(path))
        enough = None if args.threshold is None else score >= args.threshold
        rows.append({"image": path, "score": score, "enough": enough})
    if args.json:
        print(json.dumps({"spoon_pixels": calibration.area, "images": rows}))
        return 0
    print(f"spoon mask: {calibration.area} px")
    for r in rows:
        verdict = "" if r["enough"] is None else ("  enough" if r["enough"] else "  not enough")
        print(f"{r['image']}: food score {r['score']:.3f}{verdict}")
    return 0


def _proxy(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from forkful.perception.proxy_classes import ProxyClassLearner

    try:
        spec = json.loads(Path(args.file).read_text())
        names = list(spec["class_names"])
        objects = {k: np.asarray(v, dtype=float) for k, v in spec["objects"].items()}
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise ForkfulError(f"{args.file}: needs JSON with class_names and objects "
                           f"({type(exc).__name__}: {exc})") from None
    learner = ProxyClassLearner(names)
    signatures = learner.fit(objects)
    found = [learner.identify(np.asarray(d, dtype=float)) for d in spec.get("detections", [])]
    if args.json:
        print(json.dumps({"signatures": {k: {"classes": list(s.classes), "margin": s.margin,
                                             "threshold": s.threshold, "rival": s.rival}
                                         for k, s in signatures.items()},
                          "unresolved": learner.unresolved,
                          "identified": [{"object": f.object, "margin": f.margin}
                                         for f in found]}))
        return 0
    for name, sig in signatures.items():
        print(f"{name:<14} looks like {' + '.join(sig.classes):<24} margin {sig.margin:.3f} "
              f"(closest: {sig.rival})")
    for message in learner.unresolved.values():
        print(f"cannot separate: {message}")
    for k, f in enumerate(found):
        print(f"detection {k}: {f.object or 'unknown'} (margin {f.margin:.3f})")
    return 0 if not learner.unresolved else 1


def _mouth(args: argparse.Namespace) -> int:
    import numpy as np
    from scipy.spatial.transform import Rotation

    from forkful.perception.registration import locate, make_head_model

    try:
        cloud = (np.load(args.cloud) if str(args.cloud).endswith(".npy")
                 else np.loadtxt(args.cloud, ndmin=2))
    except (OSError, ValueError) as exc:
        raise ForkfulError(f"cannot read point cloud {args.cloud}: {exc}") from None
    x, y, z, yaw = args.guess
    guess = np.eye(4)
    guess[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    guess[:3, 3] = [x, y, z]
    model = make_head_model()
    result = locate(model, np.asarray(cloud, dtype=float)[:, :3], guess,
                    np.asarray(args.viewpoint, dtype=float))
    if args.json:
        print(json.dumps({"mouth": result.mouth.tolist(),
                          "T_world_head": result.T_world_head.tolist(), "rmse": result.rmse,
                          "fitness": result.fitness}))
    else:
        m = result.mouth
        print(f"mouth at ({m[0]:.4f}, {m[1]:.4f}, {m[2]:.4f}) m; fit {result.rmse * 1000:.1f} mm "
              f"RMS over {result.fitness:.0%} of the cloud")
    return 0


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    det = sub.add_parser("detect",
                         help="find food in an image by colour, from taught sample images")
    det.add_argument("image", help="the camera image")
    det.add_argument("--sample", action="append", metavar="CLASS=PATH",
                     help="a tiny image of one food class (repeat for more classes/images)")
    det.add_argument("--background", action="append", metavar="PATH",
                     help="a tiny image of the table or board (repeatable)")
    det.add_argument("--roi", default=None, help="region of interest: x,y;x,y;... [px]")
    det.add_argument("--kernel", type=int, default=3, help="erode/dilate kernel size (3)")
    det.add_argument("--min-area", type=int, default=20, help="smallest instance [px] (20)")
    det.add_argument("--json", action="store_true", help="print JSON")
    det.add_argument("--overlay", default=None, help="write a PNG showing what was found")
    det.set_defaults(func=_detect)

    sp = sub.add_parser("spoon",
                        help="food score of spoon-camera images against the empty spoon")
    sp.add_argument("images", nargs="+", help="spoon-camera images to check")
    sp.add_argument("--empty", nargs="+", required=True,
                    help="images of the empty spoon before a light background")
    sp.add_argument("--threshold", type=float, default=None, help="'enough food' score")
    sp.add_argument("--json", action="store_true", help="print JSON")
    sp.set_defaults(func=_spoon)
    px = sub.add_parser("proxy-classes",
                        help="learn which detector classes stand for novel objects")
    px.add_argument("file", help="JSON: class_names, objects {name: [scores...]}, detections")
    px.add_argument("--json", action="store_true", help="print JSON")
    px.set_defaults(func=_proxy)
    mo = sub.add_parser("mouth",
                        help="the mouth point from a depth point cloud (ICP to the head model)")
    mo.add_argument("cloud", help="points x y z [m] in the robot frame: .npy or text")
    mo.add_argument("--guess", nargs=4, type=float, required=True, metavar=("X", "Y", "Z", "YAW"),
                    help="rough head position [m] and heading [rad] (head +x = face)")
    mo.add_argument("--viewpoint", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                    help="where the depth camera is [m]")
    mo.add_argument("--json", action="store_true", help="print JSON")
    mo.set_defaults(func=_mouth)
