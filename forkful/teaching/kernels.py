"""Loading a PSPS step's compiled kernels before the first label needs them.

The smoothing step and the roughness run as numba kernels, cached on disk. A process
loads each kernel the first time it is called: about 0.3 s of CPU for a PSPS step's
kernels (measured on a 5 x 2000 demonstration: 0.27-0.36 s for the first step, 1.2-1.8
ms for the next), under numba's one compiler lock. On a server that is the first label
a replica takes, with every other label waiting behind that lock; a server therefore
calls :func:`load_psps_kernels` as it starts, before it takes requests.
"""

from __future__ import annotations

import numpy as np

from forkful.teaching.psps import PSPS
from forkful.teaching.trajectory import Trajectory

SAMPLES, JOINTS = 32, 5  # a tiny demonstration: the kernels' types, not its size, matter


def load_psps_kernels() -> None:
    """Run each kernel a session's start and a label run, once, on a tiny demonstration:
    the first proposal (no first guess of λ), a failure with its interval (raised
    weights, the previous λ as the guess) and a success."""
    times = np.arange(SAMPLES) * 0.01  # [s]
    phase = np.arange(JOINTS)[None, :]
    positions = np.sin(2 * np.pi * times[:, None] + phase) + 0.01 * np.cos(
        37 * np.arange(SAMPLES)[:, None] + phase)  # [rad], a wiggle no line is within δ of
    run = PSPS(Trajectory(times, positions, name="kernels"), delta0=0.005)
    run.current()
    run.label(False, [[times[8], times[16]]])
    run.current()
    run.label(True)
    run.current()
