"""``forkful workspace`` and ``forkful transfer``: a pickup on another arm (thesis chapter 5).

    forkful workspace --robot ur5 [--trajectory FILE] [--rotations 16] [--resolution 0.02]
    forkful transfer --robot ur5 --food X Y [--trajectory FILE] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from forkful.errors import ForkfulError


def _tool_path(args: argparse.Namespace):
    """The pickup to transfer: a file (poses, or joints of --source-robot), or a sample."""
    from forkful.teaching.formats.trajectory_io import load_trajectory
    from forkful.teaching.pose_trajectory import PoseTrajectory
    from forkful.teaching.worlds.synthetic import fork_pickup

    if not args.trajectory:
        return fork_pickup()
    if args.source_robot:
        from forkful.robots.models.registry import load_robot

        joints = load_trajectory(args.trajectory, robot=args.source_robot)
        robot = load_robot(args.source_robot)
        return PoseTrajectory.from_matrices(joints.times, [robot.fk(q) for q in joints.positions],
                                            frame=robot.tool_frame, robot=args.source_robot,
                                            name=joints.name)
    poses = load_trajectory(args.trajectory, kind="pose", arm=args.arm)
    if not isinstance(poses, PoseTrajectory):
        raise ForkfulError(f"{args.trajectory} holds joints; say which robot recorded it with "
                           "--source-robot")
    return poses


def _transfer_config(args: argparse.Namespace):
    from forkful.transfer.retarget import TransferConfig

    if args.rotations < 1:
        raise ForkfulError(f"--rotations must be at least 1, got {args.rotations}")
    return TransferConfig(rotations=args.rotations, duration_scale=args.slowdown)


def _workspace(args: argparse.Namespace) -> int:
    from forkful.transfer.retarget import Transfer
    from forkful.transfer.workspace import compute_maps, plot_maps, reachable_extent

    extent = args.extent
    if extent is None:  # the thesis's 1.6 m for the UR5, else the arm's reachable square
        extent = 1.6 if args.robot == "ur5" else reachable_extent(Transfer(args.robot))
    if not 0 < args.resolution <= extent:
        raise ForkfulError(f"--resolution must be in (0, {extent}] m")
    poses = _tool_path(args)
    maps = compute_maps(args.robot, poses, extent=extent, resolution=args.resolution,
                        config=_transfer_config(args), workers=args.workers,
                        progress=not args.quiet)
    stats = maps.stats()
    if args.plot:
        plot_maps(maps, args.plot, title=f"{args.robot}: {poses.name or 'pickup'}")
        stats["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(stats))
        return 0
    w, r = stats["without_rotation"], stats["with_rotation"]
    print(f"{args.robot}, {maps.xs.size} x {maps.ys.size} cells of {args.resolution:g} m, "
          f"{args.rotations} rotations, {stats['seconds']:.1f} s")
    print(f"{'':18} {'feasible m²':>12} {'mean cost rad':>14}")
    for label, row in (("as recorded", w), ("with rotation", r)):
        cost = float("nan") if row["mean_cost"] is None else row["mean_cost"]
        print(f"{label:18} {row['feasible_area_m2']:>12.3f} {cost:>14.3f}")
    print(f"rotation rescues {stats['rescued_fraction']:.0%} of the unreachable cells and saves "
          f"{stats['mean_saving'] or 0:.3f} rad where both work; symmetry CV "
          f"{r['symmetry_cv']:.3f}")
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


def _transfer(args: argparse.Namespace) -> int:
    import numpy as np

    from forkful.teaching.formats.trajectory_io import save_trajectory
    from forkful.transfer.retarget import Transfer

    transfer = Transfer(args.robot, _transfer_config(args))
    if args.as_recorded:
        result = transfer.identity(_tool_path(args))
        food = result.food.tolist()
    else:
        food = list(args.food)
        result = transfer.transfer(_tool_path(args), food, rotate=not args.no_rotation)
    summary = result.summary()
    if result.trajectory is not None and args.out:
        save_trajectory(result.trajectory, args.out)
        summary["out"] = str(args.out)
    if args.json:
        print(json.dumps(summary))
    else:
        if result.best is None:
            print(f"no feasible replay at {food}: " + ", ".join(
                f"{n} {reason}" for reason, n in summary["reasons"].items()))
        else:
            print(f"replay at {food}: rotation {np.degrees(result.best.angle):.1f} deg, "
                  f"joint path {result.best.cost:.3f} rad ({result.best.detail or 'feasible'})")
            if args.out:
                print(f"joint trajectory written to {args.out}")
    return 0 if result.best is not None else 1


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    pickup = argparse.ArgumentParser(add_help=False)
    pickup.add_argument("--robot", default="ur5",
                        help="target robot: ur5 (default), kinova_mico, niryo_one, "
                             "niryo_one_v2, pepper_left_arm")
    pickup.add_argument("--trajectory", default=None,
                        help="pickup file: tool poses (t,x,y,z,qx,qy,qz,qw) or, with "
                             "--source-robot, joints; default a generated fork pickup")
    pickup.add_argument("--source-robot", default=None, help="robot that recorded joint files")
    pickup.add_argument("--arm", type=int, default=None, help="arm of a two-arm pose file")
    pickup.add_argument("--rotations", type=int, default=16, help="angles in [0, 2pi) (16)")
    pickup.add_argument("--slowdown", type=float, default=1.0,
                        help="replay duration / recorded duration, for the speed check (1)")
    pickup.add_argument("--json", action="store_true", help="print JSON")
    ws = sub.add_parser("workspace", parents=[pickup],
                        help="map where on the table a pickup can be replayed (Figs. 5.5-5.6)")
    ws.add_argument("--resolution", type=float, default=0.02, help="cell size in m (0.02)")
    ws.add_argument("--extent", type=float, default=None,
                    help="side of the square in m (1.6 for the UR5, else the arm's reach)")
    ws.add_argument("--workers", type=int, default=2, help="processes (2)")
    ws.add_argument("--plot", default=None, help="write the side-by-side heatmap PNG here")
    ws.add_argument("--quiet", action="store_true", help="no progress bar")
    ws.set_defaults(func=_workspace)
    tr = sub.add_parser("transfer", parents=[pickup],
                        help="replay a pickup on another robot at one food location")
    where = tr.add_mutually_exclusive_group(required=True)
    where.add_argument("--food", nargs=2, type=float, metavar=("X", "Y"),
                       help="where the food is on the table [m], e.g. --food -0.35 0")
    where.add_argument("--as-recorded", action="store_true",
                       help="replay it where and as it was recorded (identity transfer: a "
                            "recording of this robot must be feasible)")
    tr.add_argument("--no-rotation", action="store_true", help="only the recorded heading")
    tr.add_argument("--out", default=None, help="write the joint trajectory (.json/.csv/.txt)")
    tr.set_defaults(func=_transfer)
