"""Several demonstrations of one task, combined into one reference (beyond the thesis, §6.2).

People never show a motion the same way twice: they are faster here, slower there, and
wander where it does not matter. Given several demonstrations of one task:

1. **Align** them in time by dynamic time warping (DTW: the monotone sample matching of
   least summed distance, Sakoe and Chiba 1978), each against a reference that starts
   as the medoid (the demonstration nearest all others) and is re-estimated as the
   mean of the aligned demonstrations, three times (DTW barycentre averaging,
   Petitjean et al. 2011). The reference keeps the medoid's times.
2. **Combine** them: the reference is the mean of the aligned samples, and each sample
   has a **spread** σᵢ, the RMS distance of the demonstrations from it there.
3. **Weight** PSPS's distance by the spread, wᵢ ∝ 1 / (σᵢ² + σ₀²) with the floor σ₀ the
   median spread over 2, normalised to mean 1: a proposal stays close where the people agreed
   (the bowl's rim, the mouth) and is free where they differed. These weights go into
   the same exact smoothing step (:mod:`forkful.teaching.smoothing`), beside the
   raised endpoints and any failure intervals: PSPS is unchanged in form.
4. **Flag** a demonstration that does not fit the others (a wrong or partial
   recording): its mean aligned distance to the reference is past the median by more
   than ``OUTLIER_MADS`` median absolute deviations and more than twice the median. It
   is left out of the mean and the spread, and reported. With two demonstrations there
   is no majority, so nothing is flagged.

Units are those of the demonstrations (rad, m or px); times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from forkful.errors import TrajectoryError
from forkful.teaching.trajectory import Source, Trajectory

BARYCENTRE_ROUNDS = 3
OUTLIER_MADS = 4.0
SPREAD_FLOOR = 0.5  # σ₀ as a share of the median spread
MAX_DEMOS = 20
MAX_CELLS = 4_000_000  # n × m of one DTW matrix (32 MB of float64): 2000 × 2000 samples
MAX_WORK = 300_000_000  # DTW cells of one combination in all (a few seconds)


@njit(cache=True)
def _dtw(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """The DTW path ((p, 2) index pairs) between a (n, k) and b (m, k), and its cost."""
    n, m = a.shape[0], b.shape[0]
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            d = 0.0
            for c in range(a.shape[1]):
                x = a[i - 1, c] - b[j - 1, c]
                d += x * x
            best = D[i - 1, j - 1]
            if D[i - 1, j] < best:
                best = D[i - 1, j]
            if D[i, j - 1] < best:
                best = D[i, j - 1]
            D[i, j] = np.sqrt(d) + best
    path = np.empty((n + m, 2), dtype=np.int64)
    i, j, p = n, m, 0
    while i > 0 and j > 0:
        path[p, 0], path[p, 1] = i - 1, j - 1
        p += 1
        diag, up, left = D[i - 1, j - 1], D[i - 1, j], D[i, j - 1]
        if diag <= up and diag <= left:
            i, j = i - 1, j - 1
        elif up <= left:
            i -= 1
        else:
            j -= 1
    return path[:p][::-1].copy(), D[n, m]


def dtw(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """DTW of ``a`` (n, k) against ``b`` (m, k): the matched index pairs and the cost
    (summed Euclidean distance along the path)."""
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    if a.shape[0] * b.shape[0] > MAX_CELLS:
        raise TrajectoryError(f"aligning {a.shape[0]} with {b.shape[0]} samples is past "
                              f"{MAX_CELLS} cells; resample the demonstrations first")
    return _dtw(a, b)


def align_to(reference: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, float]:
    """``values`` (m, k) warped onto the reference's samples (n, k): each reference sample
    takes the mean of the values matched to it; and the mean matched distance."""
    path, _ = dtw(reference, values)
    out = np.zeros_like(reference, dtype=float)
    counts = np.zeros(reference.shape[0])
    np.add.at(out, path[:, 0], values[path[:, 1]])
    np.add.at(counts, path[:, 0], 1.0)
    out /= counts[:, None]
    distance = float(np.mean(np.linalg.norm(reference[path[:, 0]] - values[path[:, 1]],
                                            axis=1)))
    return out, distance


@dataclass
class Combined:
    """The reference (the medoid's times), its per-sample spread (n,) and weights (n,),
    which inputs went in (``members``), and which were flagged, with why."""

    reference: Trajectory
    spread: np.ndarray
    weights: np.ndarray
    members: list[int]
    flagged: list[tuple[int, str]] = field(default_factory=list)
    distances: list[float] = field(default_factory=list)  # each input's, to the reference


def _check(demos: list[Trajectory]) -> None:
    if not 2 <= len(demos) <= MAX_DEMOS:
        raise TrajectoryError(f"combine 2 to {MAX_DEMOS} demonstrations, got {len(demos)}")
    sizes = np.array([d.n for d in demos], dtype=float)
    pairs = (sizes.sum() ** 2 - (sizes ** 2).sum()) / 2  # the medoid's pairwise alignments
    rounds = 2 * (BARYCENTRE_ROUNDS + 2) * sizes.max() * sizes.sum()  # and the averaging
    if sizes.max() ** 2 > MAX_CELLS or pairs + rounds > MAX_WORK:
        raise TrajectoryError(f"{len(demos)} demonstrations of up to {int(sizes.max())} "
                              f"samples are too long to align here (at most "
                              f"{int(np.sqrt(MAX_CELLS))} samples each, fewer with more "
                              "demonstrations); resample them first")
    first = demos[0]
    for k, d in enumerate(demos[1:], start=1):
        if (d.robot, d.space, d.dof) != (first.robot, first.space, first.dof):
            raise TrajectoryError(
                f"demonstration {k} is {d.robot or 'robot-free'} {d.space} with {d.dof} "
                f"values, the first is {first.robot or 'robot-free'} {first.space} with "
                f"{first.dof}: combine demonstrations of one task on one robot")


def _barycentre(reference: np.ndarray, values: list[np.ndarray]
                ) -> tuple[np.ndarray, list[np.ndarray], list[float]]:
    for _ in range(BARYCENTRE_ROUNDS):
        aligned = [align_to(reference, v) for v in values]
        reference = np.mean([a for a, _ in aligned], axis=0)
    aligned = [align_to(reference, v) for v in values]
    return reference, [a for a, _ in aligned], [d for _, d in aligned]


def combine(demos: list[Trajectory], name: str = "") -> Combined:
    """One reference of ``demos`` with its spread and distance weights (see the module)."""
    _check(demos)
    values = [np.asarray(d.positions, dtype=float) for d in demos]
    cost = np.zeros((len(demos), len(demos)))
    for i in range(len(demos)):
        for j in range(i + 1, len(demos)):
            path, _ = dtw(values[i], values[j])
            cost[i, j] = cost[j, i] = float(np.mean(np.linalg.norm(
                values[i][path[:, 0]] - values[j][path[:, 1]], axis=1)))
    medoid = int(np.argmin(cost.sum(axis=1)))
    members = list(range(len(demos)))
    flagged: list[tuple[int, str]] = []
    reference, aligned, distances = _barycentre(values[medoid], values)
    if len(demos) >= 3:
        d = np.array(distances)
        median = float(np.median(d))
        mad = float(np.median(np.abs(d - median))) or 1e-12
        for i in np.argsort(-d):
            if d[i] > median + OUTLIER_MADS * 1.4826 * mad and d[i] > 2 * median:
                flagged.append((int(i), f"{d[i]:.3g} from the others' mean path, against a "
                                        f"median {median:.3g}: not the same motion"))
        if flagged:
            members = [i for i in members if i not in {f for f, _ in flagged}]
            pivot = min(members, key=lambda i: cost[i, members].sum())  # their medoid
            reference, kept, _ = _barycentre(values[pivot], [values[i] for i in members])
            distances = [align_to(reference, v)[1] for v in values]
            aligned = kept
            medoid = pivot
    spread = np.sqrt(np.mean([np.sum((a - reference) ** 2, axis=1) for a in aligned], axis=0))
    floor = max(SPREAD_FLOOR * float(np.median(spread)), 1e-9)
    weights = 1.0 / (spread ** 2 + floor ** 2)
    weights /= weights.mean()
    base = demos[medoid]
    ref = Trajectory(times=base.times, positions=reference, names=base.names,
                     robot=base.robot, source=Source.COMBINED, space=base.space,
                     name=name or f"combined from {len(members)} demonstrations",
                     meta={"weights": weights.tolist()})
    return Combined(ref, spread, weights, members, flagged, distances)
