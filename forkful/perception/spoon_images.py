"""Drawn spoon-camera images with known food: a plastic spoon before a light background,
with rice-like or peanut-like blobs of known area (for tests, benchmarks and demos)."""

from __future__ import annotations

import cv2
import numpy as np

#: Grams per pixel of food area in these 160x120 images (a rough, fixed density).
GRAMS_PER_PIXEL = {"rice": 0.004, "peanut": 0.006}
_FOOD_BGR = {"rice": (225, 235, 240), "peanut": (60, 110, 170)}
_SPOON_BGR = (40, 120, 225)


def spoon_image(rng: np.random.Generator, food: str | None = None, pieces: int = 0,
                size: tuple[int, int] = (160, 120), grams: float | None = None
                ) -> tuple[np.ndarray, float]:
    """An image and the grams of food on the spoon in it.

    With ``grams`` [g], pieces are added until the drawn food weighs that much (or the
    spoon is covered), instead of drawing ``pieces`` of them."""
    w, h = size
    shade = rng.uniform(215, 245)
    image = np.full((h, w, 3), shade, np.float64)
    image += np.linspace(-10, 10, w)[None, :, None] * rng.uniform(0.5, 1.5)  # uneven light
    spoon = np.zeros((h, w), np.uint8)
    cv2.ellipse(spoon, (70, 60), (38, 26), 0, 0, 360, 1, -1)  # the bowl
    cv2.rectangle(spoon, (100, 54), (159, 66), 1, -1)  # the handle
    image[spoon > 0] = np.array(_SPOON_BGR) + rng.normal(0, 4, 3)
    area = 0
    wanted = None if grams is None else grams / GRAMS_PER_PIXEL[food or "rice"]  # [px]
    if food is not None and (pieces > 0 or (wanted is not None and wanted > 0)):
        layer = np.zeros((h, w), np.uint8)
        drawn = 0
        while (drawn < pieces) if wanted is None else (drawn < 400):
            cx, cy = rng.normal(70, 12), rng.normal(60, 8)
            axes = (int(rng.uniform(3, 6)), int(rng.uniform(2, 4))) if food == "rice" else (
                int(rng.uniform(5, 8)), int(rng.uniform(4, 6)))
            cv2.ellipse(layer, (int(cx), int(cy)), axes, rng.uniform(0, 180), 0, 360, 1, -1)
            layer &= spoon
            drawn += 1
            if wanted is not None and layer.sum() >= wanted:
                break
        area = int(layer.sum())
        color = np.array(_FOOD_BGR[food], np.float64)
        image[layer > 0] = color + rng.normal(0, 6, (area, 3))
    image += rng.normal(0, 3, image.shape)
    grams = area * GRAMS_PER_PIXEL[food] if food else 0.0
    return np.clip(image, 0, 255).astype(np.uint8), grams
