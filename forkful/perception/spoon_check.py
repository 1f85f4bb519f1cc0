"""Is there enough food on the spoon? (thesis section 3.1.2)

A tiny camera on the end effector looks at the spoon. Calibration holds a light
background behind the empty spoon: Otsu's threshold separates the darker spoon, and
the spoon pixels' colour histogram is remembered. A new image's food score is the
share of spoon pixels whose colour the empty spoon never shows; it rises with food.
The "enough food" threshold is tuned on labelled examples (image, grams) for a
requested amount. A food / no-food threshold tells when the user has eaten.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from forkful.perception.segmentation import PerceptionError

BINS = 16  # histogram bins per colour channel


def _bins(pixels: np.ndarray) -> np.ndarray:
    q = (pixels.astype(np.int32) * BINS) // 256
    return (q[..., 0] * BINS + q[..., 1]) * BINS + q[..., 2]


@dataclass(frozen=True)
class SpoonCalibration:
    """The spoon's mask (H, W) uint8 and its empty colour histogram (BINS³, sums to 1)."""

    mask: np.ndarray
    empty_histogram: np.ndarray
    foreign_below: float  # a colour is "foreign" below this empty-histogram share

    @property
    def area(self) -> int:
        return int(np.count_nonzero(self.mask))


def calibrate(empty_images: Sequence[np.ndarray], foreign_below: float = 1e-4,
              ) -> SpoonCalibration:
    """Mask and colour model from images of the empty spoon before a light background."""
    if not empty_images:
        raise PerceptionError("calibration needs at least one image of the empty spoon")
    votes = np.zeros(empty_images[0].shape[:2], np.int32)
    for image in empty_images:
        if image.shape[:2] != votes.shape:
            raise PerceptionError("calibration images must all have the same size")
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        _, dark = cv2.threshold(gray, 0, 1, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
        votes += dark
    mask = (votes * 2 > len(empty_images)).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask)
    if count < 2:
        raise PerceptionError("no spoon found: is the background lighter than the spoon?")
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    mask = np.where(labels == biggest, 255, 0).astype(np.uint8)
    inside = mask > 0
    hist = np.zeros(BINS**3)
    for image in empty_images:
        hist += np.bincount(_bins(image[inside]), minlength=BINS**3)
    return SpoonCalibration(mask, hist / hist.sum(), foreign_below)


def food_score(calibration: SpoonCalibration, image: np.ndarray) -> float:
    """Share of spoon pixels in colours the empty spoon lacks: 0 empty, rising with food."""
    inside = calibration.mask > 0
    if image.shape[:2] != calibration.mask.shape:
        raise PerceptionError(f"image is {image.shape[:2]}, the calibration "
                              f"{calibration.mask.shape}: same camera, same size")
    share = calibration.empty_histogram[_bins(image[inside])]
    return float(np.mean(share < calibration.foreign_below))


@dataclass(frozen=True)
class ThresholdReport:
    """A score threshold and how well it sorts the examples it was tuned on."""

    threshold: float
    accuracy: float
    true_positive_rate: float
    true_negative_rate: float
    examples: int

    def predict(self, score: float) -> bool:
        return score >= self.threshold


def tune_threshold(scores: Sequence[float], positive: Sequence[bool]) -> ThresholdReport:
    """The threshold between sorted scores that classifies ``positive`` most accurately."""
    s = np.asarray(scores, dtype=float)
    y = np.asarray(positive, dtype=bool)
    if s.size == 0 or y.all() or not y.any():
        raise PerceptionError("tuning needs labelled examples of both kinds")
    candidates = np.unique(s)
    mids = np.concatenate([[candidates[0] - 1e-9], (candidates[1:] + candidates[:-1]) / 2,
                           [candidates[-1] + 1e-9]])
    acc = np.array([np.mean((s >= t) == y) for t in mids])
    best = mids[int(np.argmax(acc))]
    pred = s >= best
    return ThresholdReport(float(best), float(acc.max()), float(np.mean(pred[y])),
                           float(np.mean(~pred[~y])), int(s.size))


def evaluate(report: ThresholdReport, scores: Sequence[float],
             positive: Sequence[bool]) -> ThresholdReport:
    """The same threshold's accuracy on other (held-out) examples."""
    s, y = np.asarray(scores, dtype=float), np.asarray(positive, dtype=bool)
    pred = s >= report.threshold
    return ThresholdReport(report.threshold, float(np.mean(pred == y)),
                           float(np.mean(pred[y])) if y.any() else float("nan"),
                           float(np.mean(~pred[~y])) if (~y).any() else float("nan"), s.size)


class SpoonChecker:
    """Calibrated spoon: "enough food?" for a requested amount, and "has the user eaten?"."""

    def __init__(self, calibration: SpoonCalibration) -> None:
        self.calibration = calibration
        self.enough: ThresholdReport | None = None
        self.food: ThresholdReport | None = None

    def tune_enough(self, images: Sequence[np.ndarray], grams: Sequence[float],
                    required_grams: float) -> ThresholdReport:
        """Tune "enough" on labelled (image, grams) examples for ``required_grams`` [g]."""
        scores = [food_score(self.calibration, im) for im in images]
        self.enough = tune_threshold(scores, [g >= required_grams for g in grams])
        return self.enough

    def tune_food(self, images: Sequence[np.ndarray], has_food: Sequence[bool]
                  ) -> ThresholdReport:
        """Tune the food / no-food classifier on labelled examples."""
        scores = [food_score(self.calibration, im) for im in images]
        self.food = tune_threshold(scores, has_food)
        return self.food

    def has_enough(self, image: np.ndarray) -> bool:
        if self.enough is None:
            raise PerceptionError("tune_enough() first: no threshold for 'enough food' yet")
        return self.enough.predict(food_score(self.calibration, image))

    def has_food(self, image: np.ndarray) -> bool:
        if self.food is None:
            raise PerceptionError("tune_food() first: no food / no-food threshold yet")
        return self.food.predict(food_score(self.calibration, image))
