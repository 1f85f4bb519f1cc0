"""One job interface for the server, two runners behind it.

- :class:`InProcessQueue` (the embedded SQLite default, or ``FORKFUL_JOBS=in-process``):
  jobs run one at a time in a thread of the server; safety checks go to its own
  :class:`~forkful.server.services.safety_service.SafetyService` worker process.
- :class:`~forkful.server.jobs.postgres_queue.PostgresQueue` (PostgreSQL): jobs and
  safety checks are deferred to procrastinate's queue in the same database and run
  by ``forkful worker`` processes, with retries and time limits; any replica can
  submit, any worker can run, and the results land in the store.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

from pydantic import BaseModel

from forkful.errors import ForkfulError
from forkful.server.jobs.job_runner import run_job
from forkful.server.jobs.job_store import JobStore
from forkful.server.schemas.jobs import JobPublic

if TYPE_CHECKING:
    from forkful.server.config import Settings
    from forkful.server.events.broker import EventBroker
    from forkful.server.services.safety_service import SafetyService
    from forkful.server.services.skill_service import SkillService
    from forkful.server.storage.database import Database

log = logging.getLogger(__name__)


class JobQueue(ABC):
    """Submits jobs (stored first, then run somewhere) and safety checks."""

    runner: str

    def __init__(self, store: JobStore) -> None:
        self.store = store

    def submit(self, kind: str, body: BaseModel, token_id: int | None = None) -> JobPublic:
        """Store a job of ``kind`` for ``body`` (its ``timeout_s`` included) and start it."""
        args = body.model_dump(mode="json")
        job = self.store.create(kind, args, float(args["timeout_s"]), token_id)
        self._start(job.id)
        return job

    @abstractmethod
    def _start(self, job_id: int) -> None:
        """Have job ``job_id`` run (it is in the store, queued)."""

    @abstractmethod
    def check_safety(self, session_id: int, n: int) -> None:
        """Have proposal ``n`` of a session checked in simulation."""

    def workers(self) -> int | None:
        """Live queue workers, where that is a question (None in process)."""
        return None

    @abstractmethod
    def close(self) -> None:
        """Stop taking work."""


class InProcessQueue(JobQueue):
    """Jobs in one thread of this process, in the order submitted."""

    runner = "in-process"

    def __init__(self, store: JobStore, safety: SafetyService | None,
                 skills: Callable[[], SkillService], resume: bool = False) -> None:
        """``resume``: this process alone runs the store's jobs (SQLite), so what a killed
        server left queued or running goes on, in the order submitted."""
        super().__init__(store)
        self.safety, self.skills = safety, skills
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="forkful-job")
        if resume:
            for job_id in store.requeue_interrupted():
                self._start(job_id)

    def _start(self, job_id: int) -> None:
        self._pool.submit(self._run, job_id)

    def _run(self, job_id: int) -> None:
        try:
            run_job(self.store, job_id, self.skills)
        except Exception as exc:  # a job must never take the server down
            log.exception("job %s failed", job_id)
            self.store.fail(job_id, f"internal error: {type(exc).__name__}: {exc}")

    def check_safety(self, session_id: int, n: int) -> None:
        if self.safety is None:
            raise ForkfulError("this job queue runs no safety checks")
        self.safety.submit(session_id, n)

    def wait_idle(self) -> None:
        """Block until every submitted job has run (tests, the CLI)."""
        self._pool.submit(lambda: None).result()

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


def make_queue(db: Database, broker: EventBroker, settings: Settings, safety: SafetyService,
               skills: Callable[[], SkillService]) -> JobQueue:
    """In process for SQLite (or ``FORKFUL_JOBS=in-process``), else the PostgreSQL queue,
    which then also takes every new proposal's safety check."""
    if db.is_sqlite and settings.jobs == "queue":
        raise ForkfulError("FORKFUL_JOBS=queue needs a PostgreSQL store (the queue lives "
                           "there); with SQLite use auto or in-process")
    if db.is_sqlite or settings.jobs == "in-process":
        return InProcessQueue(JobStore(db, broker, "in-process"), safety, skills,
                              resume=db.is_sqlite)
    from forkful.server.jobs.postgres_queue import PostgresQueue

    queue = PostgresQueue(JobStore(db, broker, "queue"))
    safety.service.on_proposal = queue.check_safety
    return queue
