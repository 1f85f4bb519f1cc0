"""What every command shares: ``--data-dir`` and ``--database-url``, and the settings they make."""

from __future__ import annotations

import argparse
from typing import Any


def common_parser() -> argparse.ArgumentParser:
    """The options every command takes (a parent parser)."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--data-dir", default=None,
                        help="where the SQLite store lives (default ./forkful-data)")
    common.add_argument("--database-url", default=None,
                        help="SQLAlchemy URL, e.g. postgresql://user@host/db (default SQLite)")
    return common


def settings_from(args: argparse.Namespace, **extra: object) -> Any:
    """The server's :class:`~forkful.server.config.Settings` from the common options."""
    from forkful.server.config import Settings

    given = {"data_dir": args.data_dir, "database_url": args.database_url, **extra}
    return Settings(**{k: v for k, v in given.items() if v is not None})
