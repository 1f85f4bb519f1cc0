"""``forkful token create``: API tokens, on the store, no server needed.

    forkful token create [--role admin|labeler] [--session ID] [--expires 8h] [--note TEXT]
"""

from __future__ import annotations

import argparse
from typing import Any

from forkful.cli.common import settings_from


def _token_create(args: argparse.Namespace) -> int:
    from forkful.server.auth.tokens import create_token, parse_duration
    from forkful.server.bootstrap import open_database

    settings = settings_from(args)
    expires = None if args.expires in (None, "never") else parse_duration(args.expires)
    db = open_database(settings)
    token, row = create_token(db, args.role, args.session, expires, note=args.note)
    scope = f"session {row.session_id}" if row.session_id is not None else "all sessions"
    until = row.expires_at.isoformat(timespec="seconds") if row.expires_at else "never"
    print(f"{row.role} token for {scope}, expires {until}")
    print(token)
    return 0


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    token = sub.add_parser("token", help="manage API tokens")
    token_sub = token.add_subparsers(dest="token_command", metavar="ACTION", required=True)
    create = token_sub.add_parser("create", parents=[common],
                                  help="make a token; prints it alone on the last line")
    create.add_argument("--role", default="admin", choices=["admin", "labeler"])
    create.add_argument("--session", type=int, default=None,
                        help="the session a labeler token may label")
    create.add_argument("--expires", default=None, help="lifetime, e.g. 8h, 30m, 2d (never)")
    create.add_argument("--note", default="", help="what the token is for")
    create.set_defaults(func=_token_create)
