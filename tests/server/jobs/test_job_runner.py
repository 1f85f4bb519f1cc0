"""One attempt at a job, and the store's bookkeeping, on a real SQLite store."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import BaseModel

from forkful.errors import ForkfulError, RateLimitedError
from forkful.server.events.broker import EventBroker
from forkful.server.jobs import job_kinds, job_runner
from forkful.server.jobs.job_runner import run_job
from forkful.server.jobs.job_store import MAX_PENDING, JobStore
from forkful.server.storage.database import Database

KIND = "workspace-map"  # a real kind name, its work replaced by the test's own


class Body(BaseModel):
    steps: int = 3
    timeout_s: float = 60


@pytest.fixture
def store(tmp_path: Path) -> JobStore:
    db = Database(f"sqlite:///{tmp_path / 'jobs.db'}")
    db.create_all()
    return JobStore(db, EventBroker(), "in-process")


@pytest.fixture
def kind(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """A job kind of the test's own: reports each step, fails on request."""
    said: list[str] = []

    def work(body: Body, context) -> tuple[dict, str]:
        for i in range(body.steps):
            context.progress((i + 1) / body.steps, f"step {i + 1}")
            said.append(f"step {i + 1}")
        if body.steps == 0:
            raise ForkfulError("nothing to do")
        return {"steps": body.steps}, "all done"

    monkeypatch.setitem(job_kinds.KINDS, KIND, job_kinds.JobKind(Body, work))
    return said


def test_a_job_runs_once_and_keeps_its_answer(store: JobStore, kind: list[str]) -> None:
    job = store.create(KIND, Body().model_dump(), 60)
    assert job.state == "queued" and job.progress == 0
    assert run_job(store, job.id, lambda: None) is True  # type: ignore[arg-type,return-value]
    done = store.get(job.id)
    assert (done.state, done.progress, done.result, done.message) == (
        "done", 1.0, {"steps": 3}, "all done")
    assert done.attempts == 1 and done.finished_at is not None
    assert run_job(store, job.id, lambda: None) is False  # type: ignore[arg-type,return-value]
    assert kind == ["step 1", "step 2", "step 3"]  # not run again


def test_a_project_error_fails_the_job_with_its_message(store: JobStore, kind) -> None:
    job = store.create(KIND, Body(steps=0).model_dump(), 60)
    run_job(store, job.id, lambda: None)  # type: ignore[arg-type,return-value]
    failed = store.get(job.id)
    assert failed.state == "failed" and failed.error == "nothing to do"


def test_a_job_past_its_limit_fails_at_its_next_report(store: JobStore, kind,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    clock = iter(range(0, 1000, 25))  # a simulated clock: 25 s between readings
    monkeypatch.setattr(job_runner, "clock", lambda: float(next(clock)))
    job = store.create(KIND, Body(steps=5, timeout_s=60).model_dump(), 60)
    run_job(store, job.id, lambda: None)  # type: ignore[arg-type,return-value]
    failed = store.get(job.id)
    assert failed.state == "failed" and "60 s limit" in failed.error
    assert kind == ["step 1", "step 2"]  # the third report found it overrun


def test_a_retry_queues_the_job_again(store: JobStore, kind) -> None:
    job = store.create(KIND, Body().model_dump(), 60)
    store.start(job.id)
    again = store.fail(job.id, "its process died", retrying=True)
    assert again.state == "queued" and again.attempts == 1
    run_job(store, job.id, lambda: None)  # type: ignore[arg-type,return-value]
    assert store.get(job.id).attempts == 2 and store.get(job.id).state == "done"


def test_the_deployment_takes_a_bounded_number_of_jobs(store: JobStore) -> None:
    for _ in range(MAX_PENDING):
        store.create(KIND, Body().model_dump(), 60)
    with pytest.raises(RateLimitedError, match="queued or running"):
        store.create(KIND, Body().model_dump(), 60)
    assert len(store.list("queued")) == MAX_PENDING


def test_jobs_a_killed_server_left_running_are_queued_again(store: JobStore,
                                                            kind: list[str]) -> None:
    """Security round two, finding 8: a job whose process is gone (the server was killed
    during it) is queued again at the next start, and an in-process queue runs it; a job
    whose process still runs is left alone."""
    import os
    import socket
    import subprocess
    import sys

    from sqlalchemy import update

    from forkful.server.jobs.job_queue import InProcessQueue
    from forkful.server.storage.models import JobRow

    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    host = socket.gethostname()
    killed, alive = (store.create(KIND, Body().model_dump(), 60) for _ in range(2))
    with store.db.write_connection() as s:
        for job, pid in ((killed, gone), (alive, os.getpid())):
            s.execute(update(JobRow).where(JobRow.id == job.id).values(
                state="running", attempts=1, worker=f"{host}:{pid}"))
    queue = InProcessQueue(store, None, lambda: None, resume=True)  # type: ignore[arg-type]
    queue.wait_idle()
    again = store.get(killed.id)
    assert again.state == "done" and again.attempts == 2, again
    assert store.get(alive.id).state == "running"  # its process is this one: it runs
    queue.close()
