"""Colour segmentation from taught samples (thesis section 2.3).

The teacher gives one tiny image per food class and one or more of the background.
Every pixel takes the class of its nearest sample colour (Euclidean distance in RGB).
Each class's mask is then eroded and dilated, and split into connected components.
Each component is an instance with a centre, an area and a box; the largest one of
a class is its target.

Labelling is exact and fast. A lookup table over 6-bit RGB cells (64³) holds the
class of every cell whose colours all share one nearest class. That holds when, at
the cell's centre, the second-nearest class is farther than the nearest by more than
the cell's diameter. Pixels in the remaining cells, near a class boundary, are
labelled exactly with a KD-tree per class, each distinct colour once, and remembered
(a video stream keeps showing the same colours). Ties go to the earlier class, as in
the brute-force rule, so the result equals brute force pixel for pixel
(:func:`label_brute_force`, checked by the tests).

Real frames show more than the taught classes: a white plate, a robot, a wall. A
colour farther than ``max_distance`` (RGB units) from every taught sample is no food:
it is counted as background (in the table, a cell wholly beyond the distance is
background; one straddling it is decided pixel by pixel). Components are then kept
only when food-like: at least ``min_area`` pixels, half the pixels of the smallest
taught sample (a sample is cut from inside one item) and a share
``min_area_fraction`` of the frame; at most ``max_area_fraction`` of it; and solid
(area over convex-hull area ≥ ``min_solidity``): a slice is a compact blob, not a
frame-wide smear. Nor is a blob many times the size of the class's other items a food
item: the board or a tablecloth in the food's colour (a real photo gave the board,
18,687 px, as a "tomato" beside 2-5 thousand pixel slices). A component over
``max_size_ratio`` × the median area of at least two other items of its class is
rejected, and :meth:`ColorSegmenter.instances` reports it with its reason.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial import cKDTree

from forkful.errors import ForkfulError, InputTooLargeError

BACKGROUND = "background"
_BITS = 6
_CELL = 256 >> _BITS  # width of one LUT cell per channel
_BLOCK = 1 << 18  # colours labelled exactly at once; a quarter of the pixels at once


class PerceptionError(ForkfulError, ValueError):
    """Bad perception input: unreadable images, empty samples, unknown classes."""


class ImageTooLargeError(PerceptionError, InputTooLargeError):
    """An image with more pixels than the configured limit (HTTP 413)."""


#: Largest image decoded [pixels]: 25 megapixels is 75 MB as BGR, about 4 × a 12 MP
#: phone photo. A file that declares more is refused from its header, before decoding
#: (a few hundred KB of PNG can declare 20000 × 20000).
MAX_IMAGE_PIXELS = 25_000_000


def image_size(data: bytes, what: str = "image") -> tuple[int, int]:
    """(width, height) [px] from an image file's header, without decoding its pixels."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(data)) as im:
            return int(im.size[0]), int(im.size[1])
    except Image.DecompressionBombError:  # Pillow's own far higher limit
        raise ImageTooLargeError(f"{what} declares over {2 * Image.MAX_IMAGE_PIXELS} "
                                 "pixels") from None
    except (UnidentifiedImageError, OSError, ValueError):
        raise PerceptionError(f"{what} is not an image (PNG, JPEG, BMP, TIFF or WebP)") from None


def decode_image(data: bytes, what: str = "image",
                 max_pixels: int = MAX_IMAGE_PIXELS) -> np.ndarray:
    """A colour image (H, W, 3) uint8 BGR from file bytes, its size checked first."""
    if not data:
        raise PerceptionError(f"{what} is empty")
    width, height = image_size(data, what)
    if width * height > max_pixels:
        raise ImageTooLargeError(f"{what} is {width} × {height} = {width * height} pixels; "
                                 f"the limit is {max_pixels} pixels")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise PerceptionError(f"{what} could not be decoded as an image")
    return image


def read_image(path: str | Path, max_pixels: int = MAX_IMAGE_PIXELS) -> np.ndarray:
    """A colour image (H, W, 3) uint8, BGR as OpenCV reads it; a clear error if it can't."""
    try:
        data = Path(path).read_bytes()
    except OSError:
        raise PerceptionError(f"cannot read image {path!s} (missing, or not an image file)"
                              ) from None
    return decode_image(data, f"image {path!s}", max_pixels)


@dataclass(frozen=True)
class Instance:
    """One connected component: class, centre (x, y) [px], area [px], box (x, y, w, h) [px]."""

    label: str
    center: tuple[float, float]
    area: int
    box: tuple[int, int, int, int]

    def to_dict(self) -> dict[str, object]:
        return {"class": self.label, "center": list(self.center), "area": self.area,
                "box": list(self.box)}


def _pixels(images: Sequence[np.ndarray]) -> np.ndarray:
    return np.concatenate([np.asarray(im, dtype=np.uint8).reshape(-1, 3) for im in images])


def _packed(px: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 colours as ``0xRRGGBB`` int32 (sorting them sorts the rows)."""
    packed = px[:, 0].astype(np.int32) << 16
    packed |= px[:, 1].astype(np.int32) << 8
    packed |= px[:, 2]
    return packed


def _distinct_colours(px: np.ndarray) -> np.ndarray:
    """The distinct rows of (N, 3) uint8 colours, sorted: ``np.unique(px, axis=0)``, but
    as one integer sort (a tenth of the time and memory of a row-wise unique)."""
    u = np.unique(_packed(px))
    return np.stack([u >> 16, (u >> 8) & 255, u & 255], 1).astype(np.uint8)


def label_brute_force(image: np.ndarray, samples: Sequence[np.ndarray],
                      max_distance: float | None = None) -> np.ndarray:
    """The reference: each pixel's nearest sample over all classes, by full distances;
    beyond ``max_distance`` of every sample, the last class (the background)."""
    colors = np.concatenate(samples).astype(np.float64)
    owner = np.concatenate([np.full(len(s), k) for k, s in enumerate(samples)])
    px = image.reshape(-1, 3).astype(np.float64)
    out = np.empty(len(px), dtype=np.int32)
    for start in range(0, len(px), 4096):  # in blocks, to bound memory
        block = px[start:start + 4096]
        d = ((block[:, None, :] - colors[None, :, :]) ** 2).sum(axis=2)
        near = owner[np.argmin(d, axis=1)]
        if max_distance is not None:
            near[np.sqrt(d.min(axis=1)) > max_distance] = len(samples) - 1
        out[start:start + 4096] = near
    return out.reshape(image.shape[:2])


class ColorSegmenter:
    """Classes taught by sample images; labels, masks and instances of new images."""

    def __init__(self, samples: Mapping[str, Sequence[np.ndarray]],
                 background: Sequence[np.ndarray], kernel: int = 3, min_area: int = 20,
                 max_distance: float | None = 32.0, min_area_fraction: float = 0.002,
                 max_area_fraction: float = 1.0, min_solidity: float = 0.7,
                 max_size_ratio: float = 4.0) -> None:
        if not samples:
            raise PerceptionError("give at least one food class with a sample image")
        if not background:
            raise PerceptionError("give at least one background sample image")
        if BACKGROUND in samples:
            raise PerceptionError(f"{BACKGROUND!r} is reserved for the background samples")
        self.classes = [*samples, BACKGROUND]
        self.samples = [_distinct_colours(_pixels(samples[c])) for c in samples]
        self.samples.append(_distinct_colours(_pixels(background)))
        for name, s in zip(self.classes, self.samples, strict=True):
            if s.size == 0:
                raise PerceptionError(f"the samples of {name!r} have no pixels")
        self.kernel = np.ones((kernel, kernel), np.uint8) if kernel > 1 else None
        self.min_area = min_area
        if max_distance is not None and not max_distance > 0:
            raise PerceptionError(f"max_distance must be positive, got {max_distance}")
        self.max_distance = max_distance
        self.min_area_fraction, self.max_area_fraction = min_area_fraction, max_area_fraction
        # A sample is cut from inside one item: an item has at least half its pixels.
        self.min_sample_area = min(sum(np.asarray(im).shape[0] * np.asarray(im).shape[1]
                                       for im in samples[c]) for c in samples) // 2
        self.min_solidity = min_solidity
        self.max_size_ratio = max_size_ratio
        self._trees = [cKDTree(s.astype(np.float64)) for s in self.samples]
        self._exact: np.ndarray | None = None
        self._build_lut()

    def _build_lut(self) -> None:
        axis = np.arange(1 << _BITS) * _CELL + (_CELL - 1) / 2.0  # cell centres
        centres = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
        dist = np.stack([t.query(centres)[0] for t in self._trees], axis=1)
        order = np.argsort(dist, axis=1, kind="stable")
        best = np.take_along_axis(dist, order[:, :1], 1)[:, 0]
        second = np.take_along_axis(dist, order[:, 1:2], 1)[:, 0] if dist.shape[1] > 1 else (
            np.full_like(best, np.inf))
        diameter = np.sqrt(3.0) * (_CELL - 1)  # farthest two colours inside one cell
        self._lut = order[:, 0].astype(np.int8)
        self._lut[second - best <= diameter] = -1  # decide these pixel by pixel
        if self.max_distance is not None:  # every colour of the cell within diameter/2
            self._lut[best - diameter / 2 > self.max_distance] = len(self.classes) - 1
            straddles = np.abs(best - self.max_distance) <= diameter / 2
            self._lut[straddles] = -1
        self.ambiguous_fraction = float(np.mean(self._lut < 0))

    def label(self, image: np.ndarray) -> np.ndarray:
        """Class index (into ``classes``) of every pixel, (H, W) int8; equals brute force."""
        image = np.ascontiguousarray(image, dtype=np.uint8)
        if image.ndim != 3 or image.shape[2] != 3:
            raise PerceptionError(f"expected a colour image (H, W, 3), got {image.shape}")
        labels = np.empty(image.shape[:2], np.int8)
        rows = max(1, _BLOCK * 4 // max(1, image.shape[1]))
        for top in range(0, image.shape[0], rows):  # in row blocks, to bound memory
            labels[top:top + rows] = self._label_block(image[top:top + rows])
        return labels

    def _label_block(self, image: np.ndarray) -> np.ndarray:
        shift = 8 - _BITS
        index = (image[..., 0] >> shift).astype(np.int32) << (2 * _BITS)
        index |= (image[..., 1] >> shift).astype(np.int32) << _BITS
        index |= image[..., 2] >> shift
        labels = self._lut[index]
        todo = labels < 0
        if todo.any():
            packed = _packed(image[todo])
            if self._exact is None:  # exact labels of colours seen near a boundary
                self._exact = np.full(1 << 24, -1, np.int8)
            new = np.unique(packed[self._exact[packed] < 0])
            for start in range(0, new.size, _BLOCK):
                self._label_exactly(new[start:start + _BLOCK])
            labels[todo] = self._exact[packed]
        return labels

    def _label_exactly(self, packed: np.ndarray) -> None:
        """The nearest class of each colour (``0xRRGGBB``) by its exact distances."""
        assert self._exact is not None
        colors = np.stack([packed >> 16, (packed >> 8) & 255, packed & 255], 1).astype(float)
        dist = np.stack([t.query(colors)[0] for t in self._trees], axis=1)
        owner = np.argmin(dist, axis=1)  # the first class on ties
        if self.max_distance is not None:
            owner[dist.min(axis=1) > self.max_distance] = len(self.classes) - 1
        self._exact[packed] = owner

    def instances(self, image: np.ndarray, roi: np.ndarray | None = None,
                  rejected: list[tuple[Instance, str]] | None = None) -> list[Instance]:
        """Every food instance (largest first within each class), inside ``roi`` if given;
        blobs of a food's colour but not its size go to ``rejected`` with the reason."""
        labels = self.label(image)
        frame = int(labels.size if roi is None else np.count_nonzero(roi))
        found: list[Instance] = []
        for k, name in enumerate(self.classes[:-1]):
            mask = (labels == k).astype(np.uint8)
            if roi is not None:
                mask &= (roi > 0).astype(np.uint8)
            if self.kernel is not None:
                mask = cv2.dilate(cv2.erode(mask, self.kernel), self.kernel)
            count, comp, stats, centroids = cv2.connectedComponentsWithStats(mask,
                                                                              connectivity=8)
            parts = [Instance(name, (float(centroids[i, 0]), float(centroids[i, 1])),
                              int(stats[i, cv2.CC_STAT_AREA]),
                              tuple(int(v) for v in stats[i, :4]))  # type: ignore[arg-type]
                     for i in range(1, count) if self._food_like(comp, i, stats[i], frame)]
            kept, too_large = self._sized_like_the_others(parts)
            found += sorted(kept, key=lambda p: -p.area)
            if rejected is not None:
                rejected += too_large
        return found

    def _sized_like_the_others(self, parts: list[Instance]
                               ) -> tuple[list[Instance], list[tuple[Instance, str]]]:
        """``parts`` of one class split: those within ``max_size_ratio`` of the median
        area of the others (when there are two or more), and the rest with a reason."""
        areas = np.array([p.area for p in parts], dtype=float)
        kept, rejected = [], []
        for k, part in enumerate(parts):
            others = np.delete(areas, k)
            typical = float(np.median(others)) if others.size >= 2 else float("inf")
            if part.area > self.max_size_ratio * typical:
                rejected.append((part, f"{part.area} px, {part.area / typical:.1f} × the "
                                       f"median of the other {part.label} items "
                                       f"({typical:.0f} px): not a food item"))
            else:
                kept.append(part)
        return kept, rejected

    def _food_like(self, components: np.ndarray, i: int, stat: np.ndarray, frame: int
                   ) -> bool:
        """Whether component ``i`` has a food item's size and shape (see the module)."""
        area = int(stat[cv2.CC_STAT_AREA])
        if area < max(self.min_area, self.min_sample_area, self.min_area_fraction * frame):
            return False
        if area > self.max_area_fraction * frame:
            return False
        x, y, w, h = (int(v) for v in stat[:4])
        blob = (components[y:y + h, x:x + w] == i).astype(np.uint8)
        contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        hull = cv2.contourArea(cv2.convexHull(np.concatenate(contours)))
        return hull > 0 and area / hull >= self.min_solidity

    def targets(self, image: np.ndarray, roi: np.ndarray | None = None) -> dict[str, Instance]:
        """The largest instance of each class that has one."""
        return largest_per_class(self.instances(image, roi))


def largest_per_class(found: Sequence[Instance]) -> dict[str, Instance]:
    """The first (largest) instance of each class in an :meth:`instances` list."""
    out: dict[str, Instance] = {}
    for inst in found:
        out.setdefault(inst.label, inst)
    return out


def polygon_mask(shape: tuple[int, int], polygon: np.ndarray) -> np.ndarray:
    """A uint8 mask (255 inside) of a pixel polygon (m, 2), filled with OpenCV."""
    mask = np.zeros(shape, np.uint8)
    pts = np.round(np.asarray(polygon, dtype=np.float64)).astype(np.int32)
    if len(pts) < 3:
        raise PerceptionError("a region of interest needs at least 3 corners")
    cv2.fillPoly(mask, [pts], 255)
    return mask


def overlay(image: np.ndarray, segmenter: ColorSegmenter, found: Sequence[Instance],
            roi: np.ndarray | None = None) -> np.ndarray:
    """A picture for people: class colours blended in, boxes, centres and the ROI outline."""
    labels = segmenter.label(image)
    palette = np.array([(60, 60, 230), (230, 230, 230), (60, 200, 60), (0, 200, 255),
                        (200, 60, 200)], np.uint8)
    tint = image.copy()
    for k in range(len(segmenter.classes) - 1):
        tint[labels == k] = palette[k % len(palette)]
    out = cv2.addWeighted(image, 0.55, tint, 0.45, 0)
    if roi is not None:
        contours, _ = cv2.findContours((roi > 0).astype(np.uint8), cv2.RETR_EXTERNAL,
                                       cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, (255, 255, 255), 1)
    targets = largest_per_class(found)
    for inst in found:
        x, y, w, h = inst.box
        best = targets[inst.label] is inst
        cv2.rectangle(out, (x, y), (x + w, y + h), (0, 255, 255) if best else (0, 160, 255),
                      2 if best else 1)
        cx, cy = (round(v) for v in inst.center)
        cv2.drawMarker(out, (cx, cy), (0, 0, 0), cv2.MARKER_CROSS, 12, 2)
        cv2.putText(out, f"{inst.label} {inst.area}px", (x, max(12, y - 4)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return out
