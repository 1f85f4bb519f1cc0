"""The simulation safety check's side of the store, mixed into :class:`TeachingService`.

A session's mode (``auto`` | ``warn`` | ``off``) can change while it runs. A check's
outcome is written to its proposal. In ``auto`` mode an unsafe proposal is then
labelled failure (``reason: simulation``) with intervals around each violation,
through the same label transaction a caretaker's answer takes. The methods use the
service's own store helpers (``_session_record``, ``_proposal_record``, ``label``...).
"""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np
from sqlalchemy import select, update

from forkful.errors import ConflictError
from forkful.server.schemas.core import LabelCreate, SessionPublic, SessionUpdate
from forkful.server.storage.models import (
    LabelRow,
    ProposalRow,
    SessionRow,
    decode_array,
    utcnow,
)
from forkful.teaching.trajectory import Source

#: Half-width [s] of the failure interval put around each simulated violation.
SIM_FAILURE_HALF_WIDTH_S = 0.5


class SafetyRecords:
    """Session mode changes, pending checks and their outcomes."""

    def update_session(self, session_id: int, body: SessionUpdate) -> SessionPublic:
        """Rename, or switch the safety check; a switch applies to the current proposal."""
        with self._lock(session_id), self.db.write_connection() as s:
            rec = self._session_record(s, session_id)
            changes: dict[str, Any] = {"updated_at": utcnow()}
            if body.name is not None:
                changes["name"] = body.name
            if body.safety_check is not None:
                changes["safety_check"] = body.safety_check
            s.execute(update(SessionRow).where(SessionRow.id == session_id)
                      .values(changes))
            current = self._session_view(s, rec).current_proposal
            recheck = (current is not None and body.safety_check not in (None, "off")
                       and current.safety == "skipped")
            if recheck:
                assert current is not None
                s.execute(update(ProposalRow).where(ProposalRow.session_id == session_id,
                                                    ProposalRow.n == current.n)
                          .values(safety="checking"))
        if recheck:
            assert current is not None
            self._announce(session_id, current.n, "checking")
        elif (body.safety_check == "auto" and current is not None
              and current.safety == "unsafe"):
            prop = self.get_proposal(session_id, current.n)
            self._fail_in_simulation(session_id, current.n, prop.safety_reason, [])
        view = self.get_session(session_id)
        self.broker.publish(session_id, "session",
                            {"session": view.model_dump(mode="json", exclude={"history"})})
        return view

    def pending_checks(self) -> list[tuple[int, int]]:
        """(session id, n) of every proposal still waiting for its safety check."""
        with self.db.read_connection() as s:
            return [(r.session_id, r.n) for r in s.execute(
                select(ProposalRow.session_id, ProposalRow.n)
                .where(ProposalRow.safety == "checking").order_by(ProposalRow.id))]

    def unanswered_by_teacher(self) -> list[tuple[int, int]]:
        """(session id, n) of checked, unlabelled proposals of sessions an automatic teacher
        answers that are not done: the checker stopped between the check and the answer."""
        with self.db.read_connection() as s:
            rows = s.execute(
                select(ProposalRow.session_id, ProposalRow.n, SessionRow.teacher)
                .join(SessionRow, SessionRow.id == ProposalRow.session_id)
                .outerjoin(LabelRow, LabelRow.proposal_id == ProposalRow.id)
                .where(SessionRow.state != "done", SessionRow.teacher.is_not(None),
                       LabelRow.id.is_(None),
                       ProposalRow.safety.in_(("safe", "unsafe", "skipped")))
                .order_by(ProposalRow.id)).all()
        # a session stored with JSON null passes IS NOT NULL, and reads back as None
        return [(r.session_id, r.n) for r in rows if r.teacher is not None]

    def check_input(self, session_id: int, n: int
                    ) -> tuple[str, np.ndarray, np.ndarray, np.ndarray | None]:
        """What the checker needs: robot model, times [s], the proposal's joint positions
        [rad], and the demonstration's when the arm itself made it (source kinesthetic:
        what it did is then the model's fault where the model disagrees)."""
        with self.db.read_connection() as s:
            rec = self._session_record(s, session_id)
            demo = self._demo_by_id(s, rec.demonstration_id)
            prop = self._proposal_record(s, session_id, n, with_samples=True)
            performed = demo.source == Source.KINESTHETIC
            return (rec.robot or "", demo.times,
                    decode_array(prop.positions, (demo.n, demo.dof)),
                    demo.positions if performed else None)

    def record_safety(self, session_id: int, n: int, safe: bool | None, reason: str = "",
                      violation_times: list[float] | None = None, model_note: str = "") -> None:
        """Store a check's outcome (None: skipped); ``auto`` mode labels unsafe as failure.

        ``violation_times`` [s, from the trajectory's start] become failure intervals,
        so the next proposal stays closer to the demonstration there.
        """
        state = "skipped" if safe is None else "safe" if safe else "unsafe"
        with self.db.write_connection() as s:
            rec = self._session_record(s, session_id)
            s.execute(update(ProposalRow).where(ProposalRow.session_id == session_id,
                                                ProposalRow.n == n,
                                                ProposalRow.safety == "checking")
                      .values(safety=state, safety_reason=reason))
            changes: dict[str, Any] = {"updated_at": utcnow()}  # watchers redraw on it
            if model_note and model_note != rec.model_note:
                changes["model_note"] = model_note  # said once, for the whole session
            s.execute(update(SessionRow).where(SessionRow.id == session_id).values(changes))
            self.broker.publish(session_id, "safety", {"n": n, "safety": state,
                                                       "reason": reason}, conn=s)
        if state == "unsafe" and rec.safety_check == "auto":
            self._fail_in_simulation(session_id, n, reason, violation_times or [])

    def _fail_in_simulation(self, session_id: int, n: int, reason: str,
                            violation_times: list[float]) -> None:
        demo = self.get_demonstration(self.get_session(session_id).demonstration_id)
        t0, t1 = demo.times[0], demo.times[-1]
        intervals = [[max(t0, t0 + t - SIM_FAILURE_HALF_WIDTH_S),
                      min(t1, t0 + t + SIM_FAILURE_HALF_WIDTH_S)] for t in violation_times]
        with contextlib.suppress(ConflictError):  # a caretaker said success first: it stands
            self.label(session_id, n, LabelCreate(success=False, note=reason,
                                                  failure_intervals=intervals or None),
                       reason="simulation")

