"""What one plating run is asked to do (thesis chapter 5): how many slices, in which
pattern, how the pickup is turned and how the fork carries and lets go.

Its own module so the API and the studio can take a run's settings without loading
the run's PyBullet world (:mod:`forkful.plating.plating_loop`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from forkful.plating.layout import Pattern

#: What becomes of one pickup: on the plate, the fork up empty, lost on the way to the
#: plate, or no plan for the slice (skipped, with the transfer's reason codes).
OUTCOMES = ("placed", "missed", "dropped", "skipped")


@dataclass
class PlatingConfig:
    slices: int = 6  # on the board, alternating tomato and mozzarella; all are served
    pattern: Pattern = field(default_factory=Pattern)
    seed: int = 0  # the slices' layout
    rotation: bool = True  # turn the pickup about the slice (False: as recorded)
    rotations: int = 16
    speed: float = 0.10  # [m/s] tool speed carrying
    carry_height: float = 0.10  # [m] the tip over the board's top while carrying
    release_height: float = 0.025  # [m] the tip over the plate when it lets go
    release_angle: float = np.radians(75)  # [rad] below horizontal, tilted to let go
    max_misses: int = 2  # pickups of one slice that come up empty before it is skipped
    realtime: bool = False  # pace cycles to the wall clock (for watching)
