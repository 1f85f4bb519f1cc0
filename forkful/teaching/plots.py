"""Figures people would rather look at than read, rendered headless to PNG (matplotlib Agg).

- :func:`plot_rice_run`: thesis Fig. 4.3 -- the 2D world, the demonstration dotted
  black, successes green, failures red, the best success blue.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: no display on robots' laptops' servers or in CI
import matplotlib.pyplot as plt
from matplotlib.patches import Polygon, Rectangle

from forkful.teaching.psps import Proposal
from forkful.teaching.trajectory import Trajectory
from forkful.teaching.worlds import rice_world as world

SUCCESS, FAILURE, BEST, PENDING = "#2e9d3a", "#d62728", "#1f5fd6", "#e6b800"


def plot_rice_run(demo: Trajectory, proposals: Sequence[Proposal], best: Proposal | None,
                  path: str | Path, title: str = "PSPS on the 2D rice-serving task") -> Path:
    """Write the Fig. 4.3-style PNG of a rice-world run to ``path``; returns the path."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(10, 6.6), dpi=110)
    ax.add_patch(Rectangle((0, 0), world.WIDTH, world.TABLE_TOP, color="#c8a27a", zorder=0))
    ax.text(world.WIDTH / 2, world.TABLE_TOP / 2, "table", ha="center", va="center",
            color="#6b4f32")
    ax.add_patch(Polygon(world.RICE_REGION, closed=True, facecolor="#f4f1e6",
                         edgecolor="#1f77b4", lw=1.5, zorder=1, label="rice (pick up)"))
    ax.add_patch(Polygon(world.DEPOSIT_REGION, closed=True, facecolor="#9be39b",
                         edgecolor="#2e9d3a", lw=1.0, zorder=1, label="deposit area"))
    for bowl in (world.RICE_BOWL, world.DEPOSIT_BOWL):
        ax.plot(bowl[:, 0], bowl[:, 1], color="#555555", lw=4, solid_capstyle="round", zorder=2)
    for p in proposals:
        if p is best:
            continue
        color = PENDING if p.label is None else SUCCESS if p.label else FAILURE
        xy = p.trajectory.positions
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.3, alpha=0.85, zorder=3)
    demo_xy = demo.positions
    ax.plot(demo_xy[:, 0], demo_xy[:, 1], ":", color="black", lw=1.6, zorder=4,
            label="demonstration")
    if best is not None:
        xy = best.trajectory.positions
        ax.plot(xy[:, 0], xy[:, 1], color=BEST, lw=2.6, zorder=5,
                label=f"learned (δ = {best.delta:g})")
    ax.plot([], [], color=SUCCESS, label="success")
    ax.plot([], [], color=FAILURE, label="failure")
    ax.plot(*demo_xy[0], "o", color="black", zorder=6)
    ax.annotate("start", demo_xy[0], xytext=(8, 6), textcoords="offset points")
    ax.set_xlim(0, world.WIDTH)
    ax.set_ylim(0, world.HEIGHT)
    ax.set_aspect("equal")
    ax.set_xlabel("x [px]")
    ax.set_ylabel("y [px]")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
