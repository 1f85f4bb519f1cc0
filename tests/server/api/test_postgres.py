"""The same server on PostgreSQL (the compose deployment), through the same SQLAlchemy code."""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from postgres_fixture import postgres_server
from server_process import LiveServer, label

from forkful.server.storage.models import ARRAY_COLUMNS


@pytest.fixture(scope="module")
def pg_url() -> Iterator[str]:
    try:
        with postgres_server() as url:
            yield url
    except RuntimeError as exc:
        pytest.skip(f"PostgreSQL could not be started here: {exc}")


@pytest.fixture(scope="module")
def pg_server(pg_url: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    # One server on PostgreSQL running its own checks (the replicas test adds a worker).
    live = LiveServer(tmp_path_factory.mktemp("pg-data"), database_url=pg_url,
                      env={"FORKFUL_JOBS": "in-process"}).start()
    yield live
    live.stop()


def test_health_and_seed_on_postgres(pg_server: LiveServer) -> None:
    c = pg_server.client()
    assert c.get("/api/health").json()["database"] == "postgresql"
    assert not (pg_server.data_dir / "forkful.db").exists()
    assert len(c.get("/api/robots").json()) == 5
    assert c.get("/api/sessions").json()[0]["current_proposal"]["delta"] == 0.1


def test_pepper_run_and_concurrent_labels_on_postgres(pg_server: LiveServer) -> None:
    admin = pg_server.admin()
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    sid = admin.post("/api/sessions", json={"demonstration_id": demo, "delta0": 0.1,
                                            "max_iterations": 6}).json()["id"]

    def one(i: int) -> tuple[int, bool]:
        with pg_server.admin() as c:
            r = label(c, sid, 0, {"success": True})
            return r.status_code, r.json()["replayed"]

    with ThreadPoolExecutor(20) as pool:
        results = list(pool.map(one, range(20)))
    assert [r for r in results if r == (200, False)] == [(200, False)]
    assert all(code == 200 for code, _ in results)
    deltas = [0.1]
    for _ in range(5):
        cur = admin.get(f"/api/sessions/{sid}").json()["current_proposal"]
        deltas.append(cur["delta"])
        label(admin, sid, cur['n'], {"success": cur["delta"] <= 0.155})
    state = admin.get(f"/api/sessions/{sid}").json()
    assert deltas == [0.1, 0.2, 0.15, 0.175, 0.1625, 0.15625]
    assert (state["delta_min"], state["delta_max"], state["state"]) == (0.15, 0.15625, "done")


def test_kill9_resumes_on_postgres(pg_server: LiveServer) -> None:
    admin = pg_server.admin()
    sid = pg_server.client().get("/api/sessions").json()[-1]["id"]
    before = admin.get(f"/api/sessions/{sid}").json()
    n = before["current_proposal"]["n"]
    assert label(admin, sid, n, {"success": True}).status_code == 200
    pg_server.kill9()
    pg_server.start()
    after = pg_server.client().get(f"/api/sessions/{sid}").json()
    assert after["iteration"] == before["iteration"] + 1
    assert after["history"][n]["label"] is True


def test_a_version_1_store_migrates_on_postgres(pg_url: str) -> None:
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    from forkful.server.storage.database import Database
    from forkful.server.storage.migrations import current_version

    admin = create_engine(pg_url.replace("postgresql://", "postgresql+psycopg://", 1),
                          isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text("CREATE DATABASE forkful_migration"))
    admin.dispose()
    db = Database(make_url(pg_url).set(database="forkful_migration").render_as_string(False))
    db.create_all()
    with db.engine.begin() as conn:
        conn.execute(text("DROP TABLE schema_version"))
        for table, column in (("teaching_sessions", "safety_check"), ("proposals", "safety"),
                              ("proposals", "safety_reason"), ("teaching_sessions", "model_note"),
                              ("demonstrations", "time_origin"),
                              ("teaching_sessions", "skill_id"),
                              ("teaching_sessions", "teacher"),
                              ("demonstrations", "combination"), ("labels", "grams")):
            conn.execute(text(f"ALTER TABLE {table} DROP COLUMN {column}"))
        conn.execute(text("DROP TABLE skill_roles"))
        conn.execute(text("DROP TABLE skill_versions"))
        conn.execute(text("DROP TABLE skills"))
    old = [(table, column) for table, column in ARRAY_COLUMNS if not table.startswith("skill")]
    with db.engine.begin() as conn:  # as version 1 stored its arrays: compressible
        for table, column in old:
            conn.execute(text(f"ALTER TABLE {table} ALTER COLUMN {column} SET STORAGE EXTENDED"))
    assert _array_storage(db, old) == {"x"}
    assert current_version(db.engine) == 1
    assert db.create_all() == [2, 3, 4, 5, 6, 7]
    assert current_version(db.engine) == 7
    assert _array_storage(db) == {"e"}  # out of line, never compressed
    db.dispose()


def _array_storage(db: Any, columns: Any = ARRAY_COLUMNS) -> set[str]:
    """How PostgreSQL stores the float64 array columns (pg_attribute.attstorage: ``e``
    external and uncompressed, ``x`` extended, compressed when it can be)."""
    from sqlalchemy import text

    with db.engine.connect() as conn:
        return {conn.execute(text(
            "SELECT attstorage FROM pg_attribute WHERE attrelid = CAST(:t AS regclass) "
            "AND attname = :c"), {"t": table, "c": column}).scalar_one()
            for table, column in columns}


def test_a_new_store_keeps_its_arrays_uncompressed_on_postgres(pg_server: LiveServer) -> None:
    """The server's own store, made new at the latest version, stores a proposal's and a
    demonstration's arrays out of line and uncompressed."""
    from forkful.server.storage.database import Database

    assert pg_server.database_url is not None
    db = Database(pg_server.database_url)
    try:
        assert _array_storage(db) == {"e"}
    finally:
        db.dispose()


def _taught(live: LiveServer, file: Path, answers: list[dict[str, Any]]) -> list[Any]:
    """A real recording taught by ``answers``: each label's reply (the parts without a
    timestamp) and the next proposal's samples, fetched as a tablet does."""
    admin = live.admin()
    demo = admin.post("/api/demonstrations",
                      files={"file": (file.name, file.read_bytes())},
                      data={"format": "text", "robot": "niryo_one",
                            "source": "kinesthetic"}).json()
    sid = admin.post("/api/sessions", json={"demonstration_id": demo["id"], "delta0": 0.05,
                                            "max_iterations": len(answers),
                                            "safety_check": "off"}).json()["id"]
    out: list[Any] = []
    for n, answer in enumerate(answers):
        reply = admin.post(f"/api/sessions/{sid}/proposals/{n}/label", json=answer)
        assert reply.status_code == 200, reply.text
        body = reply.json()
        nxt = body["next_proposal"]
        out.append((body["done"], body["session"]["iteration"], body["session"]["state"],
                    None if nxt is None else {k: nxt[k] for k in ("n", "delta", "roughness",
                                                                 "distance", "safety")}))
        if nxt is not None:
            samples = live.client().get(nxt["samples_url"])
            assert samples.status_code == 200
            out.append(samples.json())
    return out


def test_a_real_recording_is_taught_alike_on_postgres_and_sqlite(
        pg_server: LiveServer, server: LiveServer, shared_data: Path) -> None:
    """Two paths to one result, on a recording the Niryo One made: the same answers give
    the same proposals and the same samples on PostgreSQL (whose label statements run on
    the driver, the samples as binary rows) as on SQLite (through SQLAlchemy)."""
    file = shared_data / "demonstrations" / "niryo_one" / "scoop_yogurt.txt"
    answers: list[dict[str, Any]] = [
        {"success": True}, {"success": True},
        {"success": False, "failure_intervals": [[1.0, 2.5]], "note": "spilled"},
        {"success": True}, {"success": False}]
    on_postgres = _taught(pg_server, file, answers)
    assert on_postgres == _taught(server, file, answers)
    samples = on_postgres[1]
    assert len(samples["times"]) == len(samples["positions"]) > 100
    assert len(samples["joint_names"]) == 6 and on_postgres[-1][0] is True
