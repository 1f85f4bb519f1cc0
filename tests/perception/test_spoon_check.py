from __future__ import annotations

import itertools

import numpy as np
import pytest

from forkful.perception.segmentation import PerceptionError
from forkful.perception.spoon_check import SpoonChecker, calibrate, evaluate, food_score
from forkful.perception.spoon_images import spoon_image


@pytest.fixture(scope="module")
def checker() -> SpoonChecker:
    rng = np.random.default_rng(0)
    return SpoonChecker(calibrate([spoon_image(rng)[0] for _ in range(5)]))


def _renders(seed: int, food: str, count: int) -> tuple[list[np.ndarray], list[float]]:
    rng = np.random.default_rng(seed)
    pairs = [spoon_image(rng, food, int(rng.integers(0, 40))) for _ in range(count)]
    return [p[0] for p in pairs], [p[1] for p in pairs]


def test_mask_is_the_spoon_and_score_rises_with_food(checker: SpoonChecker) -> None:
    assert 3000 < checker.calibration.area < 4500  # bowl + handle of the drawn spoon
    rng = np.random.default_rng(5)
    scores = [food_score(checker.calibration, spoon_image(rng, "rice", n)[0])
              for n in (0, 5, 15, 40)]
    assert scores[0] < 0.01 and all(a < b for a, b in itertools.pairwise(scores))


@pytest.mark.parametrize(("food", "required"), [("rice", 2.0), ("peanut", 3.0)])
def test_enough_food_threshold_holds_on_held_out_renders(checker: SpoonChecker, food: str,
                                                         required: float) -> None:
    train, grams = _renders(1, food, 150)
    report = checker.tune_enough(train, grams, required)
    assert report.accuracy >= 0.95 and report.examples == 150
    test, test_grams = _renders(2, food, 150)
    scores = [food_score(checker.calibration, im) for im in test]
    held_out = evaluate(report, scores, [g >= required for g in test_grams])
    assert held_out.accuracy >= 0.95, held_out
    assert checker.has_enough(test[int(np.argmax(test_grams))])


def test_food_or_no_food_tells_when_the_user_has_eaten(checker: SpoonChecker) -> None:
    rng = np.random.default_rng(3)
    images, labels = [], []
    for i in range(120):
        pieces = 0 if i % 2 else int(rng.integers(1, 30))
        images.append(spoon_image(rng, "rice" if i % 4 else "peanut", pieces)[0])
        labels.append(pieces > 0)
    report = checker.tune_food(images[:60], labels[:60])
    scores = [food_score(checker.calibration, im) for im in images[60:]]
    assert evaluate(report, scores, labels[60:]).accuracy >= 0.95
    assert not checker.has_food(spoon_image(rng)[0])


def test_errors() -> None:
    with pytest.raises(PerceptionError, match="empty spoon"):
        calibrate([])
    blank = np.full((40, 40, 3), 230, np.uint8)
    with pytest.raises(PerceptionError):
        calibrate([blank])
    checker = SpoonChecker(calibrate([spoon_image(np.random.default_rng(0))[0]]))
    with pytest.raises(PerceptionError, match="tune_enough"):
        checker.has_enough(blank)
