"""The simulated spoon camera, and the real spoon check tuned on what it sees.

The camera draws the spoon (:func:`forkful.perception.spoon_images.spoon_image`) with
as much food as the simulation put on it, with noise: piece shapes and places,
lighting, and a ``grams_noise`` spread in how much of the food faces the camera.
The feeding loop then decides "enough food?" and "has the user eaten?" with
:class:`forkful.perception.spoon_check.SpoonChecker`, the same code as for a real
camera. That checker is calibrated on empty-spoon images and tuned on labelled
examples, as a caretaker would tune it before a meal.
"""

from __future__ import annotations

import numpy as np

from forkful.perception.spoon_check import SpoonChecker, calibrate
from forkful.perception.spoon_images import spoon_image

#: The drawn images' food for each simulated food.
IMAGE_FOOD = {"rice": "rice", "nuts": "peanut"}


class SpoonCamera:
    """Images of the spoon holding a given amount of food [g]."""

    def __init__(self, food: str, rng: np.random.Generator, grams_noise: float = 0.15) -> None:
        self.food, self.rng, self.grams_noise = IMAGE_FOOD[food], rng, grams_noise

    def image(self, grams: float) -> np.ndarray:
        """A BGR image of the spoon with ``grams`` [g] on it."""
        seen = max(0.0, grams * float(self.rng.normal(1.0, self.grams_noise)))
        return spoon_image(self.rng, self.food, grams=seen)[0]


def tuned_checker(food: str, required_grams: float, seed: int = 0,
                  examples: int = 120) -> SpoonChecker:
    """A spoon check calibrated and tuned on simulated images (seeded)."""
    rng = np.random.default_rng(seed)
    camera = SpoonCamera(food, rng)
    checker = SpoonChecker(calibrate([spoon_image(rng)[0] for _ in range(5)]))
    grams = rng.uniform(0.0, 2.5 * required_grams, examples)
    grams[: examples // 6] = 0.0  # empty spoons too, for the food / no-food classifier
    images = [camera.image(g) for g in grams]
    checker.tune_enough(images, grams, required_grams)
    checker.tune_food(images, grams > 0.2)
    return checker
