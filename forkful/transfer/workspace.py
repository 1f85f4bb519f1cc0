"""Workspace maps (thesis Figs. 5.5 and 5.6): where on the table can the robot pick?

For every cell of a grid of food locations around the base, the cheapest feasible
transfer of a pickup trajectory is found twice: as recorded (rotation 0 only), and
turned by any of N angles about the food. Both maps come from one set of candidates
per cell. Rows are spread over worker processes, with a progress bar.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from forkful.errors import ForkfulError
from forkful.processes import die_with_parent
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.transfer.retarget import Transfer, TransferConfig


@dataclass
class WorkspaceMaps:
    """Minimal costs [rad] per cell (NaN: infeasible), with and without rotation.

    ``cost_*`` have shape (len(ys), len(xs)); ``reasons_without[j][i]`` lists why the
    unrotated candidates of a cell failed ("" when it is feasible).
    """

    xs: np.ndarray
    ys: np.ndarray
    cost_without: np.ndarray
    cost_with: np.ndarray
    angle_with: np.ndarray
    reasons_without: list[list[str]]
    resolution: float
    rotations: int
    seconds: float
    path_xy: np.ndarray  # the tool tip's path around its pick point, (n, 2) [m]

    def to_dict(self) -> dict[str, Any]:
        """JSON of the maps (NaN as null), for a job's result; the per-cell reasons are
        left out (counted in ``stats``)."""
        def grid(a: np.ndarray) -> list[list[float | None]]:
            return [[None if not np.isfinite(v) else round(float(v), 6) for v in row]
                    for row in a]

        return {"xs": self.xs.tolist(), "ys": self.ys.tolist(),
                "cost_without": grid(self.cost_without), "cost_with": grid(self.cost_with),
                "angle_with": grid(self.angle_with), "resolution": self.resolution,
                "rotations": self.rotations, "seconds": self.seconds,
                "path_xy": self.path_xy.round(6).tolist(), "stats": self.stats()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> WorkspaceMaps:
        """The maps :meth:`to_dict` wrote (reasons empty)."""
        def grid(rows: list[list[float | None]]) -> np.ndarray:
            return np.array([[np.nan if v is None else v for v in row] for row in rows],
                            dtype=float).reshape(len(d["ys"]), len(d["xs"]))

        return cls(np.array(d["xs"], float), np.array(d["ys"], float), grid(d["cost_without"]),
                   grid(d["cost_with"]), grid(d["angle_with"]),
                   [[""] * len(d["xs"]) for _ in d["ys"]], float(d["resolution"]),
                   int(d["rotations"]), float(d["seconds"]),
                   np.array(d["path_xy"], float).reshape(-1, 2))

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, column) of the cell nearest (x, y) [m]."""
        return int(np.argmin(np.abs(self.ys - y))), int(np.argmin(np.abs(self.xs - x)))

    def symmetry_cv(self, costs: np.ndarray, min_cells: int = 8) -> float:
        """Mean coefficient of variation of cost along circles about the base (annuli one
        cell wide), weighted by their feasible cells; 0 for a perfectly symmetric map."""
        X, Y = np.meshgrid(self.xs, self.ys)
        ring = np.floor(np.hypot(X, Y) / self.resolution).astype(int)
        total = weight = 0.0
        for k in np.unique(ring):
            values = costs[(ring == k) & np.isfinite(costs)]
            if values.size >= min_cells and values.mean() > 0:
                total += values.size * values.std() / values.mean()
                weight += values.size
        return total / weight if weight else float("nan")

    def stats(self) -> dict[str, Any]:
        """The figures ``forkful workspace --json`` prints."""
        area = self.resolution**2
        ok_without, ok_with = np.isfinite(self.cost_without), np.isfinite(self.cost_with)
        both = ok_without & ok_with
        rescued = ok_with & ~ok_without
        return {
            "without_rotation": {
                "feasible_area_m2": float(ok_without.sum() * area),
                "mean_cost": float(self.cost_without[ok_without].mean()) if ok_without.any()
                else None,
            },
            "with_rotation": {
                "feasible_area_m2": float(ok_with.sum() * area),
                "mean_cost": float(self.cost_with[ok_with].mean()) if ok_with.any() else None,
                "symmetry_cv": self.symmetry_cv(self.cost_with),
            },
            # Of the cells the recorded trajectory cannot reach, the share rotation rescues.
            "rescued_fraction": float(rescued.sum() / max(1, (~ok_without).sum())),
            # Mean [rad] saved by rotating, over cells feasible both ways.
            "mean_saving": float((self.cost_without[both] - self.cost_with[both]).mean())
            if both.any() else None,
            "seconds": self.seconds,
        }


# -- worker processes ------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _init(robot: str, config: TransferConfig, times: np.ndarray, T_tip: np.ndarray,
          T_flange_tip: np.ndarray | None = None, parent_pid: int | None = None,
          utensil: str = "fork") -> None:
    if parent_pid is not None:  # a worker process: end with whoever started it
        die_with_parent(parent_pid)
    _WORKER.update(transfer=Transfer(robot, config, T_flange_tip, utensil), times=times,
                   T_tip=T_tip)


def _row(args: tuple[int, float, np.ndarray]) -> tuple[int, np.ndarray, np.ndarray,
                                                        np.ndarray, list[str]]:
    j, y, xs = args
    transfer: Transfer = _WORKER["transfer"]
    without, with_, angle = (np.full(xs.size, np.nan) for _ in range(3))
    reasons = []
    warm: dict[int, np.ndarray] = {}  # IK starts carried from cell to cell (continuation)
    for i, x in enumerate(xs):
        xy = np.array([x, y])
        cands = transfer.candidates(_WORKER["times"], _WORKER["T_tip"], xy, warm=warm)
        # Candidates found colliding lose their "feasible" mark, so the second choice
        # never checks one twice.
        best0 = transfer.choose(cands, xy, rotations={0})
        best = transfer.choose(cands, xy)
        if best0 is not None:
            without[i] = best0.cost
        if best is not None:
            with_[i], angle[i] = best.cost, best.angle
        reasons.append("" if best0 is not None else ",".join(
            sorted({c.reason for c in cands if c.rotation == 0})))
    return j, without, with_, angle, reasons


def compute_maps(robot: str, poses: PoseTrajectory, extent: float = 1.6,
                 resolution: float = 0.02, config: TransferConfig | None = None,
                 workers: int = 2, progress: bool = True,
                 on_row: Callable[[int, int], None] | None = None,
                 T_flange_tip: np.ndarray | None = None,
                 utensil: str = "fork") -> WorkspaceMaps:
    """Both maps over a square of side ``extent`` [m] centred on the base, cells of
    ``resolution`` [m]. ``on_row(done, total)`` is called as rows finish.
    ``utensil`` / ``T_flange_tip``: the tool on the arm's tool frame, as
    :class:`Transfer` takes them (default: the arm's own fork)."""
    if resolution <= 0 or extent <= 0:
        raise ForkfulError("extent and resolution must be positive")
    config = config or TransferConfig()
    half = extent / 2
    xs = np.arange(-half + resolution / 2, half, resolution)
    ys = xs.copy()
    T_tip = poses.matrices()
    times = poses.times
    shape = (ys.size, xs.size)
    maps = [np.full(shape, np.nan) for _ in range(3)]
    reasons: list[list[str]] = [[] for _ in ys]
    jobs = [(j, float(y), xs) for j, y in enumerate(ys)]
    start = time.perf_counter()
    bar = _progress(len(jobs), "workspace rows") if progress else None
    pool = None
    try:
        if workers <= 1:
            _init(robot, config, times, T_tip, T_flange_tip, None, utensil)
            results = map(_row, jobs)
        else:  # a broken worker raises BrokenProcessPool here instead of hanging
            pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_init,
                                       initargs=(robot, config, times, T_tip, T_flange_tip,
                                                 os.getpid(), utensil))
            results = (f.result() for f in as_completed([pool.submit(_row, job)
                                                          for job in jobs]))
        for done, (j, without, with_, angle, why) in enumerate(results, start=1):
            maps[0][j], maps[1][j], maps[2][j] = without, with_, angle
            reasons[j] = why
            if bar is not None:
                bar.update(1)
            if on_row is not None:
                on_row(done, len(jobs))
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
        if bar is not None:
            bar.close()
    pick = T_tip[int(np.argmin(T_tip[:, 2, 3])), :2, 3]
    return WorkspaceMaps(xs, ys, maps[0], maps[1], maps[2], reasons, resolution,
                         config.rotations, time.perf_counter() - start,
                         T_tip[:, :2, 3] - pick)


def reachable_extent(transfer: Transfer, height: float = 0.3, samples: int = 20000,
                     step: float = 0.1) -> float:
    """The side [m] of the square around the base that holds every utensil-tip position
    within ``height`` [m] above the table, over random configurations (seeded),
    rounded up to ``step``: the arm's reachable square."""
    robot = transfer.robot
    rng = np.random.default_rng(0)
    T_flange_tip = np.linalg.inv(transfer.T_tip_flange)
    tips = np.array([(robot.fk(robot.random_configuration(rng)) @ T_flange_tip)[:3, 3]
                     for _ in range(samples)])
    low = tips[(tips[:, 2] >= 0.0) & (tips[:, 2] <= height)]
    radius = float(np.max(np.abs(low[:, :2]))) if len(low) else step
    return round(2 * step * float(np.ceil(radius / step - 1e-9)), 6)


def _progress(total: int, label: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="row", file=sys.stderr, leave=False)


def plot_maps(maps: WorkspaceMaps, path: str | Path, title: str = "") -> Path:
    """Side-by-side heatmaps (blank where infeasible) with the tool path inset to scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    finite = np.concatenate([maps.cost_without[np.isfinite(maps.cost_without)],
                             maps.cost_with[np.isfinite(maps.cost_with)]])
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    stats = maps.stats()
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2), dpi=110, constrained_layout=True)
    half = maps.resolution / 2
    extent = (maps.xs[0] - half, maps.xs[-1] + half, maps.ys[0] - half, maps.ys[-1] + half)
    panels = [
        (maps.cost_without, "as recorded (no rotation)",
         stats["without_rotation"]["feasible_area_m2"]),
        (maps.cost_with, f"best of {maps.rotations} rotations about the food",
         stats["with_rotation"]["feasible_area_m2"]),
    ]
    image = None
    for ax, (costs, name, area) in zip(axes, panels, strict=True):
        image = ax.imshow(np.ma.masked_invalid(costs), origin="lower", extent=extent,
                          cmap="viridis", vmin=vmin, vmax=vmax, interpolation="nearest")
        ax.plot(0, 0, marker="P", color="black", markersize=11, label="robot base")
        inset = maps.path_xy + np.array([extent[0] + 0.2, extent[2] + 0.2])
        ax.plot(inset[:, 0], inset[:, 1], color="crimson", lw=2, label="tool path (to scale)")
        ax.plot(*inset[0], "o", color="crimson", markersize=4)
        ax.set_title(f"{name}\nfeasible {area:.2f} m²")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
        ax.legend(loc="upper right", fontsize=8)
    assert image is not None
    fig.colorbar(image, ax=axes, shrink=0.85, label="joint-space path length Σ‖Δq‖ [rad]")
    if title:
        fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
