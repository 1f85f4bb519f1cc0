"""Queued jobs survive an upgrade: the queue's task names and queues are the names stored
in procrastinate's rows, not module paths, so moving a module renames nothing."""

from __future__ import annotations

from forkful.server.jobs.postgres_queue import QUEUE_JOBS, QUEUE_SAFETY, make_app


def test_task_names_and_queues_are_stable() -> None:
    app = make_app("postgresql://forkful@127.0.0.1:1/forkful", sync=True)  # never connects
    tasks = {name: task.queue for name, task in app.tasks.items()
             if not name.startswith(("builtin:", "procrastinate."))}
    assert tasks == {"forkful.job": "forkful-jobs", "forkful.safety": "forkful-safety"}, tasks
    assert (QUEUE_JOBS, QUEUE_SAFETY) == ("forkful-jobs", "forkful-safety")
