"""The 2D rice-serving world of thesis section 4.3.1, with an automatic teacher.

A 500 x 800 px map (x right, y up, pixels): a table along the bottom, a bowl of rice
on the right (pick-up) and a bowl on the left whose green area is where the rice is
deposited. The spoon is a point. A trajectory succeeds when it goes from the start
into the rice, then into the green area, without ever touching the table or a bowl.

:func:`demonstration` draws a 544-point "mouse-drawn" demonstration that does this
(deterministic from its seed); :class:`RiceTeacher` judges any trajectory, and says
when it went wrong, standing in for the person clicking success or failure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from forkful.teaching.trajectory import Source, Trajectory

WIDTH, HEIGHT = 800, 500  # [px]
TABLE_TOP = 60.0  # [px]: everything below is table
DEMO_SAMPLES = 544
DEMO_RATE_HZ = 60.0  # a mouse reports at about 60 Hz


def _bowl(x_left: float, x_right: float, rim: float = 200.0, bottom: float = 70.0,
          slope: float = 25.0) -> np.ndarray:
    """A bowl's cross-section as a polyline: rim-left, bottom-left, bottom-right, rim-right."""
    return np.array([[x_left, rim], [x_left + slope, bottom], [x_right - slope, bottom],
                     [x_right, rim]], dtype=float)


RICE_BOWL = _bowl(500.0, 700.0)
DEPOSIT_BOWL = _bowl(100.0, 300.0)
#: The rice inside the right bowl (the region to pass through to pick up food) [px].
RICE_REGION = np.array([[527, 72], [673, 72], [684, 118], [516, 118]], dtype=float)
#: The green deposit area inside the left bowl [px].
DEPOSIT_REGION = np.array([[127, 72], [273, 72], [282, 112], [118, 112]], dtype=float)
START = (400.0, 420.0)
END = (190.0, 240.0)

# (time fraction, x, y): the path a teacher draws, before the hand's wobble.
_WAYPOINTS = np.array([
    (0.00, *START), (0.12, 555, 300), (0.23, 560, 165), (0.33, 572, 96), (0.43, 636, 100),
    (0.51, 648, 170), (0.60, 600, 320), (0.71, 260, 330), (0.80, 205, 190), (0.88, 198, 92),
    (0.94, 188, 110), (1.00, *END),
])


def _walls() -> np.ndarray:
    """Every obstacle segment (bowl walls and bottoms), (m, 2, 2) [px]."""
    segments = []
    for bowl in (RICE_BOWL, DEPOSIT_BOWL):
        segments += [bowl[i: i + 2] for i in range(len(bowl) - 1)]
    return np.array(segments)


WALLS = _walls()


#: The waypoints in free space (over the bowls, between them): where people differ.
FREE_WAYPOINTS = (1, 6, 7)


def demonstration(seed: int = 7, n: int = DEMO_SAMPLES, wander: float = 0.0,
                  warp: float = 0.0) -> Trajectory:
    """The generated mouse-drawn demonstration: ``n`` points at 60 Hz, integer pixels.

    ``wander`` [px] moves the free-space waypoints at random (another person's route
    between the bowls), ``warp`` shifts the inner waypoints' times by up to that share
    of their gaps (faster here, slower there); both 0 for the thesis's one demo."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / DEMO_RATE_HZ
    points = _WAYPOINTS.copy()
    if wander:
        points[list(FREE_WAYPOINTS), 1:] += rng.normal(0.0, wander, (len(FREE_WAYPOINTS), 2))
    if warp:
        gaps = np.diff(points[:, 0])
        points[1:-1, 0] += rng.uniform(-warp, warp, len(points) - 2) * np.minimum(
            gaps[:-1], gaps[1:]) / 2
    frac = points[:, 0] * t[-1]
    path = PchipInterpolator(frac, points[:, 1:], axis=0)(t)
    # The hand's wobble: a slow random drift plus jitter, zero at both ends.
    drift = np.cumsum(rng.normal(0.0, 0.6, (n, 2)), axis=0)
    drift -= np.linspace(drift[0], drift[-1], n)
    kernel = np.hanning(15)
    kernel /= kernel.sum()
    drift = np.column_stack([np.convolve(drift[:, k], kernel, mode="same") for k in range(2)])
    jitter = rng.normal(0.0, 0.8, (n, 2))
    jitter[0] = jitter[-1] = 0.0
    xy = np.round(path + drift + jitter)  # mouse positions are whole pixels
    return Trajectory(times=t, positions=xy, names=("x", "y"), source=Source.GENERATED,
                      space="task", name="2D rice-serving demonstration (mouse-drawn)")


def inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Which ``points`` (n, 2) lie inside ``polygon`` (m, 2), by ray casting."""
    x, y = points[:, 0][:, None], points[:, 1][:, None]
    x0, y0 = polygon[:, 0], polygon[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return (np.sum(crosses & (x < x_at), axis=1) % 2) == 1


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
        b[..., 0] - o[..., 0])


def segment_hits(path: np.ndarray, walls: np.ndarray = WALLS) -> np.ndarray:
    """Which path segments (i -> i+1) touch or cross any wall segment, (n-1,) bool."""
    p, q = path[:-1, None, :], path[1:, None, :]
    a, b = walls[None, :, 0, :], walls[None, :, 1, :]
    d1, d2 = _cross(a, b, p), _cross(a, b, q)
    d3, d4 = _cross(p, q, a), _cross(p, q, b)
    return np.any((d1 * d2 <= 0) & (d3 * d4 <= 0), axis=1)


@dataclass
class Verdict:
    """The teacher's answer: success, the reasons for a failure, and where it happened [s]."""

    success: bool
    reasons: list[str] = field(default_factory=list)
    failure_intervals: list[tuple[float, float]] = field(default_factory=list)


class RiceTeacher:
    """Judges a 2D trajectory the way the thesis's teacher did, and says when it failed."""

    def __init__(self, margin_s: float = 0.25) -> None:
        self.margin_s = margin_s  # [s] added around a failure when reporting its interval

    def _interval(self, times: np.ndarray, i0: int, i1: int) -> tuple[float, float]:
        return (float(max(times[0], times[i0] - self.margin_s)),
                float(min(times[-1], times[i1] + self.margin_s)))

    def judge(self, traj: Trajectory) -> Verdict:
        """Success iff no collision, and the rice then the green area are both reached."""
        t, xy = traj.times, np.asarray(traj.positions)
        verdict = Verdict(success=True)
        hits = segment_hits(xy)
        below = (xy[:, 1] < TABLE_TOP) | (xy[:, 0] < 0) | (xy[:, 0] > WIDTH) | (xy[:, 1] > HEIGHT)
        bad = np.flatnonzero(hits | below[:-1] | below[1:])
        if bad.size:
            verdict.reasons.append(
                f"hit {'the table' if below.any() else 'a bowl'} at t = {t[bad[0]]:.2f} s"
            )
            verdict.failure_intervals.append(self._interval(t, int(bad[0]), int(bad[-1]) + 1))
        in_rice = np.flatnonzero(inside(xy, RICE_REGION))
        if in_rice.size == 0:
            near = int(np.argmin(np.linalg.norm(xy - RICE_REGION.mean(axis=0), axis=1)))
            verdict.reasons.append("never reached the rice")
            verdict.failure_intervals.append(self._interval(t, near, near))
            after = 0
        else:
            after = int(in_rice[0])
        in_green = np.flatnonzero(inside(xy[after:], DEPOSIT_REGION))
        if in_green.size == 0:
            near = after + int(np.argmin(
                np.linalg.norm(xy[after:] - DEPOSIT_REGION.mean(axis=0), axis=1)))
            verdict.reasons.append("never reached the green deposit area after the rice")
            verdict.failure_intervals.append(self._interval(t, near, near))
        verdict.success = not verdict.reasons
        return verdict
