"""The database tables. Sample arrays are stored as little-endian float64 blobs.

Nothing is deleted: demonstrations are soft-deleted, labels are never updated (a
unique proposal id makes a second label impossible), and a session's δ search state
is rewritten only inside the transaction that adds the label causing it.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, ClassVar

import numpy as np
from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column


def utcnow() -> datetime:
    """Timezone-aware now [UTC]."""
    return datetime.now(UTC)


def aware(dt: datetime) -> datetime:
    """``dt`` as UTC-aware (SQLite hands stored times back naive)."""
    return dt if dt.tzinfo is not None else dt.replace(tzinfo=UTC)


#: The columns that hold float64 arrays (:func:`encode_array`). PostgreSQL stores them
#: out of line and uncompressed (migration 7): its default compression finds nothing to
#: take out of an 80 kB proposal, and spent 0.9 ms of the server's CPU trying, of the
#: 1.2 ms its insert cost (issue 33).
ARRAY_COLUMNS = (("demonstrations", "times"), ("demonstrations", "positions"),
                 ("proposals", "positions"), ("skill_versions", "times"),
                 ("skill_versions", "positions"))


def encode_array(a: np.ndarray) -> bytes:
    """float64 little-endian bytes of ``a`` (shape is kept in the row's own columns)."""
    return np.ascontiguousarray(a, dtype="<f8").tobytes()


def decode_array(blob: bytes, shape: tuple[int, ...]) -> np.ndarray:
    """Inverse of :func:`encode_array`."""
    return np.frombuffer(blob, dtype="<f8").reshape(shape).copy()


class Base(DeclarativeBase):
    type_annotation_map: ClassVar[dict[Any, Any]] = {dict[str, Any]: JSON, list[Any]: JSON}


class RobotRow(Base):
    __tablename__ = "robots"
    name: Mapped[str] = mapped_column(String(64), primary_key=True)
    description: Mapped[str] = mapped_column(Text, default="")
    joint_names: Mapped[list[Any]] = mapped_column(JSON)
    lower: Mapped[list[Any]] = mapped_column(JSON)
    upper: Mapped[list[Any]] = mapped_column(JSON)
    velocity_limits: Mapped[list[Any]] = mapped_column(JSON)
    acceleration_limits: Mapped[list[Any]] = mapped_column(JSON)
    tool_frame: Mapped[str] = mapped_column(String(64))


class DemonstrationRow(Base):
    __tablename__ = "demonstrations"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), default="")
    robot: Mapped[str | None] = mapped_column(String(64), nullable=True)
    source: Mapped[str] = mapped_column(String(32))
    space: Mapped[str] = mapped_column(String(16))
    joint_names: Mapped[list[Any]] = mapped_column(JSON)
    n: Mapped[int] = mapped_column(Integer)
    dof: Mapped[int] = mapped_column(Integer)
    # Sample blobs load only when read (the service caches decoded demonstrations).
    times: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    positions: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    roughness: Mapped[float] = mapped_column(Float)
    # The first sample's time as recorded [s] (a Unix time for ROS recordings); the
    # stored times start at 0 (schema version 3).
    time_origin: Mapped[float] = mapped_column(Float, default=0.0, server_default="0")
    # A reference combined from several demonstrations (schema version 5): the member
    # ids, the flagged ones with why, and the per-sample spread and distance weights.
    combination: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    deleted_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


class SessionRow(Base):
    __tablename__ = "teaching_sessions"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    demonstration_id: Mapped[int] = mapped_column(ForeignKey("demonstrations.id"))
    name: Mapped[str] = mapped_column(String(200), default="")
    delta0: Mapped[float] = mapped_column(Float)
    max_iterations: Mapped[int] = mapped_column(Integer)
    endpoint_weight: Mapped[float] = mapped_column(Float)
    failure_weight: Mapped[float] = mapped_column(Float)
    state: Mapped[str] = mapped_column(String(16), default="active")  # active | done
    search: Mapped[dict[str, Any]] = mapped_column(JSON)  # DeltaSearch.to_dict()
    # auto: simulation failures are labelled without asking; warn: shown, not labelled;
    # off: not checked. (Schema version 2, see migrations.py.)
    safety_check: Mapped[str] = mapped_column(String(8), default="auto",
                                              server_default="auto")
    # Said once: contacts the demonstration itself makes in simulation, a fault of the
    # model and not of the motion (schema version 3).
    model_note: Mapped[str] = mapped_column(Text, default="", server_default="")
    # The skill it improves, and the automatic teacher judging it in simulation (None:
    # a person answers) (schema version 4).
    skill_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    teacher: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class ProposalRow(Base):
    __tablename__ = "proposals"
    __table_args__ = (UniqueConstraint("session_id", "n", name="uq_proposal_session_n"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("teaching_sessions.id"), index=True)
    n: Mapped[int] = mapped_column(Integer)
    delta: Mapped[float] = mapped_column(Float)
    roughness: Mapped[float] = mapped_column(Float)
    distance: Mapped[float] = mapped_column(Float)
    lam: Mapped[float | None] = mapped_column(Float, nullable=True)
    positions: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    # checking -> safe | unsafe; skipped when the session does not check (or the row
    # predates the check). safety_reason is the caretaker's sentence for unsafe.
    safety: Mapped[str] = mapped_column(String(16), default="skipped",
                                        server_default="skipped")
    safety_reason: Mapped[str] = mapped_column(Text, default="", server_default="")


class LabelRow(Base):
    __tablename__ = "labels"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    proposal_id: Mapped[int] = mapped_column(ForeignKey("proposals.id"), unique=True)
    success: Mapped[bool] = mapped_column(Boolean)
    failure_intervals: Mapped[list[Any]] = mapped_column(JSON, default=list)
    note: Mapped[str] = mapped_column(Text, default="")
    reason: Mapped[str] = mapped_column(String(32), default="teacher")
    token_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    # [g] what the automatic teacher saw the proposal keep in the spoon (None: a person)
    grams: Mapped[float | None] = mapped_column(Float, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class SkillRow(Base):
    """A named task motion of one robot; ``current`` is the number of its version in use.

    ``kind`` and ``frame`` are the current version's, kept here for lists. ``log`` lists
    every promotion and rollback (who, when, from which version to which).
    """

    __tablename__ = "skills"
    __table_args__ = (UniqueConstraint("robot", "name", name="uq_skill_robot_name"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    robot: Mapped[str] = mapped_column(String(64))
    kind: Mapped[str] = mapped_column(String(8))  # joint | pose
    frame: Mapped[list[Any]] = mapped_column(JSON)
    current: Mapped[int] = mapped_column(Integer, default=1)
    source_skill_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    log: Mapped[list[Any]] = mapped_column(JSON, default=list)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class SkillRoleRow(Base):
    """One assignment of a skill to a robot's role (``scoop``, ``pickup``): the newest
    row of a (robot, role) is the skill its task uses, the older rows its history."""

    __tablename__ = "skill_roles"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    robot: Mapped[str] = mapped_column(String(64), index=True)
    role: Mapped[str] = mapped_column(String(32))
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id"), index=True)
    action: Mapped[str] = mapped_column(String(16))  # assign|promote|transfer|sample|adopt
    token_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class SkillVersionRow(Base):
    """One version of a skill: its samples and where they came from. Never changed.

    ``frame`` is the task frame the motion is relative to: the food, bowl or plate it
    acts on, ``[x, y, z, qw, qx, qy, qz]`` [m] in the robot's base frame. ``positions``
    are joints (n, dof) [rad] for a ``joint`` version, tool poses in the task frame
    (n, 7) ``[x, y, z, qw, qx, qy, qz]`` for a ``pose`` version; ``times`` start at 0.
    """

    __tablename__ = "skill_versions"
    __table_args__ = (UniqueConstraint("skill_id", "number", name="uq_skill_version"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id"), index=True)
    number: Mapped[int] = mapped_column(Integer)
    origin: Mapped[str] = mapped_column(String(16))  # demonstration|proposal|transfer|sample
    kind: Mapped[str] = mapped_column(String(8))  # joint | pose
    frame: Mapped[list[Any]] = mapped_column(JSON)
    demonstration_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    session_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    proposal_n: Mapped[int | None] = mapped_column(Integer, nullable=True)
    delta: Mapped[float | None] = mapped_column(Float, nullable=True)
    roughness: Mapped[float] = mapped_column(Float)
    baseline_roughness: Mapped[float] = mapped_column(Float)  # the demonstration's
    safety: Mapped[str] = mapped_column(String(16), default="unchecked")
    safety_reason: Mapped[str] = mapped_column(Text, default="")
    joint_names: Mapped[list[Any]] = mapped_column(JSON)
    n: Mapped[int] = mapped_column(Integer)
    width: Mapped[int] = mapped_column(Integer)
    times: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    positions: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    token_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    note: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class SchemaVersionRow(Base):
    """One row: the schema version the store is at (:mod:`forkful.server.storage.migrations`)."""

    __tablename__ = "schema_version"
    version: Mapped[int] = mapped_column(Integer, primary_key=True)


class TokenRow(Base):
    __tablename__ = "tokens"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    role: Mapped[str] = mapped_column(String(16))  # admin | labeler
    session_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    expires_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    note: Mapped[str] = mapped_column(String(200), default="")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    revoked_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


class EventPayloadRow(Base):
    """An event too large for one PostgreSQL ``NOTIFY`` (8000 bytes): the notification
    names this row instead (:mod:`forkful.server.events.postgres`); pruned after an hour."""

    __tablename__ = "event_payloads"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    body: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class JobRow(Base):
    """A piece of long work (a workspace map, a transfer) and what became of it.

    ``state`` goes queued → running → done | failed (running again on a retry);
    ``progress`` is the finished share [0, 1]; ``result`` is the job's JSON answer.
    Run in process (SQLite) or by ``forkful worker`` processes (PostgreSQL)."""

    __tablename__ = "jobs"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    kind: Mapped[str] = mapped_column(String(32), index=True)
    args: Mapped[dict[str, Any]] = mapped_column(JSON)
    state: Mapped[str] = mapped_column(String(16), default="queued", index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    message: Mapped[str] = mapped_column(Text, default="")
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    error: Mapped[str] = mapped_column(Text, default="")
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    worker: Mapped[str] = mapped_column(String(128), default="")  # host:pid of the attempt
    timeout_s: Mapped[float] = mapped_column(Float)
    token_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True),
                                                         nullable=True)


class StudioTicketRow(Base):
    """A one-time ticket the API gave a checked studio connection, for a studio running
    in its own process (:mod:`forkful.server.auth.studio_tickets`); used once, or void."""

    __tablename__ = "studio_tickets"
    ticket_hash: Mapped[str] = mapped_column(String(64), primary_key=True)
    token_id: Mapped[int | None] = mapped_column(Integer, nullable=True)  # None: view only
    expires_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), index=True)


class TaskRunRow(Base):
    """Which server process runs a task loop (``feeding``, ``plating``) and its last
    status, written by that process every half second and when the run ends
    (:mod:`forkful.server.services.run_board`); one row per loop, rewritten per run."""

    __tablename__ = "task_runs"
    channel: Mapped[str] = mapped_column(String(32), primary_key=True)
    owner: Mapped[str] = mapped_column(String(64), default="")  # the process's random id
    running: Mapped[bool] = mapped_column(Boolean, default=False)
    status: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    updated_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
