"""Jobs in the store: made, started, advanced, finished, each change one transaction.

Every change is also an event on the ``jobs`` channel (``GET /api/jobs/events``),
heard with its commit on every replica, so a tablet shows a job's progress whichever
process runs it.
"""

from __future__ import annotations

import os
import socket
from typing import Any

from sqlalchemy import Connection, func, insert, select, update

from forkful.errors import ConflictError, NotFoundError, RateLimitedError
from forkful.server.events.broker import EventBroker
from forkful.server.schemas.jobs import JobPublic
from forkful.server.storage.database import Database
from forkful.server.storage.models import JobRow, utcnow

CHANNEL = "jobs"
EVENTS_URL = "/api/jobs/events"
LIST_LIMIT = 50  # newest jobs listed
MAX_PENDING = 16  # jobs queued or running at once, in the whole deployment


class JobStore:
    """Reads and writes ``jobs`` rows; ``runner`` says who runs them (for the replies)."""

    def __init__(self, db: Database, broker: EventBroker, runner: str) -> None:
        self.db, self.broker, self.runner = db, broker, runner

    def _public(self, row: Any) -> JobPublic:
        return JobPublic(
            id=row.id, kind=row.kind, args=row.args, state=row.state, progress=row.progress,
            message=row.message, result=row.result, error=row.error, attempts=row.attempts,
            worker=row.worker,
            timeout_s=row.timeout_s, runner=self.runner, created_at=row.created_at,
            started_at=row.started_at, finished_at=row.finished_at, events_url=EVENTS_URL)

    def _row(self, s: Connection, job_id: int) -> Any:
        row = s.execute(select(JobRow.__table__).where(JobRow.id == job_id)).one_or_none()
        if row is None:
            raise NotFoundError(f"no job {job_id}")
        return row

    def _changed(self, s: Connection, job_id: int, event: str) -> JobPublic:
        job = self._public(self._row(s, job_id))
        # Progress events leave the result out (a map's grid is tens of kilobytes).
        self.broker.publish(CHANNEL, event, job.model_dump(mode="json", exclude={"result"}),
                            conn=s)
        return job

    def create(self, kind: str, args: dict[str, Any], timeout_s: float,
               token_id: int | None = None) -> JobPublic:
        """Store a queued job; 429 while ``MAX_PENDING`` are queued or running already."""
        with self.db.write_connection() as s:
            pending = s.scalar(select(func.count()).select_from(JobRow)
                               .where(JobRow.state.in_(("queued", "running"))))
            if pending >= MAX_PENDING:
                raise RateLimitedError(f"{pending} jobs are queued or running, the most this "
                                       "deployment takes at once; wait for some to finish",
                                       retry_after_s=30)
            job_id = s.execute(insert(JobRow).values(
                kind=kind, args=args, state="queued", progress=0.0, message="queued",
                error="", attempts=0, worker="", timeout_s=timeout_s, token_id=token_id,
                created_at=utcnow()).returning(JobRow.id)).scalar_one()
            return self._changed(s, job_id, "queued")

    def get(self, job_id: int) -> JobPublic:
        with self.db.read_connection() as s:
            return self._public(self._row(s, job_id))

    def token_id(self, job_id: int) -> int | None:
        """The token that asked for the job (not shown in replies)."""
        with self.db.read_connection() as s:
            return s.scalar(select(JobRow.token_id).where(JobRow.id == job_id))

    def list(self, state: str | None = None) -> list[JobPublic]:
        query = select(JobRow.__table__).order_by(JobRow.id.desc()).limit(LIST_LIMIT)
        if state is not None:
            query = query.where(JobRow.state == state)
        with self.db.read_connection() as s:
            return [self._public(r) for r in s.execute(query)]

    def start(self, job_id: int) -> JobPublic:
        """Mark an attempt begun; a finished job is not run again (409)."""
        with self.db.write_connection() as s:
            row = self._row(s, job_id)
            if row.state in ("done", "failed"):
                raise ConflictError(f"job {job_id} is {row.state} already")
            s.execute(update(JobRow).where(JobRow.id == job_id).values(
                state="running", attempts=row.attempts + 1, started_at=utcnow(),
                progress=0.0, message=f"attempt {row.attempts + 1}", error="",
                worker=f"{socket.gethostname()}:{os.getpid()}"))
            return self._changed(s, job_id, "running")

    def requeue_interrupted(self) -> list[int]:
        """Jobs left ``running`` by a process of this machine that is gone (the server was
        killed while they ran) are queued again, saying so; every queued job's id, oldest
        first, for an in-process runner to start."""
        host = socket.gethostname()
        with self.db.write_connection() as s:
            running = s.execute(select(JobRow.id, JobRow.worker)
                                .where(JobRow.state == "running")).all()
            for job_id, worker in running:
                whose, _, pid = (worker or "").rpartition(":")
                if whose == host and pid.isdigit() and not _alive(int(pid)):
                    s.execute(update(JobRow).where(JobRow.id == job_id,
                                                   JobRow.state == "running").values(
                        state="queued", message="queued again: the process running it "
                                                f"stopped (pid {pid})"))
                    self._changed(s, job_id, "retrying")
            return list(s.execute(select(JobRow.id).where(JobRow.state == "queued")
                                  .order_by(JobRow.id)).scalars())

    def advance(self, job_id: int, fraction: float, message: str) -> None:
        with self.db.write_connection() as s:
            s.execute(update(JobRow).where(JobRow.id == job_id, JobRow.state == "running")
                      .values(progress=min(1.0, max(0.0, fraction)), message=message))
            self._changed(s, job_id, "progress")

    def finish(self, job_id: int, result: dict[str, Any], message: str = "done") -> JobPublic:
        with self.db.write_connection() as s:
            s.execute(update(JobRow).where(JobRow.id == job_id).values(
                state="done", progress=1.0, result=result, message=message,
                finished_at=utcnow()))
            return self._changed(s, job_id, "done")

    def fail(self, job_id: int, error: str, retrying: bool = False) -> JobPublic:
        """Record a failed attempt: final (``failed``), or ``queued`` for a retry."""
        with self.db.write_connection() as s:
            s.execute(update(JobRow).where(JobRow.id == job_id).values(
                state="queued" if retrying else "failed", error=error[:2000],
                message="retrying" if retrying else "failed",
                finished_at=None if retrying else utcnow()))
            return self._changed(s, job_id, "retrying" if retrying else "failed")


def _alive(pid: int) -> bool:
    """Whether process ``pid`` of this machine still runs."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's: it runs
        return True
    return True
