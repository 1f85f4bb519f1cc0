"""TaskService: a STOP that arrives while a run is being started."""

from __future__ import annotations

import threading

import pytest

from forkful.feeding.feeding_loop import FeedingConfig
from forkful.server.services import task_service
from forkful.server.services.feeding_service import FeedingService


@pytest.mark.parametrize("emergency", [False, True])
def test_a_stop_between_a_runs_thread_and_its_start_halts_it(
        monkeypatch: pytest.MonkeyPatch, emergency: bool) -> None:
    """Found by schemathesis with two workers: a plating stop, concurrent with a start,
    joined the run's thread before it had started (a 500). The stop now reaches the run
    made but not yet started, and the run halts at its first cycle."""
    feeding = FeedingService()
    answers: list[dict] = []

    class StoppedFirst(threading.Thread):
        def start(self) -> None:  # the STOP comes in just before the run starts
            if self.name == "forkful-feeding" and not answers:
                answers.append(feeding.stop(emergency=emergency, wait=False))
                answers.append(feeding.wait_stopped(emergency=emergency))
            super().start()

    monkeypatch.setattr(task_service.threading, "Thread", StoppedFirst)
    feeding.start("ur5", FeedingConfig(bites=1))
    thread = feeding._thread
    assert thread is not None
    thread.join(30)
    assert not thread.is_alive() and len(answers) == 2
    assert feeding.status()["state"] == ("estopped" if emergency else "stopped")
    feeding.close()
