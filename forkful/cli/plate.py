"""``forkful plate``: the caprese plating task in simulation, over seeded layouts.

    forkful plate [--slices 6] [--pattern ring|row] [--seed N] [--layouts K]
                  [--no-rotation] [--pickup FILE [--arm N]] [--workers 2]
                  [--json] [--plot OUT.png] [--quiet]

Each layout spreads ``--slices`` slices at random on the board and plates them all on a
simulated UR5 (PyBullet) with its fork and wrist camera. The pickup is the generated
sample, or a recorded fork-tip file (``acquire_tomato.txt --arm 1``).
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def _plate(args: argparse.Namespace) -> int:
    from forkful.errors import ForkfulError
    from forkful.plating.evaluation import evaluate, plot, progress_bar
    from forkful.plating.layout import Pattern, PlatingLayout
    from forkful.plating.pickup import pickup_from_poses
    from forkful.plating.plating_config import PlatingConfig

    if not 1 <= args.slices <= 8:
        raise ForkfulError("--slices must be 1 to 8 (what fits on the board)")
    if not 1 <= args.layouts <= 500:
        raise ForkfulError("--layouts must be 1 to 500")
    pickup = None
    if args.pickup:
        from forkful.teaching.formats.trajectory_io import load_trajectory
        from forkful.teaching.pose_trajectory import PoseTrajectory

        poses = load_trajectory(args.pickup, kind="pose", arm=args.arm)
        assert isinstance(poses, PoseTrajectory)
        pickup = pickup_from_poses(poses)
    config = PlatingConfig(slices=args.slices, pattern=Pattern(kind=args.pattern),
                           seed=args.seed, rotation=not args.no_rotation)
    config.pattern.places(PlatingLayout(), args.slices)  # a clear error before any run
    from forkful.plating.pickup import PickupPlanner, sample_pickup

    PickupPlanner(pickup or sample_pickup(), PlatingLayout(), config.rotation,
                  config.rotations).preflight()  # one that plans nowhere: said now
    bar = None if args.quiet else progress_bar(args.layouts, "plating layouts")
    try:
        result = evaluate(config, args.layouts, pickup, workers=args.workers,
                          progress=bar.update if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
    if args.plot:
        plot(result, args.plot)
    if args.json:
        print(json.dumps(result))
    else:
        err = result["placement_error_mm"]

        def fmt(v: float | None) -> str:
            return "-" if v is None else f"{v:.1f}"

        print(f"{'layouts':<22}{result['layouts']}")
        print(f"{'rotation search':<22}{'yes' if result['rotation'] else 'no (as recorded)'}")
        print(f"{'slices placed':<22}{result['placed']} of {result['slices']} "
              f"({100 * result['success_rate']:.0f} %)")
        print(f"{'placement error [mm]':<22}median {fmt(err['median'])}, max {fmt(err['max'])}")
        per = result["seconds_per_slice"]
        print(f"{'time per slice [s]':<22}"
              + ("- (none placed)" if per is None else f"{per:.1f} (robot time)"))
        print(f"{'pickups':<22}" + ", ".join(f"{n} {k}" for k, n in result["attempts"].items()))
        skipped = ", ".join(f"{n} {r}" for r, n in result["skipped"].items()) or "none"
        print(f"{'skipped':<22}{skipped}")
        for reason, n in result["not_placed"].items():
            print(f"{'':<22}{n} × {reason}")
        for run in result["runs"]:
            if run["state"] != "done":
                print(f"{'layout ' + str(run['seed']):<22}{run['state']}: {run['ended']}")
    return 0


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("plate",
                       help="plate a caprese salad in simulation (chapter 5), over layouts")
    p.add_argument("--slices", type=int, default=6, help="slices per layout (6)")
    p.add_argument("--pattern", choices=["ring", "row"], default="ring",
                   help="how they are laid on the plate (ring)")
    p.add_argument("--seed", type=int, default=0, help="first layout's seed (0)")
    p.add_argument("--layouts", type=int, default=1, help="layouts to plate (1)")
    p.add_argument("--no-rotation", action="store_true",
                   help="only the recorded heading, no rotation search")
    p.add_argument("--pickup", default=None,
                   help="a fork-tip pose file (t,x,y,z,qx,qy,qz,qw); default the generated one")
    p.add_argument("--arm", type=int, default=None, help="arm of a two-arm pose file")
    p.add_argument("--workers", type=int, default=2, help="processes (2)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", default=None, help="write a PNG of the results here")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_plate)
