"""One attempt at one job: start it, run its kind, store the answer or the failure.

A job's kind reports progress through its :class:`JobContext`; past the job's
``timeout_s`` the next report raises :class:`JobTimeout` (in process this is the only
limit; a worker also ends the attempt's process when it overruns, ``worker.py``).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from forkful.errors import ConflictError, ForkfulError
from forkful.server.jobs.job_kinds import KINDS
from forkful.server.jobs.job_store import JobStore

if TYPE_CHECKING:
    from forkful.server.services.skill_service import SkillService

log = logging.getLogger(__name__)


def clock() -> float:
    """[s] the clock a job's time limit runs on (monotonic; tests give their own)."""
    return time.monotonic()


class JobTimeout(ForkfulError):
    """The attempt ran past its job's ``timeout_s``."""


@dataclass
class JobContext:
    """What a running job may use: its progress line and the services of its process."""

    job_id: int
    store: JobStore
    timeout_s: float
    skills: Callable[[], SkillService]
    token_id: int | None = None  # who asked for it (a derived skill records it)
    started: float = field(default_factory=lambda: clock())  # [s] on :func:`clock`

    def progress(self, fraction: float, message: str) -> None:
        """Report ``fraction`` [0, 1] done; raises :class:`JobTimeout` once overrun."""
        if clock() - self.started > self.timeout_s:
            raise JobTimeout(f"job {self.job_id} ran past its {self.timeout_s:g} s limit")
        self.store.advance(self.job_id, fraction, message)


def run_job(store: JobStore, job_id: int, skills: Callable[[], SkillService]) -> bool:
    """Run job ``job_id`` once; False if it was finished already. A project error (bad
    input, nothing feasible, overrun) fails the job; anything else is raised, so the
    caller decides whether to try again."""
    try:
        job = store.start(job_id)
    except ConflictError:
        return False
    kind = KINDS[job.kind]
    context = JobContext(job_id, store, job.timeout_s, skills, store.token_id(job_id))
    try:
        body = kind.schema.model_validate(job.args)
        result, message = kind.run(body, context)
    except ForkfulError as exc:
        store.fail(job_id, str(exc))
        return True
    store.finish(job_id, result, message)
    return True
