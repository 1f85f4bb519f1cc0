"""``forkful psps-demo``: PSPS on the 2D rice-serving world (thesis Fig. 4.3).

    forkful psps-demo [--iterations 6] [--delta0 5] [--json] [--plot PATH] [--failure-feedback]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from forkful.errors import ForkfulError


def _psps_demo(args: argparse.Namespace) -> int:
    from forkful.teaching.plots import plot_rice_run
    from forkful.teaching.psps import PSPS
    from forkful.teaching.worlds.rice_world import RiceTeacher, demonstration

    if args.iterations < 1:
        raise ForkfulError(f"--iterations must be at least 1, got {args.iterations}")
    demo = demonstration()
    teacher = RiceTeacher()
    run = PSPS(demo, args.delta0)

    def ask(trajectory):  # the automatic teacher standing in for a person
        verdict = teacher.judge(trajectory)
        intervals = verdict.failure_intervals if args.failure_feedback else []
        return verdict.success, intervals, "; ".join(verdict.reasons)

    if not args.json:
        print(f"PSPS on the 2D rice-serving task: {demo.n}-point demonstration, "
              f"δ0 = {args.delta0:g} px, {args.iterations} iterations")
        print(f"{'iter':>4}  {'δ [px]':>10}  {'result':<8} {'roughness [px²/s³]':>20} "
              f"{'distance [px]':>14}  note")

    def show(p):
        if not args.json:
            print(f"{p.n + 1:>4}  {p.delta:>10.6g}  {'success' if p.label else 'failure':<8} "
                  f"{p.cost:>20.6g} {p.distance:>14.6g}  {p.reason}")

    best = run.run(ask, args.iterations, on_iteration=show)
    plot = plot_rice_run(demo, run.proposals, best, args.plot)
    lo, hi = run.search.bounds
    best_cost = best.cost if best else run.demo_cost
    if args.json:
        print(json.dumps({
            "iterations": [{"delta": p.delta, "success": p.label, "roughness": p.cost,
                            "distance": p.distance} for p in run.proposals],
            "demo_roughness": run.demo_cost,
            "best_roughness": best_cost,
            "bounds": [lo, hi],
            "plot": str(plot),
        }))
    else:
        print(f"demonstration roughness {run.demo_cost:.6g}, best {best_cost:.6g} "
              f"({run.demo_cost / best_cost:.0f}x smoother); δ bounds [{lo:g}, "
              f"{'unknown' if hi is None else f'{hi:g}'}]")
        print(f"plot written to {plot}")
    return 0


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    demo = sub.add_parser("psps-demo",
                          help="run PSPS on the 2D rice-serving world (Fig. 4.3)")
    demo.add_argument("--iterations", type=int, default=6, help="teacher questions (default 6)")
    demo.add_argument("--delta0", type=float, default=5.0, help="first δ in px (default 5)")
    demo.add_argument("--json", action="store_true", help="print JSON instead of a table")
    demo.add_argument("--plot", default="psps-demo.png", help="PNG to write (psps-demo.png)")
    demo.add_argument("--failure-feedback", action="store_true",
                      help="let the teacher mark when a proposal failed (Algorithm 1, l. 22-23)")
    demo.set_defaults(func=_psps_demo)
