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


@pytest.mark.parametrize("emergency", [False, True])
def test_a_stop_while_a_start_makes_its_simulation_halts_the_run_it_starts(
        emergency: bool) -> None:
    """A STOP pressed while a start is under way, before its run exists, still reaches
    that run: it halts at its first cycle instead of going on after the STOP."""
    feeding = FeedingService()
    make_simulation = feeding._simulation
    answers: list[dict] = []

    def stopped_meanwhile(config):
        answers.append(feeding.stop(emergency=emergency, wait=False))  # nothing runs yet
        return make_simulation(config)

    feeding._simulation = stopped_meanwhile  # type: ignore[method-assign]
    feeding.start("ur5", FeedingConfig(bites=1))
    thread = feeding._thread
    assert thread is not None
    thread.join(30)
    assert not thread.is_alive() and answers[0]["state"] == "idle"
    assert feeding.status()["state"] == ("estopped" if emergency else "stopped")
    feeding.close()


def test_a_stop_before_a_start_does_not_halt_it() -> None:
    """Only a STOP during the start counts: one pressed before it leaves it running."""
    feeding = FeedingService()
    feeding.stop(emergency=True)
    feeding.start("ur5", FeedingConfig(bites=1))
    try:
        assert feeding.running and feeding.status()["state"] not in ("stopped", "estopped")
    finally:
        feeding.close()
