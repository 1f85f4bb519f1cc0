"""``forkful export``: a session or a skill as a dataset file, from the store.

    forkful export SESSION_ID --format lerobot|mcap|json|csv --out PATH
    forkful export --skill SKILL_ID --format lerobot --out PATH

The same files as ``GET /api/sessions/{id}/dataset`` and ``/api/skills/{id}/dataset``
(a LeRobot dataset is written as a folder here, zipped there).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def _export(args: argparse.Namespace) -> int:
    from forkful.cli.common import settings_from
    from forkful.errors import ForkfulError
    from forkful.server.bootstrap import open_database
    from forkful.server.services import dataset_files
    from forkful.server.services.skill_service import SkillService
    from forkful.server.services.teaching_service import TeachingService

    if (args.session is None) == (args.skill is None):
        raise ForkfulError("give a session id, or --skill ID (one of them)")
    service = TeachingService(open_database(settings_from(args)))
    if args.skill is not None:
        skill = SkillService(service).get(args.skill)
        sessions, task = skill.sessions, skill.name
    else:
        sessions = [args.session]
        task = dataset_files.session_task(service, args.session)
    path = dataset_files.write(service, sessions, args.format, Path(args.out), task)
    out = {"out": str(path), "format": args.format, "sessions": sessions}
    print(json.dumps(out) if args.json else f"wrote {path} ({args.format}, sessions "
          f"{', '.join(map(str, sessions))})")
    return 0


#: The formats ``dataset_files`` writes, named here so that building the parser loads no
#: storage (``tests/cli/test_export.py`` checks the two agree).
FORMATS = ("lerobot", "mcap", "json", "csv")


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("export", parents=[common],
                       help="a session or skill as a LeRobot dataset, MCAP, JSON or CSV")
    p.add_argument("session", type=int, nargs="?", default=None, help="session id")
    p.add_argument("--skill", type=int, default=None, help="a skill id instead (all its sessions)")
    p.add_argument("--format", choices=FORMATS, default="lerobot", help="the file's kind (lerobot)")
    p.add_argument("--out", required=True, help="the file (a new folder for lerobot)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_export)
