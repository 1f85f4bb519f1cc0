"""``forkful serve``, ``forkful worker`` and ``forkful studio``: the processes that run the service.

    forkful serve [--host 127.0.0.1] [--port 8000] [--workers N] [--viser-port 8080]
    forkful worker --database-url postgresql://...   (the queue's safety checks and jobs)
    forkful studio --database-url postgresql://... [--viser-host H] [--viser-port 8080]
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from forkful.cli.common import settings_from
from forkful.errors import ForkfulError


def _serve(args: argparse.Namespace) -> int:
    if not 1 <= args.workers <= 64:  # said at once, before the server's imports
        raise ForkfulError(f"--workers must be 1 to 64, got {args.workers}")
    import uvicorn

    from forkful.server.app import create_app
    from forkful.server.auth.tokens import share_link
    from forkful.server.bootstrap import bootstrap, open_database

    studio_port = None if args.viser_port == 0 else args.viser_port
    settings = settings_from(args, host=args.host, port=args.port, studio_port=studio_port,
                             studio_upstream=args.studio_upstream)
    # Before anything is created or printed: a URL and a token for a port another server
    # holds would lead people to that server.
    _check_port(settings.host, settings.port, "--port")
    if studio_port and not settings.studio_upstream:
        _check_port("127.0.0.1", studio_port, "--viser-port", "0 turns the studio off")
    db = open_database(settings)
    _check_workers(args.workers, db.is_sqlite, studio_port, settings.studio_upstream)
    with db.exclusive():  # replicas starting together: one seeds, the others see it done
        first = bootstrap(db, settings)
        share = None
        if first.sample_session_id is not None:
            share, _, _ = share_link(db, settings.base_url(), first.sample_session_id,
                                     settings.share_expires_hours)
        app = create_app(settings, db) if args.workers == 1 else None
    base = settings.base_url()
    print(f"Forkful {'(new store) ' if first.admin_token else ''}serving at {base}"
          + (f" ({args.workers} processes)" if args.workers > 1 else ""))
    print(f"  tablet page {base}/   API docs {base}/docs   store {db.safe_url}")
    if share is not None:  # the first start: a link that labels the sample session
        print(f"  sample teaching session {first.sample_session_id}, to label on a tablet "
              f"(a share link, {settings.share_expires_hours:g} h):")
        print(f"  {share}")
    if first.admin_token and not first.admin_token_from_settings:
        print("  admin token (shown only this once; `forkful token create` makes more):")
        print(f"  {first.admin_token}")
    if settings.studio_upstream:  # a `forkful studio` process elsewhere, behind /studio
        print(f"  3D studio {settings.studio_url()} (relayed to {settings.studio_upstream})")
    # proxy_headers off: uvicorn would believe X-Forwarded-For from any loopback peer;
    # Forkful believes it only from settings.trusted_proxies (api/client_address.py).
    if app is None:  # N processes on one port, each its own app over the shared store
        db.dispose()
        _export(settings)
        sys.stdout.flush()
        uvicorn.run("forkful.server.app:app_from_environment", factory=True,
                    workers=args.workers, host=settings.host, port=settings.port,
                    log_level=args.log_level, proxy_headers=False)
        return 0
    studio = viser_server = None
    if studio_port and not settings.studio_upstream:
        from forkful.web.studio.studio import Studio
        from forkful.web.studio.viser_port import start_viser

        # Loopback only, whatever --host is: browsers come in through the API's /studio,
        # which checks their origin and token (forkful.server.api.routes.studio).
        viser_server = start_viser("127.0.0.1", studio_port)
        studio = Studio(viser_server, app.state.service, feeding=app.state.feeding,
                        drivers=app.state.drivers, skills=app.state.skills,
                        plating=app.state.plating, jobs=app.state.jobs)
        app.state.studio_gate = studio.access
        print(f"  3D studio {settings.studio_url()}")
    sys.stdout.flush()
    try:
        uvicorn.run(app, host=settings.host, port=settings.port, log_level=args.log_level,
                    proxy_headers=False)
    finally:
        if studio is not None:
            studio.close()
        if viser_server is not None:
            viser_server.stop()
    return 0


def _check_port(host: str, port: int, option: str, hint: str = "") -> None:
    """Refuse, with one line, a port this machine already listens on."""
    import socket

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn binds
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise ForkfulError(
                f"{host}:{port} is taken ({exc.strerror or exc}): another server is there; "
                f"stop it or choose another {option}" + (f" ({hint})" if hint else "")
            ) from None


def _check_workers(workers: int, sqlite: bool, studio_port: int | None,
                   upstream: str | None) -> None:
    """``--workers N`` (1 to 64, checked first): processes that share events, locks and
    jobs through PostgreSQL."""
    if workers == 1:
        return
    if sqlite:
        raise ForkfulError("--workers > 1 needs a PostgreSQL store (--database-url "
                           "postgresql://...): the processes share events, session order "
                           "and jobs through it; with SQLite one process does everything")
    if studio_port and not upstream:
        raise ForkfulError("with --workers > 1 the studio runs as its own process: start "
                           "`forkful studio` and pass --studio-upstream ws://HOST:PORT, or "
                           "--viser-port 0 for none")


def _export(settings) -> None:
    """Hand ``settings`` to the server processes uvicorn starts, as FORKFUL_* variables."""
    import os

    for name, value in settings.model_dump(exclude_defaults=True).items():
        if value is not None:
            os.environ[f"FORKFUL_{name.upper()}"] = (
                json.dumps(value) if isinstance(value, list) else str(value))
    os.environ["FORKFUL_SEED"] = "false"  # seeded once, above


def _worker(args: argparse.Namespace) -> int:
    from pathlib import Path

    from forkful.server.jobs.worker import run_worker

    heartbeat = Path(args.heartbeat_file) if args.heartbeat_file else None
    return run_worker(settings_from(args), heartbeat)


def _studio(args: argparse.Namespace) -> int:
    from forkful.web.studio.studio_process import run_studio

    return run_studio(settings_from(args), args.viser_host, args.viser_port)


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    serve = sub.add_parser("serve", parents=[common],
                           help="run the teaching server (REST API + tablet page)")
    serve.add_argument("--host", default=None, help="address to listen on (127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="port (8000)")
    serve.add_argument("--viser-port", type=int, default=8080,
                       help="loopback port of the 3D studio's viser server (8080; 0 turns the "
                            "studio off); browsers open it at /studio/ on the API's port")
    serve.add_argument("--studio-upstream", default=None, metavar="WS_URL",
                       help="relay /studio/ to a `forkful studio` process at this address "
                            "(e.g. ws://studio:8080) instead of running the studio here")
    serve.add_argument("--workers", type=int, default=1,
                       help="server processes on the one port (1; more need PostgreSQL "
                            "and the studio as its own process)")
    serve.add_argument("--log-level", default="info",
                       choices=["critical", "error", "warning", "info", "debug"],
                       help="how much the server logs (info)")
    serve.set_defaults(func=_serve)
    worker = sub.add_parser("worker", parents=[common],
                            help="run safety checks and jobs from the PostgreSQL queue "
                                 "(beside `forkful serve` replicas)")
    worker.add_argument("--heartbeat-file", default=None, metavar="PATH",
                        help="a file touched every 30 s while the worker runs (for a "
                             "container health check)")
    worker.set_defaults(func=_worker)
    studio = sub.add_parser("studio", parents=[common],
                            help="run the 3D studio as its own process on the PostgreSQL "
                                 "store (the API replicas relay /studio/ to it)")
    studio.add_argument("--viser-host", default="127.0.0.1",
                        help="address its viser server listens on (127.0.0.1; the API "
                             "replicas must reach it, browsers never do)")
    studio.add_argument("--viser-port", type=int, default=8080, help="its port (8080)")
    studio.set_defaults(func=_studio)
