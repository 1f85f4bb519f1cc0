"""What the perception routes compute, as functions of plain data for a worker process
(:meth:`forkful.server.api.heavy_work.HeavyWork.run_apart`): uploads as (label, bytes)
pairs, clouds and scores as lists. It imports no web framework, so a worker starts
quickly, and holds no GIL the server needs."""

from __future__ import annotations

from typing import Any

import numpy as np

from forkful.perception.segmentation import (
    ColorSegmenter,
    Instance,
    PerceptionError,
    decode_image,
    largest_per_class,
    polygon_mask,
)

Files = dict[str, list[tuple[str, bytes]]]


def decode(files: list[tuple[str, bytes]], max_pixels: int) -> list[np.ndarray]:
    """Decode uploads, each size-checked from its header first."""
    return [decode_image(data, label, max_pixels) for label, data in files]


def detect(files: Files, classes: list[str], corners: np.ndarray | None,
           max_pixels: int) -> dict[str, Any]:
    """Food instances in ``files["image"]``, taught by ``sample_<class>`` and
    ``background`` images; ``corners`` [px] of a region of interest."""
    samples = {c: decode(files[f"sample_{c}"], max_pixels) for c in classes}
    backgrounds = decode(files.get("background", []), max_pixels)
    (image,) = decode(files["image"][:1], max_pixels)
    roi = None if corners is None else polygon_mask(image.shape[:2], corners)
    rejected: list[tuple[Instance, str]] = []
    found = ColorSegmenter(samples, backgrounds).instances(image, roi, rejected)
    return {"size": [image.shape[1], image.shape[0]],
            "instances": [i.to_dict() for i in found],
            "targets": {k: v.to_dict() for k, v in largest_per_class(found).items()},
            "rejected": [{**i.to_dict(), "why": why} for i, why in rejected]}


def spoon(files: Files, threshold: float | None, max_pixels: int) -> dict[str, Any]:
    """Food score of ``files["image"]`` against the ``empty`` spoon images."""
    from forkful.perception.spoon_check import calibrate, food_score

    empty = decode(files["empty"], max_pixels)
    (image,) = decode(files["image"][:1], max_pixels)
    calibration = calibrate(empty)
    score = food_score(calibration, image)
    return {"score": score, "spoon_pixels": calibration.area,
            "enough": None if threshold is None else score >= threshold}


def mouth(points: list[list[float]], guess: list[list[float]],
          viewpoint: list[float]) -> dict[str, Any]:
    """The mouth point [m] and head pose from a depth cloud [m] (ICP to the head model)."""
    from forkful.perception.registration import locate, make_head_model

    result = locate(make_head_model(), np.array(points, dtype=float),
                    np.array(guess, dtype=float), np.array(viewpoint, dtype=float))
    return {"mouth": result.mouth.tolist(), "T_world_head": result.T_world_head.tolist(),
            "rmse": result.rmse, "fitness": result.fitness, "iterations": result.iterations}


def proxy_classes(class_names: list[str], objects: dict[str, list[list[float]]],
                  detections: list[list[float]]) -> dict[str, Any]:
    """Each object's proxy classes from its score vectors; the detections identified."""
    from forkful.perception.proxy_classes import ProxyClassLearner

    width = len(class_names)
    if len(objects) > 1000:
        raise PerceptionError("at most 1000 objects")
    for name, rows in objects.items():
        if len(rows) > 10_000 or any(len(r) != width for r in rows):
            raise PerceptionError(f"{name!r}: every score vector needs {width} scores "
                                  "(one per class name), at most 10000 vectors")
    if len(objects) * max(1, len(detections)) > 100_000:
        raise PerceptionError("at most 100000 object × detection pairs in one request; "
                              "send the detections in smaller batches")
    learner = ProxyClassLearner(class_names)
    observations = {k: np.array(v, dtype=float).reshape(-1, width) for k, v in objects.items()}
    signatures = learner.fit(observations)
    found = []
    for d in detections:
        if len(d) != width:
            raise PerceptionError(f"a detection needs {width} scores")
        i = learner.identify(np.array(d))
        found.append({"object": i.object, "score": i.score, "margin": i.margin})
    return {"signatures": {k: {"classes": list(s.classes), "threshold": s.threshold,
                               "margin": s.margin, "rival": s.rival}
                           for k, s in signatures.items()},
            "unresolved": learner.unresolved, "identified": found}
