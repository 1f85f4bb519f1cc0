"""Where things lie in the caprese scene (thesis chapter 5): the board, the plate, the
slices spread on the board, and the places on the plate they are served to.

All positions are in the UR5's base frame [m], +z up, the table top at z = 0. The blue
cutting board lies in front of the arm, to its right; the plate (dark slate, so that
mozzarella shows against it) lies beside the board, nearer the arm's left. One wrist
camera view from above the gap between them sees both.

The board's place was chosen from the workspace maps (``forkful workspace``): part of
it is out of the recorded pickup's reach as recorded, and inside it once the pickup may
turn about the slice (thesis Figs. 5.5 and 5.6).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from forkful.errors import ForkfulError

TOMATO, MOZZARELLA = "tomato", "mozzarella"
CLASSES = (TOMATO, MOZZARELLA)


@dataclass(frozen=True)
class SliceKind:
    """A slice is a thin disc: radius and thickness [m], colour (sRGB 0-255)."""

    name: str
    radius: float
    thickness: float
    rgb: tuple[int, int, int]


#: The colours are the median colours of the thesis's own teaching samples
#: (``DemoTomatoSmall.png``, ``DemoMozzSmall.png``, ``DemoBlueBlackBackgroundSmall.png``
#: in ``shared/data/food_images``), so that those samples segment the rendered frames.
KINDS: dict[str, SliceKind] = {
    TOMATO: SliceKind(TOMATO, 0.032, 0.008, (192, 121, 70)),
    MOZZARELLA: SliceKind(MOZZARELLA, 0.030, 0.010, (250, 252, 248)),
}
BOARD_RGB = (2, 62, 131)
PLATE_RGB = (52, 54, 60)
TABLE_RGB = (168, 150, 128)


@dataclass(frozen=True)
class PlatingLayout:
    """The board (centre, size x × y × thickness) and the plate (centre, radius, height)."""

    board_center: tuple[float, float] = (0.55, -0.30)
    board_size: tuple[float, float, float] = (0.30, 0.30, 0.02)
    plate_center: tuple[float, float] = (0.45, 0.07)
    plate_radius: float = 0.12
    plate_height: float = 0.012

    @property
    def board_top(self) -> float:
        return self.board_size[2]

    def board_polygon(self, margin: float = 0.0) -> np.ndarray:
        """The board's outline on its top face (4, 2) [m], shrunk by ``margin`` [m]."""
        cx, cy = self.board_center
        hx, hy = self.board_size[0] / 2 - margin, self.board_size[1] / 2 - margin
        return np.array([[cx - hx, cy - hy], [cx + hx, cy - hy], [cx + hx, cy + hy],
                         [cx - hx, cy + hy]])

    def plate_polygon(self, sides: int = 16) -> np.ndarray:
        a = 2 * np.pi * np.arange(sides) / sides
        return np.column_stack([self.plate_center[0] + self.plate_radius * np.cos(a),
                                self.plate_center[1] + self.plate_radius * np.sin(a)])

    def on_board(self, xy: np.ndarray) -> bool:
        cx, cy = self.board_center
        return bool(abs(xy[0] - cx) <= self.board_size[0] / 2
                    and abs(xy[1] - cy) <= self.board_size[1] / 2)

    def on_plate(self, xy: np.ndarray) -> bool:
        return bool(np.hypot(xy[0] - self.plate_center[0], xy[1] - self.plate_center[1])
                    <= self.plate_radius)

    def surface_z(self, xy: np.ndarray) -> float:
        """The top of what is under ``xy`` [m]: plate, board or table."""
        if self.on_plate(xy):
            return self.plate_height
        return self.board_top if self.on_board(xy) else 0.0


@dataclass(frozen=True)
class Pattern:
    """Where the served slices go on the plate, overlapping as a dish is served.

    ``ring``: ``count`` places on a circle of ``radius`` [m] about the plate's centre,
    from ``start_angle`` [rad]; ``row``: a line through the centre along ``start_angle``,
    ``spacing`` [m] apart.
    """

    kind: Literal["ring", "row"] = "ring"
    radius: float = 0.05
    spacing: float = 0.04
    start_angle: float = np.pi / 2

    def places(self, layout: PlatingLayout, count: int) -> np.ndarray:
        """``count`` places (count, 2) [m], in serving order."""
        if count < 1:
            raise ForkfulError(f"a pattern needs at least one place, got {count}")
        c = np.asarray(layout.plate_center, dtype=float)
        if self.kind == "ring":
            a = self.start_angle + 2 * np.pi * np.arange(count) / count
            out = c + self.radius * np.column_stack([np.cos(a), np.sin(a)])
        elif self.kind == "row":
            s = (np.arange(count) - (count - 1) / 2) * self.spacing
            out = c + np.outer(s, [np.cos(self.start_angle), np.sin(self.start_angle)])
        else:
            raise ForkfulError(f"unknown pattern {self.kind!r}; choose ring or row")
        far = np.hypot(*(out - c).T).max() + max(k.radius for k in KINDS.values())
        if far > layout.plate_radius:
            raise ForkfulError(f"the {self.kind} reaches {far:.3f} m from the plate's centre, "
                               f"past its {layout.plate_radius:.3f} m rim; make it smaller")
        return out


@dataclass
class SliceSpec:
    """One slice as laid out: its kind and centre on the board [m]."""

    kind: str
    xy: np.ndarray = field(default_factory=lambda: np.zeros(2))


def alternating(count: int) -> list[str]:
    """Tomato, mozzarella, tomato, ... (``count`` kinds)."""
    return [CLASSES[k % 2] for k in range(count)]


def spread(layout: PlatingLayout, count: int, rng: np.random.Generator,
           gap: float = 0.008, margin: float = 0.012, tries: int = 4000) -> list[SliceSpec]:
    """``count`` slices (alternating kinds) at random on the board, overlapping nothing:
    centres at least the two radii plus ``gap`` [m] apart, each ``margin`` [m] inside
    the board's edge."""
    kinds = alternating(count)
    placed: list[SliceSpec] = []
    for kind in kinds:
        r = KINDS[kind].radius
        lo = np.asarray(layout.board_center) - np.asarray(layout.board_size[:2]) / 2 + r + margin
        hi = np.asarray(layout.board_center) + np.asarray(layout.board_size[:2]) / 2 - r - margin
        for _ in range(tries):
            xy = rng.uniform(lo, hi)
            if all(np.linalg.norm(xy - s.xy) >= r + KINDS[s.kind].radius + gap for s in placed):
                placed.append(SliceSpec(kind, xy))
                break
        else:
            raise ForkfulError(f"{count} slices do not fit on the board without overlapping; "
                               "use fewer")
    return placed
