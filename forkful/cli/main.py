"""The ``forkful`` command line: one module of this package per command group, each adding
its commands to the parser. Every command takes ``--data-dir`` and ``--database-url`` and
needs no running server.

    forkful serve [--host 127.0.0.1] [--port 8000]
    forkful worker --database-url postgresql://...   (the queue's safety checks and jobs)
    forkful studio --database-url postgresql://... [--viser-host H] [--viser-port 8080]
    forkful token create [--role admin|labeler] [--session ID] [--expires 8h]
    forkful psps-demo [--iterations 6] [--delta0 5] [--json] [--plot PATH]
    forkful workspace --robot ur5 [--trajectory FILE] [--rotations 16] [--resolution 0.02]
    forkful transfer --robot ur5 --food X Y [--trajectory FILE] [--out FILE]
    forkful detect IMAGE --sample tomato=PATH --background PATH [--roi x,y;...] [--overlay OUT]
    forkful spoon IMAGE... --empty PATH... [--threshold T]
    forkful proxy-classes FILE.json
    forkful mouth CLOUD --guess X Y Z YAW --viewpoint X Y Z
    forkful ablation [--food rice|nuts|both] [--bites 20] [--trials 3] [--json] [--plot OUT]
    forkful skill list|show|create|teach|promote|rollback|transfer|feed ...
    forkful plate [--slices 6] [--layouts K] [--no-rotation] [--json] ...  (plate.py)
    forkful import FILE [--list] --robot R [--topic T] [--start S --end E]  (importer.py)
    forkful export SESSION|--skill ID --format lerobot|mcap|json|csv --out PATH  (export.py)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from forkful import __version__
from forkful.cli import (
    ablation,
    demo,
    export,
    importer,
    perception,
    plate,
    serve,
    skill,
    token,
    transfer,
)
from forkful.cli.common import common_parser
from forkful.errors import ForkfulError

# The command groups, in the order ``forkful --help`` lists them.
GROUPS = (serve, token, demo, transfer, perception, ablation, skill, plate, importer, export)


def build_parser() -> argparse.ArgumentParser:
    common = common_parser()
    parser = argparse.ArgumentParser(
        prog="forkful",
        description="Forkful: teach feeding robots by demonstration and improve them (PSPS).",
    )
    parser.add_argument("--version", action="version", version=f"forkful {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for group in GROUPS:  # ``common``: the store's options, for the commands that use it
        group.add_commands(sub, common)
    for action in sub._choices_actions:  # a command's --help opens with its one-line help
        command = sub.choices[action.dest]
        command.description = command.description or action.help
    return parser


def _nearest_command(parser: argparse.ArgumentParser, argv: Sequence[str]) -> str | None:
    """For an unknown command, a one-line error naming the nearest one; else None."""
    import difflib

    commands = next(a for a in parser._actions
                    if isinstance(a, argparse._SubParsersAction)).choices
    if not argv or argv[0].startswith("-") or argv[0] in commands:
        return None
    near = difflib.get_close_matches(argv[0], list(commands), n=1, cutoff=0.5)
    return (f"unknown command {argv[0]!r}" + (f"; did you mean {near[0]!r}?" if near else "")
            + f" (the commands: {', '.join(commands)})")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    unknown = _nearest_command(parser, sys.argv[1:] if argv is None else argv)
    if unknown:
        print(f"forkful: error: {unknown}", file=sys.stderr)
        return 2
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
