"""Persistent PSPS sessions: demonstrations, proposals and labels in the store.

Every state change is one database transaction. A label, the δ search state it
advances and the next proposal it causes are committed together, so a process killed
at any instant resumes at exactly the iteration it had reached. Labels for one
session are serialised (an in-process lock, plus ``BEGIN IMMEDIATE`` on SQLite or
``FOR UPDATE`` on PostgreSQL), so of many clients labelling the same proposal exactly
one label is recorded; the same answer again is a harmless replay, a different one a
conflict.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from datetime import UTC, datetime
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from robots.models.registry import load_robot, robot_names
from server.api.schemas import (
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
from server.errors import ConflictError, NotFoundError
from server.events import EventBroker
from server.storage.database import Database
from server.storage.models import (
    DemonstrationRow,
    LabelRow,
    ProposalRow,
    RobotRow,
    SessionRow,
    decode_array,
    encode_array,
    utcnow,
)
from server.teaching.costs import roughness
from server.teaching.psps import PSPS, DeltaSearch, propose
from server.teaching.trajectory import Trajectory


def _aware(dt: datetime) -> datetime:
    return dt if dt.tzinfo is not None else dt.replace(tzinfo=UTC)


class TeachingService:
    """The server's one way in and out of the store for teaching data."""

    def __init__(self, db: Database, broker: EventBroker | None = None) -> None:
        self.db = db
        self.broker = broker or EventBroker()
        self._locks: dict[int, threading.Lock] = {}
        self._locks_guard = threading.Lock()
        self._demos: OrderedDict[int, Trajectory] = OrderedDict()
        self._demos_guard = threading.Lock()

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
    def add_demonstration(self, traj: Trajectory) -> DemonstrationSummary:
        """Store a validated trajectory as a demonstration."""
        with self.db.write() as s:
            row = DemonstrationRow(
                name=traj.name, robot=traj.robot, source=traj.source.value, space=traj.space,
                joint_names=list(traj.names), n=traj.n, dof=traj.dof,
                times=encode_array(traj.times), positions=encode_array(traj.positions),
                roughness=roughness(traj.times, traj.positions))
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
            created_at=_aware(row.created_at), deleted=row.deleted_at is not None)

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
                                       positions=traj.positions.tolist())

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
                          space=row.space, name=row.name)
        with self._demos_guard:
            self._demos[row.id] = traj
            while len(self._demos) > 64:
                self._demos.popitem(last=False)
        return traj

    # -- sessions ---------------------------------------------------------------
    def create_session(self, body: SessionCreate) -> tuple[SessionPublic, ProposalPublic]:
        """A new session on a demonstration, with its first proposal (δ0) computed."""
        with self.db.write() as s:
            demo_row = self._demo_row(s, body.demonstration_id, allow_deleted=False)
            demo = self._trajectory(demo_row)
            search = DeltaSearch(body.delta0)
            run = PSPS(demo, body.delta0, body.endpoint_weight, body.failure_weight, search)
            row = SessionRow(demonstration_id=demo_row.id, name=body.name or demo_row.name,
                             delta0=body.delta0, max_iterations=body.max_iterations,
                             endpoint_weight=body.endpoint_weight,
                             failure_weight=body.failure_weight, search=search.to_dict())
            s.add(row)
            s.flush()
            first = self._add_proposal(s, row, demo, run, 0)
            return self._session_view(s, row), self._proposal_public(first, demo)

    @staticmethod
    def _add_proposal(s: Session, row: SessionRow, demo: Trajectory, run: PSPS,
                      n: int) -> ProposalRow:
        p = propose(demo, run.search.next_delta(), run.weights(), n)
        prop = ProposalRow(session_id=row.id, n=n, delta=p.delta, roughness=p.cost,
                           distance=p.distance, lam=float(p.trajectory.meta["lambda"]),
                           positions=encode_array(p.trajectory.positions))
        s.add(prop)
        s.flush()
        return prop

    def _session_row(self, s: Session, session_id: int, lock: bool = False) -> SessionRow:
        if lock:  # FOR UPDATE OF the session row alone (PostgreSQL); SQLite ignores it
            row = s.scalar(select(SessionRow).where(SessionRow.id == session_id)
                           .with_for_update(of=SessionRow))
        else:
            row = s.get(SessionRow, session_id)
        if row is None:
            raise NotFoundError(f"no teaching session {session_id}")
        return row

    def _summaries(self, s: Session, session_id: int) -> list[ProposalSummary]:
        rows = s.execute(
            select(ProposalRow.n, ProposalRow.delta, ProposalRow.roughness,
                   ProposalRow.distance, LabelRow.success, LabelRow.failure_intervals,
                   LabelRow.note, LabelRow.reason, LabelRow.created_at)
            .outerjoin(LabelRow, LabelRow.proposal_id == ProposalRow.id)
            .where(ProposalRow.session_id == session_id).order_by(ProposalRow.n)).all()
        return [ProposalSummary(
            n=r.n, delta=r.delta, roughness=r.roughness, distance=r.distance, label=r.success,
            failure_intervals=r.failure_intervals or [], note=r.note or "",
            reason=r.reason or "", labelled_at=_aware(r.created_at) if r.created_at else None)
            for r in rows]

    def _session_view(self, s: Session, row: SessionRow) -> SessionPublic:
        search = DeltaSearch.from_dict(row.search)
        history = self._summaries(s, row.id)
        current = next((p for p in history if p.label is None), None)
        wins = [p for p in history if p.label]
        best = min(wins, key=lambda p: p.roughness) if wins else None
        demo_rough = row.demonstration.roughness
        return SessionPublic(
            id=row.id, name=row.name, demonstration_id=row.demonstration_id,
            robot=row.demonstration.robot, state=row.state, iteration=search.iteration,
            max_iterations=row.max_iterations, delta0=row.delta0,
            delta_min=search.delta_min, delta_max=search.delta_max,
            best_proposal_id=best.n if best else None, demo_roughness=demo_rough,
            best_roughness=best.roughness if best else demo_rough,
            current_proposal=ProposalRef(n=current.n, delta=current.delta) if current else None,
            history=history, created_at=_aware(row.created_at),
            updated_at=_aware(row.updated_at))

    def list_sessions(self) -> list[SessionPublic]:
        with self.db.read() as s:
            rows = s.scalars(select(SessionRow).order_by(SessionRow.id.desc())).all()
            return [self._session_view(s, r) for r in rows]

    def get_session(self, session_id: int) -> SessionPublic:
        with self.db.read() as s:
            return self._session_view(s, self._session_row(s, session_id))

    # -- proposals --------------------------------------------------------------
    def list_proposals(self, session_id: int) -> list[ProposalSummary]:
        with self.db.read() as s:
            self._session_row(s, session_id)
            return self._summaries(s, session_id)

    def _proposal_row(self, s: Session, session_id: int, n: int) -> ProposalRow:
        row = s.scalar(select(ProposalRow).where(ProposalRow.session_id == session_id,
                                                 ProposalRow.n == n))
        if row is None:
            last = s.scalar(select(ProposalRow.n).where(ProposalRow.session_id == session_id)
                            .order_by(ProposalRow.n.desc()).limit(1))
            raise NotFoundError(f"session {session_id} has no proposal {n}; proposals are "
                                f"numbered 0..{last}")
        return row

    @staticmethod
    def _proposal_public(row: ProposalRow, demo: Trajectory) -> ProposalPublic:
        label = row.label
        return ProposalPublic(
            n=row.n, delta=row.delta, roughness=row.roughness, distance=row.distance,
            label=None if label is None else label.success,
            failure_intervals=[] if label is None else label.failure_intervals,
            note="" if label is None else label.note,
            reason="" if label is None else label.reason,
            labelled_at=None if label is None else _aware(label.created_at),
            joint_names=list(demo.names), times=demo.times.tolist(),
            positions=decode_array(row.positions, (demo.n, demo.dof)).tolist())

    def get_proposal(self, session_id: int, n: int) -> ProposalPublic:
        with self.db.read() as s:
            row = self._session_row(s, session_id)
            demo = self._trajectory(row.demonstration)
            return self._proposal_public(self._proposal_row(s, session_id, n), demo)

    def proposal_positions(self, session_id: int, n: int) -> np.ndarray:
        """A proposal's joint positions (n, dof) [rad]."""
        with self.db.read() as s:
            row = self._session_row(s, session_id)
            prop = self._proposal_row(s, session_id, n)
            return decode_array(prop.positions, (row.demonstration.n, row.demonstration.dof))

    # -- labels -----------------------------------------------------------------
    def _lock(self, session_id: int) -> threading.Lock:
        with self._locks_guard:
            return self._locks.setdefault(session_id, threading.Lock())

    def label(self, session_id: int, n: int, body: LabelCreate, token_id: int | None = None,
              reason: str = "teacher") -> LabelResult:
        """Record the teacher's answer for proposal ``n`` and compute what comes next."""
        intervals = [list(i) for i in body.failure_intervals or []] if not body.success else []
        with self._lock(session_id), self.db.write() as s:
            row = self._session_row(s, session_id, lock=True)
            prop = self._proposal_row(s, session_id, n)
            demo = self._trajectory(row.demonstration)
            if prop.label is not None:
                if prop.label.success != body.success:
                    said = "success" if prop.label.success else "failure"
                    raise ConflictError(f"proposal {n} of session {session_id} is already "
                                        f"labelled {said}; a label cannot be changed")
                return self._label_result(s, row, demo, n, replayed=True)
            search = DeltaSearch.from_dict(row.search)
            run = PSPS(demo, row.delta0, row.endpoint_weight, row.failure_weight, search)
            search.report(body.success, intervals)
            s.add(LabelRow(proposal_id=prop.id, success=body.success, failure_intervals=intervals,
                           note=body.note or "", reason=reason, token_id=token_id))
            row.search = search.to_dict()
            row.updated_at = utcnow()
            if search.iteration >= row.max_iterations:
                row.state = "done"
            else:
                self._add_proposal(s, row, demo, run, n + 1)
            s.flush()
            s.expire(prop)
            result = self._label_result(s, row, demo, n, replayed=False)
        self.broker.publish(session_id, "label", {
            "session": result.session.model_dump(mode="json", exclude={"history"}),
            "labelled": n, "success": body.success})
        return result

    def _label_result(self, s: Session, row: SessionRow, demo: Trajectory, n: int,
                      replayed: bool) -> LabelResult:
        nxt = s.scalar(select(ProposalRow).where(ProposalRow.session_id == row.id,
                                                 ProposalRow.n == n + 1))
        session = self._session_view(s, row)
        return LabelResult(done=nxt is None and session.state == "done", session=session,
                           next_proposal=None if nxt is None else self._proposal_public(nxt, demo),
                           replayed=replayed)

    # -- export -----------------------------------------------------------------
    def export(self, session_id: int) -> dict[str, Any]:
        """The best trajectory (or the demonstration, if nothing succeeded) and the history."""
        with self.db.read() as s:
            row = self._session_row(s, session_id)
            demo = self._trajectory(row.demonstration)
            session = self._session_view(s, row)
            if session.best_proposal_id is not None:
                best_row = self._proposal_row(s, session_id, session.best_proposal_id)
                best = demo.replace(
                    positions=decode_array(best_row.positions, (demo.n, demo.dof)),
                    name=f"{demo.name} (PSPS best, δ={best_row.delta:g})",
                    meta={"session": session_id, "proposal": best_row.n,
                          "delta": best_row.delta})
            else:
                best = demo
            return {"session": session.model_dump(mode="json", exclude={"history"}),
                    "best": best.to_dict(),
                    "best_is_demonstration": session.best_proposal_id is None,
                    "history": [p.model_dump(mode="json") for p in session.history]}
