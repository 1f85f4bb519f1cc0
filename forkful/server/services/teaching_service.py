"""Persistent PSPS sessions: demonstrations, proposals and labels in the store.

Every state change is one database transaction. A label, the δ search state it
advances and the next proposal it causes are committed together, so a process killed
at any instant resumes at exactly the iteration it had reached. Labels for one
session are serialised (an in-process lock, plus ``BEGIN IMMEDIATE`` on SQLite, and a
proposal's one label, a unique key, across processes), so of many clients labelling the
same proposal exactly one label is recorded; the same answer again is a harmless
replay, a different one a conflict.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from datetime import datetime
from types import SimpleNamespace
from typing import Any

import numpy as np
from sqlalchemy import Connection, bindparam, func, insert, select, true, update
from sqlalchemy.dialects.postgresql import aggregate_order_by
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from forkful.errors import ConflictError, NotFoundError
from forkful.robots.models.registry import load_robot, robot_names
from forkful.server.events.broker import EventBroker
from forkful.server.schemas.core import (
    DemonstrationPublic,
    DemonstrationSummary,
    LabelCreate,
    LabelResult,
    ProposalPublic,
    ProposalRef,
    ProposalSummary,
    RobotPublic,
    SessionCreate,
    SessionPublic,
)
from forkful.server.services.safety_records import SafetyRecords
from forkful.server.storage.database import Database
from forkful.server.storage.driver_statement import DriverStatement
from forkful.server.storage.models import (
    DemonstrationRow,
    LabelRow,
    ProposalRow,
    RobotRow,
    SessionRow,
    SkillRow,
    aware,
    decode_array,
    encode_array,
    utcnow,
)
from forkful.teaching.costs import roughness
from forkful.teaching.formats.dataset_export import Episode
from forkful.teaching.multi_demo import combine
from forkful.teaching.psps import PSPS, DeltaSearch, Proposal, propose
from forkful.teaching.robust_search import RobustDeltaSearch, search_from_dict
from forkful.teaching.task_frame import TaskFrame
from forkful.teaching.trajectory import Trajectory
from forkful.teaching.worlds.scoop_teacher import REQUIRED_SHARE, ScoopTeacher


def _initial_safety(mode: str) -> str:
    return "skipped" if mode == "off" else "checking"


@dataclass(frozen=True)
class LabelPlan:
    """A label computed and not yet written: its writes (each a statement and its
    parameters, named for it), the session it leaves, its event (and that event as a
    notification, when it fits in one), and the next proposal (None when done)."""

    session_id: int
    writes: list[tuple[Any, dict[str, Any]]]
    view: SessionPublic
    event: dict[str, Any]
    notice: tuple[str, str] | None
    nxt: Proposal | None
    safety: str

    def parameters(self) -> dict[str, Any]:
        """The parameters of the writes and of the notification, for the one statement
        that makes them all on PostgreSQL (``_WRITE_AND_NOTIFY``)."""
        assert self.notice is not None
        return {k: v for _, values in self.writes for k, v in values.items()} | {
            "notify_channel": self.notice[0], "notify_payload": self.notice[1]}


def _proposal_columns(with_samples: bool) -> list[Any]:
    """A proposal's columns and its label's."""
    return [ProposalRow.id, ProposalRow.n, ProposalRow.delta, ProposalRow.roughness,
            ProposalRow.distance, ProposalRow.lam, ProposalRow.safety,
            ProposalRow.safety_reason, LabelRow.success, LabelRow.failure_intervals,
            LabelRow.note, LabelRow.reason, LabelRow.created_at.label("labelled_at"),
            LabelRow.grams, *([ProposalRow.positions] if with_samples else [])]


def _proposal_by_n(with_samples: bool) -> Any:
    """A proposal of a session by its number (``session_id``, ``n``), with its label."""
    return (select(*_proposal_columns(with_samples))
            .outerjoin(LabelRow, LabelRow.proposal_id == ProposalRow.id)
            .where(ProposalRow.session_id == bindparam("session_id"),
                   ProposalRow.n == bindparam("n")))


def _with_proposal(session: Any, with_samples: bool) -> Any:
    """``session`` (a select of SessionRow's columns) joined to its proposal ``n`` and that
    proposal's label, which are NULL when it has none: one round trip for both. The
    proposal's columns are named ``p_<name>``."""
    columns = [c.label(f"p_{c.key}") for c in _proposal_columns(with_samples)]
    return (session.add_columns(*columns)
            .outerjoin(ProposalRow, (ProposalRow.session_id == SessionRow.id)
                       & (ProposalRow.n == bindparam("n")))
            .outerjoin(LabelRow, LabelRow.proposal_id == ProposalRow.id)
            .where(SessionRow.id == bindparam("session_id")))


def _proposal_part(row: Any) -> Any:
    """The proposal of a :func:`_with_proposal` row (None when the session has none by that
    number), with the names :func:`_proposal_by_n` gives."""
    if row.p_id is None:
        return None
    return SimpleNamespace(**{k[2:]: v for k, v in row._asdict().items() if k.startswith("p_")})


def _with_successes(statement: Any) -> Any:
    """PostgreSQL: ``statement`` (a :func:`_with_proposal` select) with the session's
    successes too, as three arrays in proposal order (``s_n``, ``s_delta``,
    ``s_roughness``; NULL when there are none): one round trip instead of two."""
    won, label = ProposalRow.__table__.alias("won"), LabelRow.__table__.alias("won_label")
    by_n = won.c.n
    arrays = (select(*[func.array_agg(aggregate_order_by(column, by_n)).label(f"s_{column.key}")
                       for column in (won.c.n, won.c.delta, won.c.roughness)])
              .join_from(won, label, label.c.proposal_id == won.c.id)
              .where(won.c.session_id == SessionRow.id, label.c.success.is_(True))
              .lateral("successes"))
    return statement.add_columns(*arrays.c).join(arrays, true())


def _successes_part(row: Any) -> list[SimpleNamespace]:
    """The successes of a :func:`_with_successes` row (``n``, ``delta``, ``roughness``),
    in proposal order."""
    if row.s_n is None:
        return []
    return [SimpleNamespace(n=n, delta=delta, roughness=rough)
            for n, delta, rough in zip(row.s_n, row.s_delta, row.s_roughness, strict=True)]


_PROPOSAL_COLUMNS = ("session_id", "n", "delta", "roughness", "distance", "lam", "positions",
                     "created_at", "safety", "safety_reason")


def _write_and_notify(insert_label: Any, advance: Any, with_proposal: bool) -> Any:
    """A label's writes and its event as one statement, on PostgreSQL in autocommit: the
    label and the session's search in data-modifying CTEs, then ``pg_notify`` (sent at
    that statement's commit) and, ``with_proposal``, the next proposal's insert."""
    label = insert_label.returning(LabelRow.id).cte("new_label")
    advanced = advance.returning(SessionRow.id).cte("advanced")
    notify = func.pg_notify(bindparam("notify_channel"), bindparam("notify_payload"))
    if not with_proposal:
        return select(notify).select_from(advanced).add_cte(label)
    notified = select(notify.label("sent")).select_from(advanced).cte("notified")
    table = ProposalRow.__table__
    values = select(*[bindparam(f"proposal_{c}", type_=table.c[c].type)
                      for c in _PROPOSAL_COLUMNS]).select_from(notified)
    return (insert(ProposalRow).from_select(list(_PROPOSAL_COLUMNS), values)
            .add_cte(label, advanced, notified))


def _connection(s: Session | Connection) -> Connection:
    """The Core connection of ``s``, an ORM session's or itself (a hot statement runs on
    its driver connection, in its transaction)."""
    return s.connection() if isinstance(s, Session) else s


class TeachingService(SafetyRecords):
    """The server's one way in and out of the store for teaching data."""

    def __init__(self, db: Database, broker: EventBroker | None = None) -> None:
        self.db = db
        self.broker = broker or EventBroker()
        self._locks: dict[int, threading.Lock] = {}
        self._locks_guard = threading.Lock()
        self._demos: OrderedDict[int, Trajectory] = OrderedDict()
        self._demos_guard = threading.Lock()
        #: Called with (session id, n) after a proposal to be safety-checked is stored.
        self.on_proposal: Callable[[int, int], None] | None = None

    # -- robots -----------------------------------------------------------------
    def seed_robots(self) -> None:
        """Write every registry robot into the store (idempotent)."""
        with self.db.write() as s:
            for name in robot_names():
                robot = load_robot(name)
                s.merge(RobotRow(
                    name=name, description=robot.spec.description,
                    joint_names=robot.joint_names, lower=robot.lower.tolist(),
                    upper=robot.upper.tolist(), velocity_limits=robot.velocity_limits.tolist(),
                    acceleration_limits=robot.acceleration_limits.tolist(),
                    tool_frame=robot.tool_frame))

    def list_robots(self) -> list[RobotPublic]:
        with self.db.read() as s:
            rows = s.scalars(select(RobotRow).order_by(RobotRow.name)).all()
            return [RobotPublic(name=r.name, description=r.description, dof=len(r.joint_names),
                                joint_names=r.joint_names, lower=r.lower, upper=r.upper,
                                velocity_limits=r.velocity_limits,
                                acceleration_limits=r.acceleration_limits,
                                tool_frame=r.tool_frame) for r in rows]

    # -- demonstrations ---------------------------------------------------------
    def add_demonstration(self, traj: Trajectory,
                          combination: dict[str, Any] | None = None) -> DemonstrationSummary:
        """Store a validated trajectory as a demonstration, its times starting at 0.

        Recordings carry the time they were made (ROS stamps are Unix times, 1.5e9 s),
        which says nothing of the motion and makes every plot read "1.54e+9": the first
        time is kept as ``time_origin`` instead."""
        origin = float(traj.times[0])
        traj.check_joint_limits()
        with self.db.write() as s:
            row = DemonstrationRow(
                name=traj.name, robot=traj.robot, source=traj.source.value, space=traj.space,
                joint_names=list(traj.names), n=traj.n, dof=traj.dof,
                times=encode_array(traj.times - origin), positions=encode_array(traj.positions),
                roughness=roughness(traj.times, traj.positions),
                time_origin=origin + float(traj.meta.get("time_origin", 0.0)),
                combination=combination)
            s.add(row)
            s.flush()
            return self._demo_summary(row)

    @staticmethod
    def _demo_summary(row: DemonstrationRow) -> DemonstrationSummary:
        times = decode_array(row.times, (row.n,))
        return DemonstrationSummary(
            id=row.id, name=row.name, robot=row.robot, source=row.source,
            joint_names=row.joint_names, n=row.n, dof=row.dof,
            duration=float(times[-1] - times[0]), roughness=row.roughness,
            time_origin=row.time_origin or 0.0,
            created_at=aware(row.created_at), deleted=row.deleted_at is not None,
            combination=None if row.combination is None else {
                k: v for k, v in row.combination.items() if k not in ("weights", "spread")})

    def list_demonstrations(self, include_deleted: bool = False) -> list[DemonstrationSummary]:
        with self.db.read() as s:
            query = select(DemonstrationRow).order_by(DemonstrationRow.id)
            if not include_deleted:
                query = query.where(DemonstrationRow.deleted_at.is_(None))
            return [self._demo_summary(r) for r in s.scalars(query)]

    def _demo_row(self, s: Session, demo_id: int, allow_deleted: bool = True) -> DemonstrationRow:
        row = s.get(DemonstrationRow, demo_id)
        if row is None or (row.deleted_at is not None and not allow_deleted):
            raise NotFoundError(f"no demonstration {demo_id}")
        return row

    def get_demonstration(self, demo_id: int) -> DemonstrationPublic:
        with self.db.read() as s:
            row = self._demo_row(s, demo_id)
            traj = self._trajectory(row)
            return DemonstrationPublic(**self._demo_summary(row).model_dump(),
                                       times=traj.times.tolist(),
                                       positions=traj.positions.tolist(),
                                       spread=None if row.combination is None
                                       else row.combination.get("spread"))

    def combine_demonstrations(self, ids: list[int], name: str = "") -> DemonstrationPublic:
        """One reference of several demonstrations of a task, stored as a new demonstration
        (source ``combined``) whose spread weights its sessions' distance
        (:mod:`forkful.teaching.multi_demo`); a misfit is flagged, not averaged in."""
        if len(set(ids)) != len(ids):
            raise ConflictError("each demonstration may be combined once; the list repeats one")
        with self.db.read() as s:
            rows = [self._demo_row(s, i, allow_deleted=False) for i in ids]
            demos = [self._trajectory(r) for r in rows]
        combined = combine(demos, name)
        flagged = [{"id": ids[i], "reason": why} for i, why in combined.flagged]
        combination = {"members": [ids[i] for i in combined.members], "flagged": flagged,
                       "distances": [round(d, 6) for d in combined.distances],
                       "spread_median": float(np.median(combined.spread)),
                       "spread_max": float(np.max(combined.spread)),
                       "weights": combined.weights.tolist(), "spread": combined.spread.tolist()}
        summary = self.add_demonstration(combined.reference, combination)
        return self.get_demonstration(summary.id)

    def delete_demonstration(self, demo_id: int) -> DemonstrationSummary:
        """Soft-delete: hidden from lists and new sessions; its sessions keep working."""
        with self.db.write() as s:
            row = self._demo_row(s, demo_id, allow_deleted=False)
            row.deleted_at = utcnow()
            return self._demo_summary(row)

    def _trajectory(self, row: DemonstrationRow) -> Trajectory:
        with self._demos_guard:
            cached = self._demos.get(row.id)
            if cached is not None:
                self._demos.move_to_end(row.id)
                return cached
        traj = Trajectory(times=decode_array(row.times, (row.n,)),
                          positions=decode_array(row.positions, (row.n, row.dof)),
                          names=tuple(row.joint_names), robot=row.robot, source=row.source,
                          space=row.space, name=row.name,
                          meta={} if row.combination is None else
                          {"weights": row.combination["weights"]})
        with self._demos_guard:
            self._demos[row.id] = traj
            while len(self._demos) > 64:
                self._demos.popitem(last=False)
        return traj

    # -- sessions ---------------------------------------------------------------
    # The session, proposal and label paths use Core queries: a label is the hot path,
    # and each ORM round-trip costs more than the query itself.
    _SESSION = (
        select(SessionRow.id, SessionRow.name, SessionRow.demonstration_id, SessionRow.delta0,
               SessionRow.max_iterations, SessionRow.endpoint_weight, SessionRow.failure_weight,
               SessionRow.state, SessionRow.search, SessionRow.safety_check,
               SessionRow.model_note, SessionRow.skill_id, SessionRow.teacher,
               SessionRow.created_at, SessionRow.updated_at,
               DemonstrationRow.robot, DemonstrationRow.roughness.label("demo_roughness"))
        .join(DemonstrationRow, DemonstrationRow.id == SessionRow.demonstration_id))
    # A label's statements, built once (building one costs more than running it).
    _SESSION_BY_ID = DriverStatement(  # (session_id)
        _SESSION.where(SessionRow.id == bindparam("session_id")))
    # The statements of a label and of its samples' read run on the driver (see
    # storage/driver_statement.py).
    _SESSION_AND_PROPOSAL = DriverStatement(  # (session_id, n)
        _with_proposal(_SESSION, with_samples=False))
    # On PostgreSQL a label reads the session's successes with them (an in-process
    # SQLite store has no round trip to save, and no arrays).
    _SESSION_PROPOSAL_AND_SUCCESSES = DriverStatement(  # (session_id, n)
        _with_successes(_with_proposal(_SESSION, with_samples=False)))
    _SAMPLES = DriverStatement(_with_proposal(  # (session_id, n); 80 kB: binary rows
        select(SessionRow.demonstration_id, SessionRow.created_at.label("session_created_at")),
        with_samples=True), binary=True)
    _PROPOSAL_BY_N = (_proposal_by_n(False), _proposal_by_n(True))  # by with_samples
    _SUCCESSES = DriverStatement(
        select(ProposalRow.n, ProposalRow.delta, ProposalRow.roughness)
        .join(LabelRow, LabelRow.proposal_id == ProposalRow.id)
        .where(ProposalRow.session_id == bindparam("session_id"), LabelRow.success.is_(True))
        .order_by(ProposalRow.n))
    # A session's history: read for the session, its proposals, and the tablet's labels.
    _HISTORY = DriverStatement(
        select(ProposalRow.n, ProposalRow.delta, ProposalRow.roughness,
               ProposalRow.distance, ProposalRow.safety, ProposalRow.safety_reason,
               LabelRow.success, LabelRow.failure_intervals,
               LabelRow.note, LabelRow.reason, LabelRow.created_at, LabelRow.grams)
        .outerjoin(LabelRow, LabelRow.proposal_id == ProposalRow.id)
        .where(ProposalRow.session_id == bindparam("session_id")).order_by(ProposalRow.n))
    _LABEL_OF = select(LabelRow.success).where(LabelRow.proposal_id == bindparam("proposal_id"))
    # A label's writes: its label, the session's search, the next proposal. Each value
    # is a parameter named for its statement (label_*, advance_*, proposal_*).
    _INSERT_LABEL = insert(LabelRow).values(**{c: bindparam(f"label_{c}") for c in (
        "proposal_id", "success", "failure_intervals", "note", "reason", "token_id",
        "created_at", "grams")})
    _ADVANCE = (update(SessionRow).where(SessionRow.id == bindparam("advance_id"))
                .values(**{c: bindparam(f"advance_{c}") for c in ("search", "updated_at",
                                                                   "state")}))
    _INSERT_PROPOSAL = insert(ProposalRow).values(
        **{c: bindparam(f"proposal_{c}") for c in _PROPOSAL_COLUMNS})
    # With replicas on PostgreSQL the three and the label's event are one statement (one
    # round trip), by data-modifying CTEs; by whether there is a next proposal.
    _WRITE_AND_NOTIFY = (  # by with_proposal
        DriverStatement(_write_and_notify(_INSERT_LABEL, _ADVANCE, with_proposal=False)),
        DriverStatement(_write_and_notify(_INSERT_LABEL, _ADVANCE, with_proposal=True)))

    def create_session(self, body: SessionCreate) -> tuple[SessionPublic, ProposalPublic]:
        """A new session on a demonstration, with its first proposal (δ0) computed."""
        with self.db.read() as s:
            demo_row = self._demo_row(s, body.demonstration_id, allow_deleted=False)
            demo, name = self._trajectory(demo_row), demo_row.name
            self._check_skill(s, body.skill_id, demo.robot)
        teacher = None if body.teacher is None else self._teacher(body, demo)
        search = (RobustDeltaSearch(body.delta0, label_error=body.label_error)
                  if body.search == "robust" else DeltaSearch(body.delta0))
        first = PSPS(demo, body.delta0, body.endpoint_weight, body.failure_weight,
                     search).current()
        with self.db.write() as s:
            self._demo_row(s, body.demonstration_id, allow_deleted=False)  # still there?
            session_id = s.execute(insert(SessionRow).values(
                demonstration_id=body.demonstration_id, name=body.name or name,
                delta0=body.delta0, max_iterations=body.max_iterations,
                endpoint_weight=body.endpoint_weight, failure_weight=body.failure_weight,
                state="active", search=search.to_dict(), safety_check=body.safety_check,
                skill_id=body.skill_id, teacher=teacher,
                created_at=utcnow(), updated_at=utcnow())).inserted_primary_key[0]
            safety = _initial_safety(body.safety_check)
            s.execute(insert(ProposalRow).values(**self._proposal_values(session_id, first,
                                                                          safety)))
            view = self._session_view(s, self._session_record(s, session_id))
        self._announce(session_id, first.n, safety)
        return view, self._proposal_from(first, demo, safety)

    @staticmethod
    def _check_skill(s: Session, skill_id: int | None, robot: str | None) -> None:
        """The skill a new session improves exists, and is ``robot``'s."""
        if skill_id is None:
            return
        skill = s.get(SkillRow, skill_id)
        if skill is None:
            raise NotFoundError(f"no skill {skill_id}")
        if skill.robot != robot:
            raise ConflictError(f"skill {skill_id} ({skill.name!r}) is for {skill.robot}; "
                                f"the demonstration is for {robot}")

    @staticmethod
    def _teacher(body: SessionCreate, demo: Trajectory) -> dict[str, Any]:
        """The automatic teacher's settings, calibrated on the demonstration."""
        assert body.teacher is not None
        if body.safety_check == "off":
            raise ConflictError("the automatic teacher judges after the simulation check; "
                                "choose safety_check auto or warn")
        if demo.robot is None or demo.space != "joint":
            raise ConflictError("the automatic teacher simulates a robot's joints; this "
                                "demonstration has no robot")
        frame_values = body.teacher.frame
        frame = (TaskFrame.from_list(frame_values) if frame_values is not None else
                 TaskFrame.of_joints(demo.robot, demo.positions))
        teacher = ScoopTeacher.calibrated(demo.robot, frame, demo.times, demo.positions,
                                          body.teacher.food,
                                          body.teacher.required_share or REQUIRED_SHARE)
        if body.teacher.required_grams is not None:
            teacher = replace(teacher, required_grams=body.teacher.required_grams)
        return teacher.to_dict()

    @staticmethod
    def _proposal_values(session_id: int, p: Proposal, safety: str) -> dict[str, Any]:
        return {"session_id": session_id, "n": p.n, "delta": p.delta, "roughness": p.cost,
                "distance": p.distance, "lam": float(p.trajectory.meta["lambda"]),
                "positions": encode_array(p.trajectory.positions), "created_at": utcnow(),
                "safety": safety, "safety_reason": ""}

    def _announce(self, session_id: int, n: int, safety: str) -> None:
        """Hand a new proposal to the safety checker (when it is to be checked)."""
        if safety == "checking" and self.on_proposal is not None:
            self.on_proposal(session_id, n)

    def _session_record(self, s: Session | Connection, session_id: int) -> Any:
        rec = self._SESSION_BY_ID.one_or_none(_connection(s), {"session_id": session_id})
        if rec is None:
            raise NotFoundError(f"no teaching session {session_id}")
        return rec

    def _summaries(self, s: Session | Connection, session_id: int) -> list[ProposalSummary]:
        return self.summaries_of(self._HISTORY.all(_connection(s), {"session_id": session_id}))

    @staticmethod
    def summaries_of(rows: Sequence[Any]) -> list[ProposalSummary]:
        """A session's history from its ``_HISTORY`` rows."""
        return [ProposalSummary.model_construct(
            n=r.n, delta=r.delta, roughness=r.roughness, distance=r.distance, label=r.success,
            failure_intervals=r.failure_intervals or [], note=r.note or "",
            reason=r.reason or "", labelled_at=aware(r.created_at) if r.created_at else None,
            safety=r.safety, safety_reason=r.safety_reason or "", grams=r.grams)
            for r in rows]

    def _session_view(self, s: Session | Connection, rec: Any) -> SessionPublic:
        history = self._summaries(s, rec.id)
        current = next((p for p in history if p.label is None), None)
        return self._view(rec, search_from_dict(rec.search), history,
                          [p for p in history if p.label], current)

    @staticmethod
    def _view(rec: Any, search: DeltaSearch, history: list[ProposalSummary],
              successes: Sequence[Any], current: Any) -> SessionPublic:
        """A session from its record and search, its ``successes`` (each with ``n``,
        ``delta`` and ``roughness``) and its ``current`` proposal (``n``, ``delta``,
        ``safety``; None when none waits), with ``history`` as given."""
        wins = [p for p in successes if search.keeps(p.delta)]
        best = min(wins, key=lambda p: p.roughness) if wins else None
        return SessionPublic.model_construct(
            id=rec.id, name=rec.name, demonstration_id=rec.demonstration_id, robot=rec.robot,
            state=rec.state, iteration=search.iteration, max_iterations=rec.max_iterations,
            delta0=rec.delta0, delta_min=search.delta_min, delta_max=search.delta_max,
            best_proposal_id=best.n if best else None, demo_roughness=rec.demo_roughness,
            best_roughness=best.roughness if best else rec.demo_roughness,
            current_proposal=(ProposalRef.model_construct(n=current.n, delta=current.delta,
                                                          safety=current.safety)
                              if current else None),
            safety_check=rec.safety_check, model_note=rec.model_note or "",
            skill_id=rec.skill_id, teacher=rec.teacher,
            search="robust" if isinstance(search, RobustDeltaSearch) else "algorithm1",
            confidence=search.confidence(), history=history,
            created_at=aware(rec.created_at),
            updated_at=aware(rec.updated_at))

    def list_sessions(self) -> list[SessionPublic]:
        with self.db.read() as s:
            recs = s.execute(self._SESSION.order_by(SessionRow.id.desc())).all()
            return [self._session_view(s, r) for r in recs]

    def get_session(self, session_id: int) -> SessionPublic:
        with self.db.read_connection() as s:  # (a page reads it at every event)
            return self._session_view(s, self._session_record(s, session_id))

    # -- proposals --------------------------------------------------------------
    def list_proposals(self, session_id: int) -> list[ProposalSummary]:
        with self.db.read() as s:
            self._session_record(s, session_id)
            return self._summaries(s, session_id)

    def history(self, session_id: int) -> list[ProposalSummary]:
        """The proposals of a session known to exist (a label's), in order: one read."""
        with self.db.read_connection() as s:
            return self._summaries(s, session_id)

    def _proposal_record(self, s: Session | Connection, session_id: int, n: int,
                         with_samples: bool = False) -> Any:
        rec = s.execute(self._PROPOSAL_BY_N[int(with_samples)],
                        {"session_id": session_id, "n": n}).one_or_none()
        if rec is None:
            raise self._no_proposal(s, session_id, n)
        return rec

    @staticmethod
    def _no_proposal(s: Session | Connection, session_id: int, n: int) -> NotFoundError:
        last = s.scalar(select(ProposalRow.n).where(ProposalRow.session_id == session_id)
                        .order_by(ProposalRow.n.desc()).limit(1))
        return NotFoundError(f"session {session_id} has no proposal {n}; proposals are "
                             f"numbered 0..{last}")

    @staticmethod
    def _proposal_public(rec: Any, demo: Trajectory, positions: np.ndarray,
                         arrays: bool = False) -> ProposalPublic:
        # Built without validation: the values come from the store or the solver, and
        # validating 10^4 floats per request would cost more than computing them.
        # ``arrays``: times and positions stay numpy arrays, for a caller that renders
        # them itself (samples_json); made lists, they cost more than the label.
        times, samples = ((demo.times, positions) if arrays
                          else (demo.times.tolist(), positions.tolist()))
        return ProposalPublic.model_construct(
            n=rec.n, delta=rec.delta, roughness=rec.roughness, distance=rec.distance,
            label=rec.success, failure_intervals=rec.failure_intervals or [],
            note=rec.note or "", reason=rec.reason or "",
            labelled_at=aware(rec.labelled_at) if rec.labelled_at else None,
            safety=rec.safety, safety_reason=rec.safety_reason or "", grams=rec.grams,
            joint_names=list(demo.names), times=times, positions=samples)

    @classmethod
    def _proposal_from(cls, p: Proposal, demo: Trajectory, safety: str,
                       arrays: bool = False) -> ProposalPublic:
        """A freshly computed (unlabelled) proposal, straight from the solver's arrays."""
        rec = SimpleNamespace(n=p.n, delta=p.delta, roughness=p.cost, distance=p.distance,
                              success=None, failure_intervals=[], note="", reason="",
                              labelled_at=None, safety=safety, safety_reason="", grams=None)
        return cls._proposal_public(rec, demo, p.trajectory.positions, arrays)

    def get_proposal(self, session_id: int, n: int, arrays: bool = False) -> ProposalPublic:
        """Proposal ``n``; ``arrays``: its samples as numpy arrays (see
        :meth:`_proposal_public`)."""
        with self.db.read() as s:
            rec = self._session_record(s, session_id)
            demo = self._demo_by_id(s, rec.demonstration_id)
            prop = self._proposal_record(s, session_id, n, with_samples=True)
            return self._proposal_public(prop, demo,
                                         decode_array(prop.positions, (demo.n, demo.dof)),
                                         arrays)

    def samples(self, session_id: int, n: int) -> tuple[ProposalPublic, datetime]:
        """Proposal ``n`` with its samples as arrays, and its session's creation time (what
        its samples' version is made of), in one query: the samples route, which a replica
        that did not compute the proposal answers from the store."""
        with self.db.read_connection() as s:
            rec = self._SAMPLES.one_or_none(s, {"session_id": session_id, "n": n})
            if rec is None:
                raise NotFoundError(f"no teaching session {session_id}")
            prop = _proposal_part(rec)
            if prop is None:
                raise self._no_proposal(s, session_id, n)
            return self.samples_of(rec, prop, self._demo_by_id(s, rec.demonstration_id))

    def samples_of(self, rec: Any, prop: Any, demo: Trajectory
                   ) -> tuple[ProposalPublic, datetime]:
        """:meth:`samples` from its ``_SAMPLES`` row ``rec``, its proposal and its demo."""
        return (self._proposal_public(prop, demo,
                                      decode_array(prop.positions, (demo.n, demo.dof)),
                                      arrays=True), aware(rec.session_created_at))

    def cached_demo(self, demo_id: int) -> Trajectory | None:
        """Demonstration ``demo_id`` if this process has it in memory, else None."""
        with self._demos_guard:
            return self._demos.get(demo_id)

    def _demo_by_id(self, s: Session | Connection, demo_id: int) -> Trajectory:
        cached = self.cached_demo(demo_id)
        if cached is not None:
            return cached
        with self.db.read() as orm:  # a cache miss: load it once through the ORM
            return self._trajectory(self._demo_row(orm, demo_id))

    # -- labels -----------------------------------------------------------------
    def _lock(self, session_id: int) -> threading.Lock:
        with self._locks_guard:
            return self._locks.setdefault(session_id, threading.Lock())

    def label(self, session_id: int, n: int, body: LabelCreate, token_id: int | None = None,
              reason: str = "teacher", grams: float | None = None) -> LabelResult:
        """Record the teacher's answer for proposal ``n`` and compute what comes next
        (``grams`` [g]: what the automatic teacher saw it keep). The session comes back
        without its history (``get_session`` has it), as the label route sends it.

        The next proposal is computed before the write transaction (under the session's
        own lock), so the store is held only for the inserts and the commit.
        """
        with self._lock(session_id):
            folded = not self.db.is_sqlite  # the successes come in the session's row
            with self.db.read_connection() as s:
                rec = (self._SESSION_PROPOSAL_AND_SUCCESSES if folded else
                       self._SESSION_AND_PROPOSAL).one_or_none(
                    s, {"session_id": session_id, "n": n})
                if rec is None:
                    raise NotFoundError(f"no teaching session {session_id}")
                prop = _proposal_part(rec)
                if prop is None:
                    if rec.state == "done":
                        raise ConflictError(f"session {session_id} is done: every label it "
                                            "asked for is in, so there is nothing to answer")
                    raise self._no_proposal(s, session_id, n)
                demo = self._demo_by_id(s, rec.demonstration_id)
                if prop.success is not None:
                    return self._replay(s, rec, demo, n, prop.success, body)
                successes = (_successes_part(rec) if folded else
                             self._SUCCESSES.all(s, {"session_id": session_id}))
                if self._still_checking(rec, prop, reason):
                    raise ConflictError(
                        f"proposal {n} is still being checked in simulation (safety: "
                        "checking); in the auto safety mode it can be answered once the "
                        "check is done")
                plan = self._label_plan(rec, prop, demo, successes, body, token_id, reason,
                                        grams)
            try:
                if plan.notice is not None:  # one statement, its own transaction
                    with self.db.statement_connection() as s:
                        self._WRITE_AND_NOTIFY[plan.nxt is not None].all(s, plan.parameters())
                else:  # SQLite (no data-modifying CTEs), or an event too big to notify
                    with self.db.write_connection() as s:
                        for statement, values in plan.writes:
                            s.execute(statement, values)
                        self.broker.publish(session_id, "label", plan.event, conn=s)
            except IntegrityError:
                # The proposal's one label is taken: another process labelled it since it
                # was read (its insert waited for that one's commit). Answered as a replay.
                with self.db.read_connection() as s:
                    again = s.scalar(self._LABEL_OF, {"proposal_id": prop.id})
                    if again is None:
                        raise
                    return self._replay(s, self._session_record(s, session_id), demo, n,
                                        again, body)
        return self._labelled(plan, demo)

    @staticmethod
    def _still_checking(rec: Any, prop: Any, reason: str) -> bool:
        """Whether the teacher answers a proposal the auto safety mode still checks."""
        return (reason == "teacher" and rec.safety_check == "auto"
                and prop.safety == "checking")

    def _label_plan(self, rec: Any, prop: Any, demo: Trajectory, successes: Sequence[Any],
                    body: LabelCreate, token_id: int | None, reason: str,
                    grams: float | None) -> LabelPlan:
        """What a label of the unlabelled proposal ``prop`` of session ``rec`` writes and
        answers: its PSPS step (the next proposal), the rows, the session and its event."""
        session_id, n = rec.id, prop.n
        intervals = [list(i) for i in body.failure_intervals or []] if not body.success else []
        search = search_from_dict(rec.search)
        run = PSPS(demo, rec.delta0, rec.endpoint_weight, rec.failure_weight, search,
                   demo_cost=rec.demo_roughness)
        search.report(body.success, intervals)
        done = search.iteration >= rec.max_iterations or search.converged
        nxt = None if done else propose(demo, search.next_delta(), run.weights(), n + 1,
                                        lam0=prop.lam)
        changes = {"search": search.to_dict(), "updated_at": utcnow(),
                   "state": "done" if done else "active"}
        safety = _initial_safety(rec.safety_check)
        writes = [  # (statement, its parameters)
            (self._INSERT_LABEL, {
                "label_proposal_id": prop.id, "label_success": body.success,
                "label_failure_intervals": intervals, "label_note": body.note or "",
                "label_reason": reason, "label_token_id": token_id,
                "label_created_at": utcnow(), "label_grams": grams}),
            (self._ADVANCE, {"advance_id": session_id,
                             **{f"advance_{k}": v for k, v in changes.items()}})]
        if nxt is not None:
            writes.append((self._INSERT_PROPOSAL, {
                f"proposal_{k}": v
                for k, v in self._proposal_values(session_id, nxt, safety).items()}))
        # The session as it now stands, without reading its history back: the label's
        # own proposal joins the successes, and the next one waits.
        view = self._view(  # the search as stored (and as every later read sees it)
            SimpleNamespace(**{**rec._asdict(), **changes}),
            search_from_dict(changes["search"]), [],
            [*successes, prop] if body.success else successes,
            None if nxt is None else SimpleNamespace(n=nxt.n, delta=nxt.delta,
                                                     safety=safety))
        # Heard with the commit (on every replica, in commit order).
        event = {"session": view.model_dump(mode="json", exclude={"history"}),
                 "labelled": n, "success": body.success}
        notice = None if self.db.is_sqlite else self.broker.notice(session_id, "label",
                                                                     event)
        return LabelPlan(session_id, writes, view, event, notice, nxt, safety)

    def _labelled(self, plan: LabelPlan, demo: Trajectory) -> LabelResult:
        """A written label's answer: the session, and the next proposal (its samples
        arrays: the label route renders them), handed to the safety check first."""
        nxt = plan.nxt
        if nxt is not None:
            self._announce(plan.session_id, nxt.n, plan.safety)
        return LabelResult.model_construct(
            done=nxt is None, session=plan.view, replayed=False,
            next_proposal=None if nxt is None else self._proposal_from(nxt, demo, plan.safety,
                                                                       arrays=True))

    def _replay(self, s: Session | Connection, rec: Any, demo: Trajectory, n: int, recorded: bool,
                body: LabelCreate) -> LabelResult:
        """The same answer again is answered as the first time; a different one is refused."""
        if recorded != body.success:
            said = "success" if recorded else "failure"
            raise ConflictError(f"proposal {n} of session {rec.id} is already labelled "
                                f"{said}; a label cannot be changed")
        view = self._session_view(s, rec)
        nxt = None
        if any(p.n == n + 1 for p in view.history):
            prop = self._proposal_record(s, rec.id, n + 1, with_samples=True)
            nxt = self._proposal_public(prop, demo,
                                        decode_array(prop.positions, (demo.n, demo.dof)),
                                        arrays=True)
        return LabelResult.model_construct(done=nxt is None and view.state == "done",
                                           session=view, next_proposal=nxt, replayed=True)

    # -- export -----------------------------------------------------------------
    def episodes(self, session_id: int) -> tuple[Trajectory, list[Episode]]:
        """The session's demonstration and every proposal with its label, as episodes."""
        with self.db.read() as s:
            rec = self._session_record(s, session_id)
            demo = self._demo_by_id(s, rec.demonstration_id)
            origin = self.get_demonstration(rec.demonstration_id).time_origin
            out = [Episode("demonstration", demo.times, demo.positions, session_id,
                           time_origin=origin)]
            for p in self._summaries(s, rec.id):
                prop = self._proposal_record(s, session_id, p.n, with_samples=True)
                out.append(Episode("proposal", demo.times,
                                   decode_array(prop.positions, (demo.n, demo.dof)),
                                   session_id, p.n, p.label, p.delta,
                                   [list(i) for i in p.failure_intervals], p.reason,
                                   time_origin=origin))
        return demo, out

    def export(self, session_id: int) -> dict[str, Any]:
        """The best trajectory (or the demonstration, if nothing succeeded) and the history."""
        with self.db.read() as s:
            rec = self._session_record(s, session_id)
            demo = self._demo_by_id(s, rec.demonstration_id)
            session = self._session_view(s, rec)
            if session.best_proposal_id is not None:
                prop = self._proposal_record(s, session_id, session.best_proposal_id,
                                             with_samples=True)
                best = demo.replace(
                    positions=decode_array(prop.positions, (demo.n, demo.dof)),
                    name=f"{demo.name} (PSPS best, δ={prop.delta:g})",
                    meta={"session": session_id, "proposal": prop.n, "delta": prop.delta})
            else:
                best = demo
            return {"session": session.model_dump(mode="json", exclude={"history"}),
                    "best": best.to_dict(),
                    "best_is_demonstration": session.best_proposal_id is None,
                    "history": [p.model_dump(mode="json") for p in session.history]}
