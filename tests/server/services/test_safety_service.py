"""The simulation safety check of every proposal, on a real SQLite file and PyBullet."""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pytest

from forkful.errors import ConflictError
from forkful.server.schemas.core import LabelCreate, SessionCreate, SessionUpdate
from forkful.server.services.safety_service import SafetyService
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.database import Database
from forkful.teaching.trajectory import Source, Trajectory

HOME = np.array([1.2, 0.3, -1.2, -0.6, 0.0])  # Pepper's left arm, clear of everything


def pepper(positions: np.ndarray, times: np.ndarray, name: str) -> Trajectory:
    return Trajectory(times=times, positions=positions, robot="pepper_left_arm",
                      source=Source.UPLOAD, name=name)


def gentle() -> Trajectory:
    """Slow, small motions about home: safe at every δ."""
    t = np.arange(200) / 20.0
    q = HOME + 0.1 * np.outer(np.sin(0.5 * t), [1, 0.5, 0, 0.5, 0])
    return pepper(q, t, "gentle")


def jerk() -> Trajectory:
    """Shoulder pitch drops 1.2 rad in 0.3 s: far beyond Pepper's 2 rad/s², at any δ."""
    t = np.arange(200) / 50.0
    q = np.tile(HOME, (200, 1))
    q[:, 0] = 1.2 - 1.2 * np.clip((t - 1.0) / 0.3, 0, 1)
    return pepper(q, t, "jerk")


@pytest.fixture(scope="module")
def worker() -> Iterator[ProcessPoolExecutor]:
    pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
    yield pool
    pool.shutdown()


@pytest.fixture
def store(tmp_path: Path, worker: ProcessPoolExecutor) -> Iterator[tuple[TeachingService,
                                                                          SafetyService]]:
    db = Database(f"sqlite:///{tmp_path / 'forkful.db'}")
    db.create_all()
    service = TeachingService(db)
    safety = SafetyService(service, executor=worker)
    yield service, safety
    safety._executor = None  # the module's worker outlives this store
    safety.close()
    db.dispose()


def start(service: TeachingService, demo: Trajectory, mode: str = "auto", iterations: int = 3):
    d = service.add_demonstration(demo)
    session, first = service.create_session(SessionCreate(
        demonstration_id=d.id, delta0=0.1, max_iterations=iterations, safety_check=mode))
    return session.id, first


def test_unsafe_proposals_are_labelled_failure_by_the_simulation(store) -> None:
    service, safety = store
    sid, first = start(service, jerk())
    assert first.safety == "checking"
    assert safety.wait_idle(120)
    s = service.get_session(sid)
    assert s.state == "done" and s.iteration == 3  # every proposal failed, nobody asked
    assert [p.delta for p in s.history] == [0.1, 0.05, 0.025]
    for p in s.history:
        assert p.label is False and p.reason == "simulation" and p.safety == "unsafe"
        assert "LShoulderPitch exceeds 2.0 rad/s²" in p.safety_reason
        assert p.note == p.safety_reason
        t = float(p.safety_reason.split("t = ")[1].split(" s")[0])
        assert 0.5 <= t <= 1.5  # where the shoulder drops
        assert p.failure_intervals and p.failure_intervals[0][0] <= t <= p.failure_intervals[0][1]
    assert s.best_proposal_id is None


def test_safe_proposals_wait_for_the_caretaker(store) -> None:
    service, safety = store
    sid, _ = start(service, gentle())
    assert safety.wait_idle(120)
    s = service.get_session(sid)
    assert s.iteration == 0 and s.current_proposal is not None
    assert s.current_proposal.safety == "safe" and s.history[0].safety_reason == ""
    result = service.label(sid, 0, LabelCreate(success=True))
    assert result.next_proposal is not None and result.next_proposal.safety == "checking"
    assert safety.wait_idle(120)
    assert service.get_proposal(sid, 1).safety == "safe"


def test_warn_mode_shows_the_reason_and_leaves_the_label_to_the_caretaker(store) -> None:
    service, safety = store
    sid, _ = start(service, jerk(), mode="warn")
    assert safety.wait_idle(120)
    s = service.get_session(sid)
    assert s.iteration == 0 and s.history[0].label is None
    assert s.current_proposal is not None and s.current_proposal.safety == "unsafe"
    assert "exceeds" in s.history[0].safety_reason
    # Switching the session to auto applies to the proposal already shown unsafe.
    service.update_session(sid, SessionUpdate(safety_check="auto"))
    assert safety.wait_idle(120)
    s = service.get_session(sid)
    assert s.history[0].label is False and s.history[0].reason == "simulation"
    assert s.safety_check == "auto"


def test_off_mode_checks_nothing_until_switched_on(store) -> None:
    service, safety = store
    sid, first = start(service, jerk(), mode="off")
    assert first.safety == "skipped" and safety.wait_idle(5) and safety.checked == 0
    service.update_session(sid, SessionUpdate(safety_check="warn"))
    assert safety.wait_idle(120) and safety.checked == 1
    assert service.get_proposal(sid, 0).safety == "unsafe"


def test_an_answer_during_the_check_is_refused_in_auto_mode(store) -> None:
    service, safety = store
    d = service.add_demonstration(jerk())
    service.on_proposal = None  # hold the check back: the proposal stays "checking"
    session, _ = service.create_session(SessionCreate(demonstration_id=d.id, max_iterations=3))
    with pytest.raises(ConflictError, match="still being checked in simulation"):
        service.label(session.id, 0, LabelCreate(success=True))
    assert service.get_session(session.id).iteration == 0
    service.on_proposal = safety.submit
    assert safety.resume() >= 1
    assert safety.wait_idle(120)
    # The check then fails it on its own (reason: simulation), as auto mode does.
    first = service.get_proposal(session.id, 0)
    assert first.label is False and first.reason == "simulation" and first.safety == "unsafe"


def test_a_caretaker_answer_given_during_the_check_stands_in_warn_mode(store) -> None:
    service, safety = store
    d = service.add_demonstration(jerk())
    service.on_proposal = None  # hold the check back until the caretaker has answered
    session, _ = service.create_session(SessionCreate(demonstration_id=d.id, max_iterations=3,
                                                      safety_check="warn"))
    service.label(session.id, 0, LabelCreate(success=True))
    service.on_proposal = safety.submit
    assert safety.resume() == 2  # proposals 0 and 1 were left checking
    assert safety.wait_idle(120)
    first = service.get_proposal(session.id, 0)
    assert first.label is True and first.reason == "teacher" and first.safety == "unsafe"
    second = service.get_proposal(session.id, 1)  # δ = 0.2 smooths the drop enough
    assert second.delta == 0.2 and second.safety == "safe" and second.label is None


def test_a_demonstration_without_a_robot_is_not_simulated(store) -> None:
    service, safety = store
    t = np.arange(50) / 10.0
    planar = Trajectory(times=t, positions=np.c_[t, np.sin(t)], names=("x", "y"),
                        source=Source.UPLOAD, space="task", name="2d")
    sid, _ = start(service, planar)
    assert safety.wait_idle(60)
    p = service.get_proposal(sid, 0)
    assert p.safety == "skipped" and p.safety_reason == "no robot model to simulate"
