"""Plating over many seeded layouts, with and without the rotation search (thesis §5.3).

Each layout is one plating run on a fresh simulated UR5 (PyBullet) with the slices
spread by its seed. The figures are those of ``forkful plate --json``: the success rate
per slice (placed / slices), the placement error [mm] (where a served slice's centre
landed, from the place it was served to), the robot's time per slice placed [s] (simulated
clock; null when none was), every pickup attempt by outcome (placed, missed, dropped,
skipped) with the reasons of those not placed, and the skipped slices by reason code.
Layouts run in worker processes.
"""

from __future__ import annotations

import multiprocessing
import sys
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from forkful.plating.plating_config import OUTCOMES, PlatingConfig
from forkful.plating.plating_loop import PlatingLoop
from forkful.processes import die_with_parent
from forkful.robots.robot import make_robot
from forkful.robots.simulation.sim_robot import SimRobotConfig
from forkful.skills.skill_motion import SkillMotion

CONTROL_HZ = 50.0  # [Hz] the simulated arm's control rate in the evaluation
PHYSICS_HZ = 100.0  # [Hz] its physics steps


def run_layout(config: PlatingConfig, pickup: SkillMotion | None = None) -> dict[str, Any]:
    """One plating run on a simulated UR5; its outcome as plain numbers."""
    sim = make_robot(SimRobotConfig(model="ur5", control_period=1 / CONTROL_HZ,
                                    time_step=1 / PHYSICS_HZ, with_scene=False))
    sim.connect()
    try:
        loop = PlatingLoop(sim, config, pickup=pickup)
        status = loop.run()
    finally:
        sim.disconnect()
    return {"seed": config.seed, "state": status.state, "placed": status.placed,
            "slices": config.slices, "seconds": loop.clock,
            "errors_mm": [s["error_mm"] for s in status.served if s["error_mm"] is not None],
            "skipped": [max(s["reasons"], key=s["reasons"].get) for s in status.skipped],
            "outcomes": status.counts(),
            "ended": status.log[-1].note if status.log else "",
            "reasons": [f"{a['outcome']}: {a['reason']}" for a in status.attempts
                        if a["outcome"] != "placed"]}


def _worker_init(parent: int) -> None:
    die_with_parent(parent)


def _job(args: tuple[PlatingConfig, SkillMotion | None]) -> dict[str, Any]:
    return run_layout(*args)


def evaluate(config: PlatingConfig, layouts: int, pickup: SkillMotion | None = None,
             workers: int = 1, progress: Callable[[int], None] | None = None
             ) -> dict[str, Any]:
    """``layouts`` runs with seeds ``config.seed``, ``config.seed + 1``, ...; summary."""
    jobs = [(replace(config, seed=config.seed + k), pickup) for k in range(layouts)]
    runs: list[dict[str, Any]] = []
    if workers <= 1:
        for job in jobs:
            runs.append(_job(job))
            if progress:
                progress(1)
    else:
        import os

        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=_worker_init, initargs=(os.getpid(),)) as pool:
            for run in pool.map(_job, jobs):
                runs.append(run)
                if progress:
                    progress(1)
    return summarize(runs, config.rotation)


def summarize(runs: list[dict[str, Any]], rotation: bool) -> dict[str, Any]:
    slices = sum(r["slices"] for r in runs)
    placed = sum(r["placed"] for r in runs)
    errors = np.array([e for r in runs for e in r["errors_mm"]], dtype=float)
    skipped = Counter(reason for r in runs for reason in r["skipped"])
    outcomes = {k: sum(r["outcomes"][k] for r in runs) for k in OUTCOMES}
    reasons = Counter(reason for r in runs for reason in r["reasons"])
    return {"layouts": len(runs), "slices": slices, "placed": placed,
            "success_rate": placed / slices if slices else 0.0,
            "placement_error_mm": {"median": float(np.median(errors)) if errors.size else None,
                                   "max": float(errors.max()) if errors.size else None},
            # the robot's time per slice placed: none placed, no figure
            "seconds_per_slice": sum(r["seconds"] for r in runs) / placed if placed else None,
            "attempts": outcomes, "not_placed": dict(reasons.most_common()),
            "rotation": rotation, "skipped": dict(sorted(skipped.items())),
            "runs": [{k: r[k] for k in ("seed", "state", "placed", "slices", "errors_mm",
                                        "ended")} for r in runs]}


def plot(result: dict[str, Any], path: str | Path) -> Path:
    """Slices placed per layout, and the placement errors' histogram, of one evaluation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    runs = result["runs"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), dpi=110, constrained_layout=True)
    seeds = [str(r["seed"]) for r in runs]
    axes[0].bar(seeds, [r["placed"] for r in runs], color="#1b7837", label="placed")
    axes[0].bar(seeds, [r["slices"] - r["placed"] for r in runs],
                bottom=[r["placed"] for r in runs], color="#d9d9d9", hatch="//",
                label="not placed")
    axes[0].set_xlabel("layout (seed)")
    axes[0].set_ylabel("slices")
    axes[0].legend(loc="lower right")
    errors = [e for r in runs for e in r["errors_mm"]]
    axes[1].hist(errors, bins=12, color="#4575b4")
    axes[1].set_xlabel("placement error [mm]")
    axes[1].set_ylabel("slices")
    how = "with rotation search" if result["rotation"] else "as recorded (no rotation)"
    fig.suptitle(f"Caprese plating {how}: {result['placed']} of {result['slices']} slices "
                 f"placed ({100 * result['success_rate']:.0f} %)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def progress_bar(total: int, label: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="layout", file=sys.stderr, leave=False)
