"""Find the next slice in a wrist-camera frame and put it on the table (thesis §2.2, §2.3).

The frame is segmented with the taught colour samples
(:class:`forkful.perception.segmentation.ColorSegmenter`) inside the board's
region of interest: the board's outline on the table, projected into the image at the
camera's pose (FK of the mount). The largest slice of the class wanted is the target.
Its centre pixel's ray meets the board's top raised by the slice's thickness, since
what the camera sees is the slice's top face.

In simulation the samples are taught the way a caretaker teaches them: small crops of
one frame, cut from inside a slice of each kind and from the board, plate and table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forkful.perception.camera import locate_on_table, table_roi_mask
from forkful.perception.segmentation import ColorSegmenter, Instance
from forkful.plating.layout import CLASSES, KINDS, PlatingLayout
from forkful.plating.wrist_camera import WristCamera
from forkful.robots.models.robot_model import RobotModel

SAMPLE_PX = 6  # a taught crop is this many pixels square


@dataclass(frozen=True)
class Detection:
    """A slice found in a frame: its class, pixel centre, area [px] and table point [m]."""

    kind: str
    pixel: tuple[float, float]
    area: int
    xy: np.ndarray  # [m] the slice's centre on the table

    def to_dict(self) -> dict[str, object]:
        return {"class": self.kind, "pixel": [round(v, 1) for v in self.pixel],
                "area": self.area, "xy": [round(float(v), 4) for v in self.xy]}


def project(camera: WristCamera, T_base_camera: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pixels (n, 2) of base-frame points (n, 3) [m]."""
    T = np.linalg.inv(T_base_camera)
    p = np.asarray(points, dtype=float).reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]
    return camera.camera.project(p)


class SliceFinder:
    """Segments frames of ``camera`` over ``layout`` with ``segmenter``."""

    def __init__(self, segmenter: ColorSegmenter, model: RobotModel, layout: PlatingLayout,
                 camera: WristCamera | None = None) -> None:
        self.segmenter, self.model, self.layout = segmenter, model, layout
        self.camera = camera or WristCamera()

    def board_roi(self, q: np.ndarray) -> np.ndarray:
        """The board's region of interest in the image at joints ``q`` (255 inside)."""
        return table_roi_mask(self.camera.camera, self.camera.pose(self.model, q),
                              self.layout.board_polygon(margin=0.004), self.layout.board_top)

    def plate_roi(self, q: np.ndarray) -> np.ndarray:
        return table_roi_mask(self.camera.camera, self.camera.pose(self.model, q),
                              self.layout.plate_polygon(), self.layout.plate_height)

    def locate(self, found: Instance, q: np.ndarray) -> Detection:
        """The table point under an instance's centre pixel, on the raised board top."""
        kind = KINDS[found.label]
        xyz = locate_on_table(self.camera.camera, self.camera.pose(self.model, q),
                              np.array([found.center]), self.layout.board_top,
                              kind.thickness)[0]
        return Detection(found.label, found.center, found.area, xyz[:2])

    def found_in(self, image: np.ndarray, roi: np.ndarray) -> list[Instance]:
        """The slices (largest first within each class) inside a pixel mask ``roi``."""
        return [f for f in self.segmenter.instances(image, roi) if f.label in KINDS]

    def on_board(self, image: np.ndarray, q: np.ndarray) -> list[Detection]:
        """Every slice on the board, largest first within each class."""
        return [self.locate(f, q) for f in self.found_in(image, self.board_roi(q))]

    def target(self, image: np.ndarray, q: np.ndarray, kind: str,
               avoid: list[np.ndarray] | None = None, radius: float = 0.02
               ) -> Detection | None:
        """The largest ``kind`` slice on the board, except those within ``radius`` [m] of
        a place in ``avoid`` (slices skipped before); None when there is none."""
        for d in self.on_board(image, q):
            if d.kind == kind and not any(np.linalg.norm(d.xy - a) < radius
                                          for a in avoid or []):
                return d
        return None

    def seen_at(self, image: np.ndarray, q: np.ndarray, kind: str, xy: np.ndarray,
                z: float, share: float = 0.5) -> bool:
        """Whether a ``kind`` slice shows at table point ``xy`` (height ``z``) [m]: at
        least ``share`` of the pixels within half its radius carry its class."""
        r = KINDS[kind].radius / 2
        a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        disc = table_roi_mask(self.camera.camera, self.camera.pose(self.model, q),
                              np.column_stack([xy[0] + r * np.cos(a), xy[1] + r * np.sin(a)]),
                              z) > 0
        if not disc.any():
            return False
        labels = self.segmenter.label(image)
        return bool(np.mean(labels[disc] == self.segmenter.classes.index(kind)) >= share)


def teach_from_frame(image: np.ndarray, model: RobotModel, layout: PlatingLayout,
                     q: np.ndarray, slices: list[tuple[str, np.ndarray, float]],
                     camera: WristCamera | None = None, **options: float) -> ColorSegmenter:
    """A segmenter taught from crops of ``image`` (taken at joints ``q``): inside one
    slice of each class (``slices``: kind, centre xy [m], top z [m]) and on the board,
    the plate and the table."""
    camera = camera or WristCamera()
    T = camera.pose(model, q)
    half = SAMPLE_PX // 2

    def crop(point: tuple[float, float, float]) -> np.ndarray:
        u, v = np.round(project(camera, T, np.array([point]))[0]).astype(int)
        return image[v - half:v + half, u - half:u + half].copy()

    samples: dict[str, list[np.ndarray]] = {}
    for kind, xy, top in slices:
        if kind in CLASSES and kind not in samples:
            samples[kind] = [crop((xy[0], xy[1], top))]
    bx, by = layout.board_center
    px, py = layout.plate_center
    board_edge = (bx - layout.board_size[0] / 2 + 0.01, by - layout.board_size[1] / 2 + 0.01,
                  layout.board_top)
    background = [crop(board_edge), crop((px, py + layout.plate_radius - 0.015,
                                          layout.plate_height)),
                  crop((px, py - layout.plate_radius - 0.03, 0.0))]
    return ColorSegmenter(samples, background, **options)
