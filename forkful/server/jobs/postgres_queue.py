"""Jobs and safety checks on procrastinate's PostgreSQL queue, in the store's database.

Why procrastinate: it is a queue on PostgreSQL alone (``SELECT … FOR UPDATE SKIP
LOCKED`` with ``LISTEN/NOTIFY`` wake-ups), so the deployment adds no broker; it has
retries, per-key locks and worker heartbeats; and it runs plain synchronous Python
tasks. Celery or RQ would add Redis or RabbitMQ to a system that already has a
database every replica shares.

Two tasks, on two queues so a long map never holds up a check:
- ``forkful.safety`` (queue ``forkful-safety``): check proposal ``n`` of a session. Its
  ``lock`` is the session, so one session's checks run one at a time, in order; its
  ``queueing_lock`` is the proposal, so it waits in the queue at most once.
- ``forkful.job`` (queue ``forkful-jobs``): run a ``jobs`` row (``worker.py``).

Both are retried on a crash (``MAX_ATTEMPTS``). The functions that do the work are
set by the worker process (:data:`HANDLERS`); an API replica only defers.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import procrastinate
import psycopg
from procrastinate.exceptions import AlreadyEnqueued
from procrastinate.schema import SchemaManager
from sqlalchemy import text

from forkful.server.events.postgres import libpq_url
from forkful.server.jobs.job_queue import JobQueue
from forkful.server.jobs.job_store import JobStore
from forkful.server.storage.database import Database

log = logging.getLogger(__name__)

QUEUE_JOBS, QUEUE_SAFETY = "forkful-jobs", "forkful-safety"
MAX_ATTEMPTS = 3  # attempts at one job or check before it is failed for good
SCHEMA_LOCK = 7_311_017  # advisory lock key: one process applies the queue's schema
LIVE_WORKER_S = 30  # [s] a worker whose heartbeat is older is not counted

#: Set by ``forkful worker``: what the tasks call (job id; session id, n).
HANDLERS: dict[str, Callable[..., None]] = {}


def _job(job_id: int) -> None:
    HANDLERS["job"](job_id)


def _safety(session_id: int, n: int) -> None:
    HANDLERS["safety"](session_id, n)


def make_app(database_url: str, sync: bool) -> procrastinate.App:
    """The procrastinate app over the store's database; ``sync`` for deferring from
    threads (an API replica), else async (a worker)."""
    conninfo = libpq_url(database_url)
    connector: Any = (procrastinate.SyncPsycopgConnector(conninfo=conninfo) if sync
                      else procrastinate.PsycopgConnector(conninfo=conninfo))
    app = procrastinate.App(connector=connector)
    retry = procrastinate.RetryStrategy(max_attempts=MAX_ATTEMPTS, wait=1)
    app.task(name="forkful.job", queue=QUEUE_JOBS, retry=retry)(_job)
    app.task(name="forkful.safety", queue=QUEUE_SAFETY, retry=retry)(_safety)
    return app


def ensure_schema(db: Database) -> bool:
    """Create procrastinate's tables if they are missing; True if it did. Safe to call
    from many processes at once (they take turns on an advisory lock)."""
    with db.exclusive(SCHEMA_LOCK), psycopg.connect(libpq_url(db.url), autocommit=True) as conn:
        row = conn.execute("SELECT to_regclass('procrastinate_jobs')").fetchone()
        if row is not None and row[0] is not None:
            return False
        conn.execute(SchemaManager.get_schema())  # no parameters: its % signs stay literal
        return True


def defer_safety(app: procrastinate.App, session_id: int, n: int) -> bool:
    """Queue the check of proposal ``n``; False if it is waiting in the queue already."""
    try:
        app.configure_task("forkful.safety", lock=f"session-{session_id}",
                           queueing_lock=f"safety-{session_id}-{n}").defer(
            session_id=session_id, n=n)
    except AlreadyEnqueued:
        return False
    return True


class PostgresQueue(JobQueue):
    """An API replica's side of the queue: it defers, ``forkful worker`` runs."""

    runner = "queue"

    def __init__(self, store: JobStore) -> None:
        super().__init__(store)
        ensure_schema(store.db)
        self.app = make_app(store.db.url, sync=True).open()

    def _start(self, job_id: int) -> None:
        self.app.configure_task("forkful.job").defer(job_id=job_id)

    def check_safety(self, session_id: int, n: int) -> None:
        defer_safety(self.app, session_id, n)

    def workers(self) -> int:
        with self.store.db.read_connection() as s:
            return int(s.scalar(text(
                "SELECT count(*) FROM procrastinate_workers WHERE last_heartbeat > "
                f"now() - interval '{LIVE_WORKER_S} seconds'")) or 0)

    def close(self) -> None:
        self.app.close()
