"""Versioned schema migrations, so an existing store keeps its data across upgrades.

``create_all`` makes missing tables but never changes an existing one, so every
change to a table is a numbered migration here. A store records its version in the
``schema_version`` table; a store from before that table existed is version 1.
A new store is created at the latest version directly.

Each migration adds columns (with server defaults), which SQLite and PostgreSQL both do
in place, or changes how PostgreSQL stores a column. Each step is skipped if it is
already done or repeats harmlessly, so a migration interrupted half-way is simply run
again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from sqlalchemy import Engine, delete, insert, inspect, select, text

from forkful.errors import ForkfulError
from forkful.server.storage.models import ARRAY_COLUMNS, Base, SchemaVersionRow


@dataclass(frozen=True)
class AddColumn:
    """Add a column unless the table has it. A new store's tables have it already."""

    table: str
    column: str
    ddl: str  # the column's type and default, in SQL both databases accept
    on_new_store: ClassVar[bool] = False  # create_all made the column

    def apply(self, engine: Engine) -> None:
        if self.column not in {c["name"] for c in inspect(engine).get_columns(self.table)}:
            with engine.begin() as conn:
                conn.execute(text(f"ALTER TABLE {self.table} ADD COLUMN "
                                  f"{self.column} {self.ddl}"))


@dataclass(frozen=True)
class StoreUncompressed:
    """On PostgreSQL, keep a column's values out of line and uncompressed (``STORAGE
    EXTERNAL``); rows written from then on are stored so. SQLite has no such setting."""

    table: str
    column: str
    on_new_store: ClassVar[bool] = True  # create_all cannot say how a column is stored

    def apply(self, engine: Engine) -> None:
        if engine.dialect.name == "postgresql":
            with engine.begin() as conn:
                conn.execute(text(f"ALTER TABLE {self.table} ALTER COLUMN {self.column} "
                                  "SET STORAGE EXTERNAL"))


#: version -> the steps that bring version - 1 to it.
MIGRATIONS: dict[int, list[AddColumn | StoreUncompressed]] = {
    2: [  # simulation safety check of every proposal (issue 4)
        AddColumn("teaching_sessions", "safety_check", "VARCHAR(8) NOT NULL DEFAULT 'auto'"),
        AddColumn("proposals", "safety", "VARCHAR(16) NOT NULL DEFAULT 'skipped'"),
        AddColumn("proposals", "safety_reason", "TEXT NOT NULL DEFAULT ''"),
    ],
    3: [  # real recordings (issue 13): the demonstration's own contacts, its time origin
        AddColumn("teaching_sessions", "model_note", "TEXT NOT NULL DEFAULT ''"),
        AddColumn("demonstrations", "time_origin", "FLOAT NOT NULL DEFAULT 0"),
    ],
    4: [  # skills (issue 14): a session improves a skill; an automatic teacher judges it
        AddColumn("teaching_sessions", "skill_id", "INTEGER"),
        AddColumn("teaching_sessions", "teacher", "JSON"),
    ],
    5: [  # several demonstrations of one task (issue 19): the combined reference's members
        AddColumn("demonstrations", "combination", "JSON"),
    ],
    6: [  # a teacher that judges the task (issue 30): the grams each proposal kept
        AddColumn("labels", "grams", "FLOAT"),
    ],
    7: [StoreUncompressed(table, column) for table, column in ARRAY_COLUMNS],  # issue 33
}
LATEST = max(MIGRATIONS)


def current_version(engine: Engine) -> int | None:
    """The store's schema version; None for an empty database."""
    tables = set(inspect(engine).get_table_names())
    if "teaching_sessions" not in tables:
        return None
    if "schema_version" not in tables:
        return 1
    with engine.connect() as conn:
        version = conn.scalar(select(SchemaVersionRow.version))
    return 1 if version is None else int(version)


def _stamp(engine: Engine, version: int) -> None:
    with engine.begin() as conn:
        conn.execute(delete(SchemaVersionRow))
        conn.execute(insert(SchemaVersionRow).values(version=version))


def migrate(engine: Engine) -> list[int]:
    """Bring the store to :data:`LATEST`; returns the migrations applied (oldest first)."""
    version = current_version(engine)
    Base.metadata.create_all(engine)  # any missing tables, schema_version included
    if version is None:
        for steps in MIGRATIONS.values():  # a new store's tables as the latest version has them
            for step in steps:
                if step.on_new_store:
                    step.apply(engine)
        _stamp(engine, LATEST)
        return []
    if version > LATEST:
        raise ForkfulError(f"the store is at schema version {version}, newer than this "
                           f"Forkful ({LATEST}); upgrade Forkful to open it")
    applied = []
    for target in range(version + 1, LATEST + 1):
        for step in MIGRATIONS[target]:
            step.apply(engine)
        _stamp(engine, target)
        applied.append(target)
    return applied
