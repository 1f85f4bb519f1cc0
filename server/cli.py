"""The ``forkful`` command line.

    forkful psps-demo [--iterations 6] [--delta0 5] [--json] [--plot PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from robots.errors import ForkfulError


def _psps_demo(args: argparse.Namespace) -> int:
    from server.plots import plot_rice_run
    from server.teaching.psps import PSPS
    from server.teaching.rice_world import RiceTeacher, demonstration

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="forkful",
        description="Forkful: teach feeding robots by demonstration and improve them (PSPS).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser("psps-demo", help="run PSPS on the 2D rice-serving world (Fig. 4.3)")
    demo.add_argument("--iterations", type=int, default=6, help="teacher questions (default 6)")
    demo.add_argument("--delta0", type=float, default=5.0, help="first δ in px (default 5)")
    demo.add_argument("--json", action="store_true", help="print JSON instead of a table")
    demo.add_argument("--plot", default="psps-demo.png", help="PNG to write (psps-demo.png)")
    demo.add_argument("--failure-feedback", action="store_true",
                      help="let the teacher mark when a proposal failed (Algorithm 1, l. 22-23)")
    demo.set_defaults(func=_psps_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except ForkfulError as exc:
        print(f"forkful: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
