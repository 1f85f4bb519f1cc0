"""``forkful import``: a demonstration from a ROS bag or MCAP file, or a person's
instrumented-fork CSV, into the store.

    forkful import FILE [--list] --robot R [--topic /joint_states] [--start S] [--end E]
                   [--decimate K] [--joint-map A=B,...] [--pose [--frame F [--parent P]]]
                   [--kinesthetic] [--name NAME] [--out FILE] [--json]
    forkful import FORK.csv --robot R [--start S] [--end E] [--food X Y] [--name NAME]

A CSV whose header is the instrumented fork's (Bhattacharjee et al. 2018, ``Time(s)``,
``P_x(m)``…, ``O_x(rad)``…) is a person's motion: it is placed on ``--robot`` at its dish
(or ``--food``), slowed as the arm's limits need, and stored as that arm's joints
(:func:`forkful.transfer.pose_demonstration.place_human_demonstration`). Bag options do
not apply to it and are refused.

``--list`` prints the bag's topics and types. Without ``--out`` the demonstration goes
into the store (``--data-dir``/``--database-url``) and its id is printed; with it, the
trajectory is written to that file (``.json``, ``.csv`` or ``.txt``). Tool poses
(``--pose``: ``PoseStamped`` on ``--topic``, or with ``--frame`` the ``/tf`` transform to
that frame) are written as poses, or stored as ``--robot``'s joints where it recorded them.
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def _import(args: argparse.Namespace) -> int:
    from forkful.errors import ForkfulError
    from forkful.teaching.formats import bag_import
    from forkful.teaching.formats.trajectory_io import save_trajectory
    from forkful.teaching.trajectory import Source

    if args.list:
        topics = [t.to_dict() for t in bag_import.bag_topics(args.file)]
        if args.json:
            print(json.dumps(topics))
        else:
            for t in topics:
                print(f"{t['topic']:<32} {t['type']:<36} {t['messages']:>8}")
        return 0
    source = Source.KINESTHETIC if args.kinesthetic else Source.UPLOAD
    if _is_human_fork(args.file):
        traj: Any = _placed_human_fork(args)
    elif args.food is not None:
        raise ForkfulError("--food places a person's fork recording; a bag's motion is "
                           "stored where it was recorded")
    elif args.pose:
        topic = args.topic or ("/tf" if args.frame else "/tool_pose")
        traj = bag_import.import_poses(args.file, topic, args.start, args.end,
                                            args.decimate, frame=args.frame,
                                            parent=args.parent, robot=args.robot,
                                            name=args.name or "")
    else:
        if not args.robot:
            raise ForkfulError("--robot names whose joints the bag holds")
        traj = bag_import.import_joint_states(
            args.file, args.robot, args.topic or "/joint_states", args.start, args.end,
            args.decimate, bag_import.parse_joint_map(args.joint_map), source,
            args.name or "")
    if args.out:
        path = save_trajectory(traj, args.out)
        out = {"out": str(path), "samples": traj.n}
    else:
        from forkful.cli.common import settings_from
        from forkful.server.bootstrap import open_database
        from forkful.server.services.teaching_service import TeachingService

        if args.pose and not _is_human_fork(args.file):
            from forkful.transfer.pose_demonstration import poses_to_joints

            if not args.robot:
                raise ForkfulError("--robot names the arm whose tool these poses are, to store "
                                   "them as its joints (or write them with --out)")
            traj = poses_to_joints(traj, args.robot, source).replace(name=traj.name)
        service = TeachingService(open_database(settings_from(args)))
        summary = service.add_demonstration(traj)
        out = {"demonstration": summary.id, "samples": summary.n, "robot": summary.robot,
               "duration": summary.duration}
    if args.json:
        print(json.dumps(out))
    else:
        print(", ".join(f"{k} {v}" for k, v in out.items()))
    return 0


def _is_human_fork(path: str) -> bool:
    """Whether ``path`` is a CSV whose header is the instrumented fork's."""
    import csv
    from pathlib import Path

    from forkful.teaching.formats.human_fork import is_human_fork

    file = Path(path)
    if file.suffix.lower() != ".csv" or not file.is_file():
        return False
    with file.open(newline="") as fh:
        header = next(csv.reader(fh), [])
    return is_human_fork(header)


def _placed_human_fork(args: argparse.Namespace) -> Any:
    """A person's fork recording placed on ``--robot`` (its joints), as the upload does."""
    from forkful.errors import ForkfulError
    from forkful.skills.skill_transfer import TransferPlace
    from forkful.teaching.formats.human_fork import window
    from forkful.teaching.formats.trajectory_io import load_trajectory
    from forkful.teaching.pose_trajectory import PoseTrajectory
    from forkful.teaching.task_frame import SCOOP_BOTTOM
    from forkful.transfer.pose_demonstration import place_human_demonstration

    given = [flag for flag, on in (("--topic", args.topic), ("--decimate", args.decimate != 1),
                                   ("--joint-map", args.joint_map), ("--pose", args.pose),
                                   ("--frame", args.frame), ("--parent", args.parent),
                                   ("--kinesthetic", args.kinesthetic)) if on]
    if given:
        raise ForkfulError(f"not for a person's fork recording: {', '.join(given)} "
                           "(it is a CSV of fork poses, not a bag, and not the arm's own)")
    if not args.robot:
        raise ForkfulError("--robot names the arm this person's motion is placed on")
    named = {"name": args.name} if args.name else {}  # else the file's stem
    read = load_trajectory(args.file, "human_fork", **named)
    if not isinstance(read, PoseTrajectory):  # pragma: no cover - the format makes poses
        raise ForkfulError(f"{args.file} holds no fork poses")
    poses = window(read, args.start, args.end)
    place = TransferPlace.at(args.robot, None if args.food is None else tuple(args.food))
    placed = place_human_demonstration(poses, args.robot, (float(place.xy[0]),
                                                           float(place.xy[1])),
                                       place.config(SCOOP_BOTTOM))
    if not args.json:
        print(placed.describe())
    return placed.trajectory


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("import", parents=[common],
                       help="a demonstration from a ROS 1/2 bag, an MCAP file or a "
                       "person's instrumented-fork CSV")
    p.add_argument("file", help="a .bag, a ROS 2 bag folder, an .mcap file, or an "
                   "instrumented-fork .csv")
    p.add_argument("--list", action="store_true", help="list the topics and types, and stop")
    p.add_argument("--robot", default=None, help="the robot whose joints (or tool) it holds")
    p.add_argument("--topic", default=None,
                   help="default /joint_states (with --pose /tool_pose, with --frame /tf)")
    p.add_argument("--start", type=float, default=None, help="[s] from the first message")
    p.add_argument("--end", type=float, default=None, help="[s] from the first message")
    p.add_argument("--decimate", type=int, default=1, help="keep every k-th sample (1)")
    p.add_argument("--joint-map", default=None, metavar="A=B,...",
                   help="rename the bag's joints to the robot's")
    p.add_argument("--pose", action="store_true", help="tool poses, not joint states")
    p.add_argument("--frame", default=None, help="with --pose: the tf child frame")
    p.add_argument("--parent", default=None, help="with --frame: its tf parent frame")
    p.add_argument("--kinesthetic", action="store_true",
                   help="the arm itself made it (moved by hand)")
    p.add_argument("--food", type=float, nargs=2, default=None, metavar=("X", "Y"),
                   help="a person's fork CSV: where the food is [m] in the robot's base "
                   "frame; default: its dish")
    p.add_argument("--name", default=None, help="a name for the demonstration")
    p.add_argument("--out", default=None, help="write a trajectory file instead of storing")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_import)
