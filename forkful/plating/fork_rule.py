"""How a fork and a slice behave, as a rule (there is no physics model of a tomato slice).

The thesis (§5.1) observes: pierced from above, tilted to horizontal and lifted, the
slice stays on the fork; with the prongs held vertical it slides off, which is how it
is put down. The rule, checked after every control period:

1. **Pierce.** A slice lying free is pierced when the fork tip is within
   ``pierce_radius`` × its radius of its centre (horizontally), below its top face and
   at most ``pierce_depth`` under its bottom, with the prongs within
   ``pierce_angle`` of straight down.
2. **Hold.** While the tip stays within ``clearance`` above the surface under the
   slice (board, plate or table), that surface still carries it, at any angle.
   Higher up it stays on while the prongs are within ``hold_angle`` of horizontal
   and the tip moves slower than ``max_speed``.
3. **Fall.** Otherwise it slides off, and lands level on whatever is under its centre
   (plate, board or table), on top of any slice there. Tilting the prongs towards
   vertical over the plate is how a slice is served.

A held slice lies level on the prongs, resting on them. Its centre keeps the offset
from the tip it was pierced at (a slice pierced off-centre is served off-centre),
less ``seat`` × its radius along the prongs' horizontal part: none with the prongs
vertical, the whole of it with them level.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from forkful.plating.layout import KINDS, PlatingLayout, SliceSpec


@dataclass(frozen=True)
class ForkRule:
    pierce_radius: float = 0.6  # share of the slice's radius
    pierce_depth: float = 0.004  # [m] the tip may go this far under the slice (the board)
    pierce_angle: float = np.radians(30)  # [rad] from straight down
    clearance: float = 0.02  # [m] above the pick surface the board still carries it
    hold_angle: float = np.radians(40)  # [rad] from horizontal, once lifted
    max_speed: float = 0.35  # [m/s] of the tip, once lifted
    seat: float = 0.5  # share of the radius the centre lies behind the tip


@dataclass
class Slice:
    """A slice's state: ``free`` (lying at ``xy``, top at ``top``), or ``held``."""

    index: int
    kind: str
    xy: np.ndarray
    z: float  # [m] the slice's bottom
    state: str = "free"  # free | held
    where: str = "board"  # board | plate | table (for a free slice)
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))  # [m] centre - tip
    history: list[str] = field(default_factory=list)

    @property
    def radius(self) -> float:
        return KINDS[self.kind].radius

    @property
    def thickness(self) -> float:
        return KINDS[self.kind].thickness

    @property
    def top(self) -> float:
        return self.z + self.thickness


def prong_angles(T_tip: np.ndarray) -> tuple[float, float]:
    """(angle below horizontal, angle from straight down) [rad] of the prongs (tip +x)."""
    x = np.asarray(T_tip)[:3, 0]
    below = float(np.arcsin(np.clip(-x[2], -1.0, 1.0)))
    return below, float(np.pi / 2 - below)


class SliceWorld:
    """The slices of one layout and the rule that moves them with the fork."""

    def __init__(self, layout: PlatingLayout, slices: list[SliceSpec],
                 rule: ForkRule | None = None) -> None:
        self.layout, self.rule = layout, rule or ForkRule()
        self.slices = [Slice(i, s.kind, np.asarray(s.xy, dtype=float).copy(),
                             layout.board_top) for i, s in enumerate(slices)]
        self._tip_prev: np.ndarray | None = None

    @property
    def held(self) -> Slice | None:
        return next((s for s in self.slices if s.state == "held"), None)

    def update(self, T_tip: np.ndarray, dt: float) -> None:
        """Apply the rule for one period of ``dt`` [s] with the tip at ``T_tip`` (4x4)."""
        r = self.rule
        tip = np.asarray(T_tip)[:3, 3]
        speed = 0.0 if self._tip_prev is None else float(
            np.linalg.norm(tip - self._tip_prev)) / dt
        self._tip_prev = tip.copy()
        below, from_down = prong_angles(T_tip)
        held = self.held
        if held is None:
            if from_down > r.pierce_angle:
                return
            for s in self.slices:
                if (s.state == "free" and np.hypot(*(tip[:2] - s.xy)) < r.pierce_radius * s.radius
                        and s.z - r.pierce_depth <= tip[2] <= s.top):
                    s.state, s.offset = "held", s.xy - tip[:2]
                    s.history.append("pierced")
                    break
            return
        self._seat(held, T_tip)
        if tip[2] <= self.layout.surface_z(held.xy) + r.clearance:
            return  # the board (or plate) under it still carries it
        if abs(below) > r.hold_angle:
            self.drop(f"slid off: prongs {np.degrees(below):.0f}° from horizontal")
        elif speed > r.max_speed:
            self.drop(f"shaken off: the tip moved at {speed:.2f} m/s")

    def _seat(self, s: Slice, T_tip: np.ndarray) -> None:
        T = np.asarray(T_tip)
        s.xy = T[:2, 3] + s.offset - self.rule.seat * s.radius * T[:2, 0]
        s.z = float(T[2, 3])

    def drop(self, why: str = "dropped") -> Slice | None:
        """The held slice (if any) falls, level, onto what is under its centre."""
        s = self.held
        if s is None:
            return None
        under = self.layout.surface_z(s.xy)
        for other in self.slices:  # on top of a slice it overlaps
            if (other is not s and other.state == "free"
                    and np.linalg.norm(other.xy - s.xy) < other.radius + s.radius
                    and other.top > under):
                under = other.top
        s.state, s.z = "free", under
        s.where = ("plate" if self.layout.on_plate(s.xy)
                   else "board" if self.layout.on_board(s.xy) else "table")
        s.history.append(f"{why}; landed on the {s.where}")
        return s
