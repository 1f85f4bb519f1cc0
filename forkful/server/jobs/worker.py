"""``forkful worker``: runs the queue's safety checks and jobs (PostgreSQL only).

One process serves both queues, each one task at a time: the safety checks in this
process (its :class:`SafetyService` hands them to a PyBullet worker process, as a
server does), and each job in a fresh child process of its own, so that

- a job that overruns its ``timeout_s`` is ended (killed with its own workers) and
  failed, not left holding the worker;
- a job whose process dies (out of memory, a crash in native code) is tried again,
  up to ``MAX_ATTEMPTS`` attempts, then failed with what happened.

Every change goes to the store and out as an event, so the API replicas' event
streams show the progress. At start, and every ``SWEEP_S``, proposals still
``checking`` are queued again (a replica may have stopped between storing a proposal
and queueing its check; the queue keeps each at most once). So are checked proposals
that an automatic teacher has not answered (a worker stopped between the two), and what
a worker that died was doing (its heartbeat older than ``FORKFUL_QUEUE_STALLED_S``,
60 s).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing
import os
import signal
import threading
from pathlib import Path
from typing import Any

from sqlalchemy import select

from forkful.processes import die_with_parent
from forkful.server.config import Settings
from forkful.server.events.broker import EventBroker
from forkful.server.events.postgres import PostgresRelay
from forkful.server.jobs import postgres_queue
from forkful.server.jobs.job_runner import run_job
from forkful.server.jobs.job_store import JobStore
from forkful.server.storage.database import Database
from forkful.server.storage.models import ProposalRow

log = logging.getLogger(__name__)

GRACE_S = 5.0  # [s] past its timeout before a job's process is killed
SWEEP_S = 30.0  # [s] at most, between re-queueings of proposals left unchecked


class JobCrashed(RuntimeError):
    """A job's process ended without storing an answer (retried by the queue)."""


def _services(db: Database, settings: Settings) -> tuple[EventBroker, JobStore]:
    broker = EventBroker()
    broker.relay = PostgresRelay(db, broker)  # sends only: a worker has no streams
    return broker, JobStore(db, broker, "queue")


def _job_process(settings: Settings, job_id: int, parent_pid: int) -> None:
    """In a job's own process: run it once; exit 1 on anything unexpected. It ends with
    its worker (whose death lets another worker take the job over)."""
    die_with_parent(parent_pid)
    logging.basicConfig(level=logging.INFO)
    db = Database(settings.resolved_database_url())
    broker, store = _services(db, settings)
    made: dict[str, object] = {}

    def skills():  # only a transfer needs them; built on first use
        if "skills" not in made:
            from forkful.server.services.safety_service import SafetyService
            from forkful.server.services.skill_service import SkillService
            from forkful.server.services.teaching_service import TeachingService

            service = TeachingService(db, broker)
            safety = SafetyService(service, settings.safety_config())
            made["skills"] = SkillService(service, check=safety.check_here)
        return made["skills"]

    run_job(store, job_id, skills)  # type: ignore[arg-type]


class Worker:
    """The queue's two consumers in one process."""

    def __init__(self, settings: Settings, heartbeat: Path | None = None) -> None:
        from forkful.server.services.safety_service import SafetyService
        from forkful.server.services.teaching_service import TeachingService

        self.settings, self.heartbeat = settings, heartbeat
        # Heartbeats well inside the stalled limit; sweeps often enough to act on it.
        self.sweep_s = min(SWEEP_S, settings.queue_stalled_s / 2)
        self.db = Database(settings.resolved_database_url())
        if self.db.is_sqlite:
            from forkful.errors import ForkfulError

            raise ForkfulError("forkful worker runs the PostgreSQL queue; with SQLite, "
                               "`forkful serve` runs every job in its own process")
        self.db.create_all()
        postgres_queue.ensure_schema(self.db)
        self.broker, self.store = _services(self.db, settings)
        self.service = TeachingService(self.db, self.broker)
        self.safety = SafetyService(self.service, settings.safety_config())
        self.deferrer = postgres_queue.make_app(self.db.url, sync=True).open()
        # A label the automatic teacher (or the auto mode) takes here makes a new
        # proposal: its check goes to the queue like any other.
        self.service.on_proposal = lambda sid, n: postgres_queue.defer_safety(
            self.deferrer, sid, n)
        self._context = multiprocessing.get_context("spawn")
        self._stop = asyncio.Event()
        self.jobs_run = 0

    # -- the tasks ----------------------------------------------------------------------
    def check(self, session_id: int, n: int) -> None:
        """Check proposal ``n`` unless it is checked already (the sweep may have queued it
        again while a worker was checking it). A checked one gets only its automatic
        teacher's answer, which is nothing unless a teacher has yet to answer it."""
        with self.db.read_connection() as s:
            state = s.scalar(select(ProposalRow.safety).where(
                ProposalRow.session_id == session_id, ProposalRow.n == n))
        if state == "checking":
            self.safety.check_one(session_id, n)
        elif state is not None:
            self.safety.check_one(session_id, n, answer_only=True)

    def job(self, job_id: int) -> None:
        """Run a job in a process of its own, bounded by its time limit."""
        timeout_s = self.store.get(job_id).timeout_s
        proc = self._context.Process(target=_job_process,
                                     args=(self.settings, job_id, os.getpid()),
                                     name=f"forkful-job-{job_id}")
        proc.start()
        proc.join(timeout_s + GRACE_S)
        self.jobs_run += 1
        if proc.is_alive():
            proc.kill()
            proc.join(10)
            self.store.fail(job_id, f"timed out: still running after its {timeout_s:g} s "
                                    "limit, so its process was ended")
            return
        if proc.exitcode == 0:
            return
        job = self.store.get(job_id)
        what = f"its process ended with exit code {proc.exitcode}"
        if job.attempts >= postgres_queue.MAX_ATTEMPTS:
            self.store.fail(job_id, f"{what} on each of {job.attempts} attempts")
            return
        self.store.fail(job_id, f"{what}; trying again", retrying=True)
        raise JobCrashed(f"job {job_id}: {what}")

    def requeue_unchecked(self) -> int:
        """Queue every proposal still ``checking``, and every checked one an automatic
        teacher has not answered (a worker stopped between the two); returns how many
        were not queued already."""
        pending = self.service.pending_checks() + self.service.unanswered_by_teacher()
        return sum(postgres_queue.defer_safety(self.deferrer, sid, n) for sid, n in pending)

    # -- running --------------------------------------------------------------------------
    async def _sweep(self, app: Any) -> None:
        while not self._stop.is_set():
            if self.heartbeat is not None:  # the container's health check reads its age
                self.heartbeat.touch()
            try:
                await asyncio.to_thread(self.requeue_unchecked)
                await self.retry_stalled(app)
            except Exception:  # the database may be restarting: try again next time
                log.exception("re-queueing unchecked proposals or stalled jobs failed")
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._stop.wait(), self.sweep_s)

    async def retry_stalled(self, app: Any) -> int:
        """Queue again what a worker that died (no heartbeat for ``queue_stalled_s``) was
        doing; its job rows go back to ``queued``. Returns how many."""
        stalled = list(await app.job_manager.get_stalled_jobs(
            seconds_since_heartbeat=self.settings.queue_stalled_s))
        for job in stalled:
            job_id = job.task_kwargs.get("job_id")
            if job_id is not None:
                await asyncio.to_thread(self.store.fail, int(job_id),
                                        "its worker stopped answering; trying again",
                                        True)
            await app.job_manager.retry_job(job)
            log.warning("retried %s %s, stalled on a worker that died", job.task_name,
                        job.task_kwargs)
        return len(stalled)

    async def run(self, ready: threading.Event | None = None) -> None:
        postgres_queue.HANDLERS.update(job=self.job, safety=self.check)
        app = postgres_queue.make_app(self.db.url, sync=False)
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, self._stop.set)
        async with app.open_async():
            options = {"wait": True, "concurrency": 1, "install_signal_handlers": False,
                       "listen_notify": True, "delete_jobs": "successful",
                       "update_heartbeat_interval": self.settings.queue_stalled_s / 6}
            consumers = [
                asyncio.create_task(app.run_worker_async(
                    queues=[postgres_queue.QUEUE_SAFETY], name=f"safety-{os.getpid()}",
                    **options)),
                asyncio.create_task(app.run_worker_async(
                    queues=[postgres_queue.QUEUE_JOBS], name=f"jobs-{os.getpid()}",
                    **options)),
                asyncio.create_task(self._sweep(app)),
            ]
            if ready is not None:
                ready.set()
            print(f"forkful worker {os.getpid()}: safety checks and jobs from "
                  f"{self.db.safe_url}", flush=True)
            await self._stop.wait()
            for task in consumers:
                task.cancel()
            await asyncio.gather(*consumers, return_exceptions=True)
        self.close()

    def close(self) -> None:
        self.safety.close()
        self.deferrer.close()
        self.db.dispose()


def run_worker(settings: Settings, heartbeat: Path | None = None) -> int:
    """``forkful worker``: serve both queues until SIGTERM or Ctrl-C; ``heartbeat`` is a
    file touched every ``SWEEP_S`` while it runs."""
    asyncio.run(Worker(settings, heartbeat).run())
    return 0
