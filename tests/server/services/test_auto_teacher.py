"""The automatic teacher: the simulated food answers every checked proposal, unattended,
and picks up where a stopped server left it (a real SQLite file, PyBullet, the worker)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from forkful.errors import ConflictError, TrajectoryError
from forkful.server.bootstrap import sample_demonstration
from forkful.server.schemas.core import LabelCreate, SessionCreate, TeacherCreate
from forkful.server.services.safety_service import SafetyService
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.database import Database
from forkful.teaching.worlds.scoop_teacher import ScoopTeacher


def _service(tmp_path: Path) -> tuple[TeachingService, int]:
    db = Database(f"sqlite:///{tmp_path / 'store.db'}")
    db.create_all()
    service = TeachingService(db)
    return service, service.add_demonstration(sample_demonstration()).id


def _until_done(service: TeachingService, safety: SafetyService, sid: int):
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        session = service.get_session(sid)
        if session.state == "done":
            return session
        safety.wait_idle(timeout=1.0)
    return service.get_session(sid)


def test_a_session_runs_to_done_without_a_person(tmp_path: Path) -> None:
    service, demo = _service(tmp_path)
    safety = SafetyService(service)
    try:
        session, _ = service.create_session(SessionCreate(
            demonstration_id=demo, delta0=0.1, max_iterations=5,
            teacher=TeacherCreate(food="nuts")))
        teacher = session.teacher
        assert teacher is not None and teacher["food"] == "nuts"
        assert teacher["required_grams"] == pytest.approx(teacher["demonstration_grams"] / 2)
        done = _until_done(service, safety, session.id)
        assert done.state == "done" and done.iteration == 5
        assert {p.reason for p in done.history} <= {"simulated teacher", "simulation"}
        # Each answer is what the teacher says of that proposal, and says why.
        judge = ScoopTeacher.from_dict(teacher)
        for p in done.history:
            full = service.get_proposal(session.id, p.n)
            verdict = judge.judge(np.array(full.times), np.array(full.positions))
            assert p.label == verdict.success and f"{verdict.grams:.2f} g" in p.note
            if not p.label:
                assert p.failure_intervals  # where the demonstration was in the food
    finally:
        safety.close()


def test_a_stopped_server_leaves_nothing_unanswered(tmp_path: Path) -> None:
    service, demo = _service(tmp_path)
    service.on_proposal = None  # no checker: as if the server stopped at once
    session, _ = service.create_session(SessionCreate(demonstration_id=demo, max_iterations=3,
                                                      teacher=TeacherCreate()))
    assert service.get_session(session.id).current_proposal.safety == "checking"
    later = SafetyService(service)  # the next start
    try:
        assert later.resume() == 1
        assert _until_done(service, later, session.id).state == "done"
    finally:
        later.close()
    # Checked, then stopped before the teacher answered: the next start answers it.
    service.on_proposal = None
    second, _ = service.create_session(SessionCreate(demonstration_id=demo, max_iterations=2,
                                                     teacher=TeacherCreate()))
    service.record_safety(second.id, 0, True)
    assert service.get_session(second.id).history[0].label is None
    person, _ = service.create_session(SessionCreate(demonstration_id=demo, max_iterations=2))
    service.record_safety(person.id, 0, True)  # checked, waiting for a person: not ours
    assert service.unanswered_by_teacher() == [(second.id, 0)]
    again = SafetyService(service)
    try:
        assert again.resume() == 1
        done = _until_done(service, again, second.id)
        assert done.state == "done" and done.history[0].reason == "simulated teacher"
    finally:
        again.close()


def test_a_caretakers_answer_stands(tmp_path: Path) -> None:
    service, demo = _service(tmp_path)
    service.on_proposal = None
    session, _ = service.create_session(SessionCreate(
        demonstration_id=demo, max_iterations=1, safety_check="warn",
        teacher=TeacherCreate()))
    service.label(session.id, 0, LabelCreate(success=False, note="spilled on the table"))
    safety = SafetyService(service)
    try:
        safety.resume()
        assert safety.wait_idle(120)
        (first,) = service.get_session(session.id).history
        assert first.reason == "teacher" and first.note == "spilled on the table"
    finally:
        safety.close()


def test_a_demonstration_that_misses_the_food_is_refused(tmp_path: Path) -> None:
    service, demo = _service(tmp_path)
    with pytest.raises(TrajectoryError, match=r"scoops only 0\.00 g"):
        service.create_session(SessionCreate(demonstration_id=demo, teacher=TeacherCreate(
            frame=[0.1, 0.2, -0.5, 1.0, 0.0, 0.0, 0.0])))  # food half a metre below it
    with pytest.raises(ConflictError, match="safety_check"):
        service.create_session(SessionCreate(demonstration_id=demo, safety_check="off",
                                             teacher=TeacherCreate()))


