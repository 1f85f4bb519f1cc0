"""The automatic teacher: simulated food answers a session's proposals, unattended.

A session created with a ``teacher`` (``{"kind": "simulated food", ...}``) needs no
person. After each proposal's simulation check, the safety worker process weighs
what it scoops (:class:`forkful.teaching.worlds.scoop_teacher.ScoopTeacher`) and the
answer goes in through the same label transaction a caretaker's takes, with
``reason: simulated teacher``. That label makes the next proposal, which is checked
and judged in turn, until the session is done. An answer a caretaker gave first
stands.
"""

from __future__ import annotations

import contextlib
import logging
from concurrent.futures import Executor
from typing import Any

import numpy as np

from forkful.errors import ConflictError
from forkful.server.schemas.core import LabelCreate
from forkful.server.services.teaching_service import TeachingService
from forkful.teaching.worlds.scoop_teacher import ScoopTeacher

log = logging.getLogger(__name__)
REASON = "simulated teacher"


def judge(teacher: dict[str, Any], times: np.ndarray, positions: np.ndarray, safe: bool,
          unsafe_reason: str) -> dict[str, Any]:
    """One judgement (in the worker process): success, grams, note, failure intervals."""
    verdict = ScoopTeacher.from_dict(teacher).judge(times, positions, safe, unsafe_reason)
    return {"success": verdict.success, "grams": verdict.grams, "note": verdict.note,
            "failure_intervals": [list(i) for i in verdict.failure_intervals]}


class AutoTeacher:
    """Answers checked proposals of sessions that have an automatic teacher."""

    def __init__(self, service: TeachingService) -> None:
        self.service = service

    def answer(self, session_id: int, n: int, safe: bool | None, reason: str,
               worker: Executor) -> bool:
        """Label proposal ``n`` if its session has a teacher and nobody answered yet."""
        session = self.service.get_session(session_id)
        if session.teacher is None or session.state == "done":
            return False
        proposal = next((p for p in session.history if p.n == n), None)
        if proposal is None or proposal.label is not None:
            return False
        _, times, positions, _ = self.service.check_input(session_id, n)
        result = worker.submit(judge, session.teacher, times, positions, safe is not False,
                               reason).result()
        body = LabelCreate(success=result["success"], note=result["note"][:2000],
                           failure_intervals=result["failure_intervals"] or None)
        with contextlib.suppress(ConflictError):  # someone answered meanwhile: it stands
            self.service.label(session_id, n, body, reason=REASON,
                               grams=float(result["grams"]))
        return True

    def pending(self) -> list[tuple[int, int]]:
        """(session, n) of checked but unanswered proposals of taught-by-teacher sessions
        (left by a stopped server or worker)."""
        return self.service.unanswered_by_teacher()
