"""Simulated food in a plate: a height field that the spoon scoops from (thesis §3.2.2).

The plate holds a layer of food, stored as its thickness h [m] on a square grid of
cells. A scoop sweeps the spoon along a path of tip points. The spoon's bowl is a
parabolic trough ``spoon.width`` [m] wide whose bottom follows the path. In the order
the spoon reaches them, the cells under the bowl lose the food above its bottom,
until the spoon holds ``spoon.capacity`` [g]. What lies further along the stroke
stays on the plate.

Foods differ in how the plate recovers after a scoop:
- **rice** (fried rice) is cohesive. It keeps the hole the spoon left, so scooping
  the same place again finds less and less.
- **nuts** are free-flowing. After each scoop the surface relaxes toward the angle
  of repose: wherever the slope between neighbouring cells is steeper, a share
  ``settling`` of the excess slides downhill, repeated ``settle_iterations`` times.
  The hole fills in from around it, as the thesis saw peanuts "settle".

Parameters and units are in :class:`FoodParams`. Mass is conserved except for what
the spoon takes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from forkful.errors import ForkfulError


@dataclass(frozen=True)
class FoodParams:
    """One food's physical parameters."""

    name: str
    density: float  # [g/cm³] bulk density of the food as it lies on the plate
    repose_deg: float  # [deg] angle of repose: steeper slopes slide (if settling > 0)
    settling: float  # [-] share of a slope's excess moved per relaxation step, 0..1
    settle_iterations: int = 60  # relaxation steps after each scoop


RICE = FoodParams("rice", density=0.55, repose_deg=90.0, settling=0.0)
NUTS = FoodParams("nuts", density=0.60, repose_deg=28.0, settling=0.45)
FOODS = {"rice": RICE, "nuts": NUTS}


def food(name: str, **changes: float) -> FoodParams:
    """A named food (rice | nuts), with any parameter changed."""
    if name not in FOODS:
        raise ForkfulError(f"unknown food {name!r}; choose one of: {', '.join(FOODS)}")
    return replace(FOODS[name], **changes)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Spoon:
    width: float = 0.032  # [m] bowl width across the stroke
    depth: float = 0.010  # [m] bowl depth at its centre line
    capacity: float = 6.0  # [g] most it holds


class Plate:
    """A rectangle of food, ``size`` [m] (x, y), centred on the origin, ``cell`` [m] grid."""

    def __init__(self, params: FoodParams, size: tuple[float, float] = (0.16, 0.12),
                 cell: float = 0.0025, thickness: float = 0.03,
                 rng: np.random.Generator | None = None) -> None:
        self.params, self.cell = params, float(cell)
        nx, ny = round(size[0] / cell), round(size[1] / cell)
        self.x = (np.arange(nx) + 0.5) * cell - size[0] / 2  # cell centres [m]
        self.y = (np.arange(ny) + 0.5) * cell - size[1] / 2
        rng = rng or np.random.default_rng(0)
        self.h = np.full((nx, ny), float(thickness)) + rng.normal(0, 0.0005, (nx, ny))
        self.h = np.clip(self.h, 0.0, None)  # food thickness per cell [m]
        self._cell_cm3 = (cell * 100) ** 2 * 100  # [cm³] per metre of thickness

    @property
    def grams(self) -> float:
        """Food left on the plate [g]."""
        return float(self.h.sum() * self._cell_cm3 * self.params.density)

    def scoop(self, path: np.ndarray, spoon: Spoon, on_spoon: float = 0.0) -> float:
        """Sweep the spoon along ``path`` (n, 3) [m] (tip: x, y, bowl-bottom height above
        the plate); returns the grams it picked up (on top of ``on_spoon`` already held)."""
        path = np.asarray(path, dtype=float)
        if path.ndim != 2 or path.shape[1] != 3:
            raise ForkfulError(f"a scoop path is (n, 3) points, got {path.shape}")
        X, Y = np.meshgrid(self.x, self.y, indexing="ij")
        half = spoon.width / 2
        per_metre = self._cell_cm3 * self.params.density  # [g] per metre of thickness
        room = max(0.0, spoon.capacity - on_spoon)
        grams = 0.0
        for (px, py, pz), d in zip(path, _directions(path), strict=True):
            across = np.abs(-(X - px) * d[1] + (Y - py) * d[0])  # distance across the stroke
            along = np.abs((X - px) * d[0] + (Y - py) * d[1])
            under = (across < half) & (along < self.cell)
            if not under.any():
                continue
            bottom = pz + spoon.depth * (across[under] / half) ** 2  # parabolic bowl
            take = np.clip(self.h[under] - bottom, 0.0, None)
            got = float(take.sum() * per_metre)
            if got <= 0.0:
                continue
            if grams + got > room:  # full: what is left ahead of the spoon stays put
                take *= (room - grams) / got
                got = room - grams
            self.h[under] -= take
            grams += got
            if grams >= room:
                break
        self.settle()
        return grams

    def settle(self) -> None:
        """Slopes steeper than the angle of repose slide downhill (nothing if settling = 0)."""
        p = self.params
        if p.settling <= 0:
            return
        limit = np.tan(np.radians(p.repose_deg)) * self.cell  # [m] largest stable step
        for _ in range(p.settle_iterations):
            moved = False
            for axis in (0, 1):
                diff = np.diff(self.h, axis=axis)  # h[i+1] - h[i]
                excess = np.sign(diff) * np.clip(np.abs(diff) - limit, 0.0, None)
                if not excess.any():
                    continue
                flow = p.settling * excess / 4  # from the higher cell to the lower one
                # a cell cannot give more than it has
                src = np.where(flow > 0, np.take(self.h, range(1, self.h.shape[axis]),
                                                 axis=axis),
                               np.take(self.h, range(0, self.h.shape[axis] - 1), axis=axis))
                flow = np.sign(flow) * np.minimum(np.abs(flow), src / 4)
                pad = [(0, 0), (0, 0)]
                pad[axis] = (0, 1)
                gain = np.pad(flow, pad)
                pad[axis] = (1, 0)
                loss = np.pad(flow, pad)
                self.h += gain - loss
                moved = True
            if not moved:
                break


def _directions(path: np.ndarray) -> np.ndarray:
    """Unit xy direction of travel at each path point (x for a vertical dip)."""
    d = np.gradient(path[:, :2], axis=0) if len(path) > 1 else np.zeros((1, 2))
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(norm > 1e-9, d / np.maximum(norm, 1e-12), np.array([[1.0, 0.0]]))
    return d


def scoop_stroke(length: float = 0.045, bottom: float = 0.004, top: float = 0.05,
                 points: int = 40) -> np.ndarray:
    """The default scoop: the bowl comes down from ``top`` [m] above the plate, drags
    ``length`` [m] along +x, reaching ``bottom`` [m] above the plate mid-stroke, and
    lifts out.

    Points (n, 3) [m] relative to the stroke's middle; z is the bowl bottom's height
    above the plate."""
    s = np.linspace(0.0, 1.0, points)
    x = (s - 0.5) * length
    z = top - (top - bottom) * np.sin(np.pi * s) ** 0.5
    return np.column_stack([x, np.zeros_like(x), z])
