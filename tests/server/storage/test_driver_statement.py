"""DriverStatement: a hot statement run on PostgreSQL's driver answers what SQLAlchemy's
execution of the same statement answers, on SQLite and PostgreSQL, rows and errors."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from postgres_fixture import postgres_server
from sqlalchemy import text
from sqlalchemy.exc import DBAPIError, IntegrityError

from forkful.server.auth.tokens import Authenticator, create_token, hash_token
from forkful.server.schemas.core import LabelCreate, SessionCreate
from forkful.server.services.teaching_service import TeachingService, _successes_part
from forkful.server.storage.database import Database
from forkful.server.storage.driver_statement import DriverStatement
from forkful.server.storage.models import utcnow
from forkful.teaching.worlds.synthetic import kinesthetic_demo


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def taught(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
           ) -> Iterator[tuple[TeachingService, int, str]]:
    """A store with a session whose proposals 0 and 1 are labelled (a success, then a
    failure with an interval and a note) and 2 is not: its service, session and token."""
    if request.param == "sqlite":
        cm: Any = None
        url = f"sqlite:///{tmp_path_factory.mktemp('driver') / 'store.db'}"
    else:
        cm = postgres_server()
        url = cm.__enter__()
    db = Database(url)
    db.create_all()
    service = TeachingService(db)
    demo = service.add_demonstration(kinesthetic_demo(n=300, robot="pepper_left_arm"))
    session, _ = service.create_session(SessionCreate.model_validate(
        {"demonstration_id": demo.id, "delta0": 0.02, "max_iterations": 9,
         "safety_check": "off"}))
    service.label(session.id, 0, LabelCreate(success=True))
    service.label(session.id, 1, LabelCreate.model_validate(
        {"success": False, "failure_intervals": [[0.5, 1.0]], "note": "spilled"}))
    token, _ = create_token(db, "admin")
    yield service, session.id, token
    db.dispose()
    if cm is not None:
        cm.__exit__(None, None, None)


def _by_sqlalchemy(db: Database, statement: DriverStatement, params: dict) -> list[dict]:
    with db.read_connection() as conn:
        return [row._asdict() for row in conn.execute(statement.statement, params).all()]


def _by_driver(db: Database, statement: DriverStatement, params: dict) -> list[dict]:
    with db.read_connection() as conn:
        return [row._asdict() for row in statement.all(conn, params)]


def test_each_hot_read_answers_as_sqlalchemy_does(
        taught: tuple[TeachingService, int, str]) -> None:
    """Every column of every row alike (JSON, booleans, times, floats, bytes, NULLs), for
    found and missing keys, in text and in binary rows."""
    service, sid, token = taught
    db = service.db
    cases = [(TeachingService._SESSION_AND_PROPOSAL, {"session_id": sid, "n": n})
             for n in (0, 1, 2, 9)]
    cases += [(TeachingService._SAMPLES, {"session_id": sid, "n": n}) for n in (1, 2, 9)]
    cases += [(TeachingService._SESSION_AND_PROPOSAL, {"session_id": sid + 100, "n": 0}),
              (TeachingService._SUCCESSES, {"session_id": sid}),
              (TeachingService._HISTORY, {"session_id": sid}),
              (TeachingService._SESSION_BY_ID, {"session_id": sid}),
              (TeachingService._SESSION_BY_ID, {"session_id": sid + 100}),
              (TeachingService._HISTORY, {"session_id": sid + 100}),
              (Authenticator._BY_HASH, {"token_hash": hash_token(token)}),
              (Authenticator._BY_HASH, {"token_hash": hash_token("fk_unknown")})]
    if not db.is_sqlite:  # (arrays: PostgreSQL's label reads its successes with them)
        cases += [(TeachingService._SESSION_PROPOSAL_AND_SUCCESSES, {"session_id": s, "n": n})
                  for s, n in ((sid, 0), (sid, 2), (sid, 9), (sid + 100, 0))]
    for statement, params in cases:
        expected = _by_sqlalchemy(db, statement, params)
        for binary in (False, True):
            got = _by_driver(db, DriverStatement(statement.statement, binary=binary), params)
            assert got == expected, (statement.statement, params, binary)
    found = _by_driver(db, TeachingService._SESSION_AND_PROPOSAL, {"session_id": sid, "n": 1})
    assert found[0]["p_failure_intervals"] == [[0.5, 1.0]] and found[0]["p_success"] is False
    assert isinstance(found[0]["search"], dict)
    samples = _by_driver(db, TeachingService._SAMPLES, {"session_id": sid, "n": 2})
    assert isinstance(samples[0]["p_positions"], bytes) and samples[0]["p_success"] is None
    assert len(_by_driver(db, TeachingService._SUCCESSES, {"session_id": sid})) == 1


@pytest.mark.parametrize("taught", ["postgresql"], indirect=True)
def test_the_successes_read_with_the_session_are_the_successes_read_alone(
        taught: tuple[TeachingService, int, str]) -> None:
    """Two paths to one result: on PostgreSQL a label reads the session's successes in
    its session's row (three arrays); they are the rows the separate read gives, in
    order, with the same floats (and none for a session without one)."""
    service, sid, _ = taught
    db = service.db
    demo = service.add_demonstration(kinesthetic_demo(n=300, robot="pepper_left_arm"))
    other, _ = service.create_session(SessionCreate.model_validate(
        {"demonstration_id": demo.id, "delta0": 0.02, "max_iterations": 9,
         "safety_check": "off"}))
    for n, success in enumerate([True, False, True, True]):
        service.label(other.id, n, LabelCreate(success=success))
    fresh, _ = service.create_session(SessionCreate.model_validate(
        {"demonstration_id": demo.id, "delta0": 0.02, "safety_check": "off"}))
    for session_id, wins in ((other.id, [0, 2, 3]), (sid, [0]), (fresh.id, [])):
        with db.read_connection() as conn:
            row = TeachingService._SESSION_PROPOSAL_AND_SUCCESSES.first(
                conn, {"session_id": session_id, "n": 0})
            alone = TeachingService._SUCCESSES.all(conn, {"session_id": session_id})
        folded = [(p.n, p.delta, p.roughness) for p in _successes_part(row)]
        assert folded == [(p.n, p.delta, p.roughness) for p in alone]
        assert [n for n, _, _ in folded] == wins


def test_a_taken_unique_key_is_sqlalchemys_integrity_error(
        taught: tuple[TeachingService, int, str]) -> None:
    """The label route answers a racing labeller by SQLAlchemy's IntegrityError: the
    driver's error arrives as that, and the transaction it was in rolls back."""
    service, sid, _ = taught
    db = service.db
    with db.read_connection() as conn:
        proposal_id = TeachingService._SESSION_AND_PROPOSAL.first(
            conn, {"session_id": sid, "n": 0}).p_id
    insert = DriverStatement(TeachingService._INSERT_LABEL)
    values = {"label_proposal_id": proposal_id, "label_success": False,
              "label_failure_intervals": [], "label_note": "", "label_reason": "teacher",
              "label_token_id": None, "label_created_at": utcnow(), "label_grams": None}
    with pytest.raises(IntegrityError), db.write_connection() as conn:
        insert.all(conn, values)
    with db.read_connection() as conn:
        assert conn.execute(text(  # (other tests label other sessions of this store)
            "SELECT count(*) FROM labels JOIN proposals ON proposals.id = labels.proposal_id "
            "WHERE proposals.session_id = :sid"), {"sid": sid}).scalar() == 2


@pytest.mark.parametrize("taught", ["postgresql"], indirect=True)  # a server to drop it
def test_a_lost_connection_is_an_error_and_the_next_read_works(
        taught: tuple[TeachingService, int, str]) -> None:
    """A connection the server dropped fails as SQLAlchemy's DBAPIError, and the pool
    hands the next read a working one."""
    service, sid, _ = taught
    db = service.db
    params = {"session_id": sid, "n": 0}
    with db.read_connection() as conn:
        pid = conn.execute(text("SELECT pg_backend_pid()")).scalar()
        with db.read_connection() as other:
            other.execute(text("SELECT pg_terminate_backend(:pid)"), {"pid": pid})
        with pytest.raises(DBAPIError):
            TeachingService._SESSION_AND_PROPOSAL.all(conn, params)
    for _ in range(3):  # whichever pooled connection comes next
        assert len(_by_driver(db, TeachingService._SESSION_AND_PROPOSAL, params)) == 1
