"""Schema migrations keep an existing store's data (a real SQLite file)."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlalchemy import LargeBinary, inspect, text

from forkful.errors import ForkfulError
from forkful.server.schemas.core import LabelCreate, SessionCreate
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.database import Database
from forkful.server.storage.migrations import (
    LATEST,
    MIGRATIONS,
    StoreUncompressed,
    current_version,
    migrate,
)
from forkful.server.storage.models import ARRAY_COLUMNS, Base
from forkful.teaching.worlds.synthetic import kinesthetic_demo


def _downgrade_to_v1(db: Database) -> None:
    """Make the store look like one written before schema version 2."""
    with db.engine.begin() as conn:
        conn.execute(text("DROP TABLE schema_version"))
        conn.execute(text("ALTER TABLE teaching_sessions DROP COLUMN safety_check"))
        conn.execute(text("ALTER TABLE proposals DROP COLUMN safety"))
        conn.execute(text("ALTER TABLE proposals DROP COLUMN safety_reason"))
        conn.execute(text("ALTER TABLE teaching_sessions DROP COLUMN model_note"))
        conn.execute(text("ALTER TABLE demonstrations DROP COLUMN time_origin"))
        conn.execute(text("ALTER TABLE teaching_sessions DROP COLUMN skill_id"))
        conn.execute(text("ALTER TABLE teaching_sessions DROP COLUMN teacher"))
        conn.execute(text("ALTER TABLE demonstrations DROP COLUMN combination"))
        conn.execute(text("ALTER TABLE labels DROP COLUMN grams"))
        conn.execute(text("DROP TABLE skill_roles"))
        conn.execute(text("DROP TABLE skill_versions"))
        conn.execute(text("DROP TABLE skills"))


def test_a_new_store_starts_at_the_latest_version(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'new.db'}")
    assert current_version(db.engine) is None
    assert db.create_all() == []
    assert current_version(db.engine) == LATEST
    assert db.create_all() == []  # idempotent


def test_a_version_1_store_is_migrated_with_its_sessions_and_labels(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'old.db'}")
    db.create_all()
    service = TeachingService(db)
    demo = service.add_demonstration(kinesthetic_demo(n=80, robot="pepper_left_arm", seed=1))
    # A version 1 store knew no simulation check: the session answers without one.
    session, _ = service.create_session(SessionCreate(demonstration_id=demo.id,
                                                      safety_check="off"))
    service.label(session.id, 0, LabelCreate(success=False, note="spilled"))
    _downgrade_to_v1(db)
    db.dispose()

    db = Database(f"sqlite:///{tmp_path / 'old.db'}")
    assert current_version(db.engine) == 1
    assert db.create_all() == [2, 3, 4, 5, 6, 7]
    columns = {c["name"] for c in inspect(db.engine).get_columns("proposals")}
    assert {"safety", "safety_reason"} <= columns
    s = TeachingService(db).get_session(session.id)
    assert s.iteration == 1 and s.history[0].note == "spilled"
    assert s.safety_check == "auto"  # old sessions get the default mode
    assert [p.safety for p in s.history] == ["skipped", "skipped"]  # never checked
    assert s.skill_id is None and s.teacher is None  # a person teaches, no skill yet
    assert s.history[0].grams is None  # a person answered: no teacher's grams
    assert {"skills", "skill_versions"} <= set(inspect(db.engine).get_table_names())
    assert migrate(db.engine) == []


def test_every_array_column_is_stored_uncompressed_on_postgresql() -> None:
    """A float64 array column (LargeBinary) added to a table is in ARRAY_COLUMNS, which
    migration 7 and a new store's tables keep uncompressed on PostgreSQL."""
    arrays = {(table.name, column.name) for table in Base.metadata.tables.values()
              for column in table.columns if isinstance(column.type, LargeBinary)}
    assert arrays == set(ARRAY_COLUMNS)
    assert {(s.table, s.column) for s in MIGRATIONS[7]
            if isinstance(s, StoreUncompressed)} == arrays


def test_a_store_from_a_newer_forkful_is_refused(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'future.db'}")
    db.create_all()
    with db.engine.begin() as conn:
        conn.execute(text("UPDATE schema_version SET version = :v"), {"v": LATEST + 1})
    with pytest.raises(ForkfulError, match="newer than this Forkful"):
        db.create_all()
