"""Check every new proposal in simulation before anyone is asked to watch it.

A proposal is stored as ``checking``; this service runs
:class:`forkful.robots.simulation.safety.SafetyChecker` on it and records ``safe`` or
``unsafe`` with the reason. In a session's ``auto`` mode an unsafe proposal is then
labelled failure with ``reason: simulation`` and the δ search moves on, which makes
the next proposal, which is checked in turn.

The checks run in a separate worker process, at a lower CPU priority. A check is
10–40 ms of PyBullet work that holds the GIL; in the server's process it would stall
every request behind it, and at the same priority it would take CPU from them. One
dispatcher thread hands the checks to the worker one at a time, in the order the
proposals were made. Proposals still ``checking`` when the server stopped
are checked again at the next start.
"""

from __future__ import annotations

import hashlib
import logging
import multiprocessing
import os
import queue
import threading
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import numpy as np

from forkful.processes import die_with_parent
from forkful.robots.simulation.safety_rules import Allowance, SafetyConfig, model_note
from forkful.server.services.auto_teacher import AutoTeacher
from forkful.server.services.teaching_service import TeachingService

if TYPE_CHECKING:  # PyBullet loads in the process that checks (the worker), not the API
    from forkful.robots.simulation.safety import SafetyChecker

log = logging.getLogger(__name__)

WORKER_NICENESS = 10  # added to the worker process's nice value
_CHECKERS: dict[tuple[str, SafetyConfig], SafetyChecker] = {}
_ALLOWANCES: dict[tuple[str, SafetyConfig, bytes], Allowance] = {}


def check_trajectory(model: str, times: np.ndarray, positions: np.ndarray,
                     config: SafetyConfig, demonstration: np.ndarray | None = None
                     ) -> dict[str, Any]:
    """One check (in the worker process); checkers are kept per robot model.

    A ``demonstration`` (n, dof) [rad] is given when the arm itself made it
    (kinesthetic): its contacts and peak speeds are then the model's fault where they
    break it, named once (``model_note``) and not held against the proposal
    (:class:`Allowance`). A demonstration of unknown origin is allowed nothing."""
    from forkful.robots.simulation.safety import SafetyChecker

    key = (model, config)
    if key not in _CHECKERS:
        _CHECKERS[key] = SafetyChecker(model, config)
    checker = _CHECKERS[key]
    allowance = Allowance()
    if demonstration is not None:
        demo = np.ascontiguousarray(demonstration, dtype=float)
        demo_key = (model, config, hashlib.sha256(demo.tobytes() + times.tobytes()).digest())
        if demo_key not in _ALLOWANCES:
            if len(_ALLOWANCES) >= 256:  # one per demonstration being taught
                _ALLOWANCES.clear()
            _ALLOWANCES[demo_key] = checker.allowance(times, demo)
        allowance = _ALLOWANCES[demo_key]
    report = checker.check(times, positions, allowance)
    return {"safe": report.ok, "reason": report.reason, "seconds": report.seconds,
            "violations": [asdict(v) for v in report.violations],
            "model_note": model_note(allowance, checker.model.joint_names, checker.limits())}


def own_failure_note(reason: str) -> str:
    """What to say of a demonstration that fails the check itself (``reason``)."""
    return (f"the demonstration itself fails the simulation check: {reason}. If the arm "
            "performed it (moved by hand), upload it with source=kinesthetic: what the arm "
            "did is then the model's fault and not held against the proposals")


def _start_worker(parent_pid: int) -> None:
    """In the worker: end with the server, and yield the CPU to it (a label reply must
    not wait for a check)."""
    die_with_parent(parent_pid)
    os.nice(WORKER_NICENESS)


class SafetyService:
    """Queue of proposals to check, and the worker process that checks them."""

    def __init__(self, service: TeachingService, config: SafetyConfig | None = None,
                 executor: Executor | None = None) -> None:
        self.service, self.config = service, config or SafetyConfig()
        self._executor = executor
        self._queue: queue.Queue[tuple[int, int, bool] | None] = queue.Queue()
        self._thread: threading.Thread | None = None
        self._guard = threading.Lock()
        self._idle = threading.Condition(self._guard)
        self._outstanding = 0
        self.checked = 0
        self.teacher = AutoTeacher(service)
        service.on_proposal = self.submit

    def submit(self, session_id: int, n: int, answer_only: bool = False) -> None:
        """Check proposal ``n`` of a session (soon, in order); ``answer_only``: it is
        checked already, only its automatic teacher is still to answer."""
        with self._guard:
            self._outstanding += 1
            self._queue.put((session_id, n, answer_only))
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="forkful-safety",
                                                daemon=True)
                self._thread.start()

    def resume(self) -> int:
        """Queue the proposals left ``checking`` by an earlier run, and those an automatic
        teacher had not answered yet; returns how many."""
        pending = self.service.pending_checks()
        for session_id, n in pending:
            self.submit(session_id, n)
        unanswered = [p for p in self.teacher.pending() if p not in pending]
        for session_id, n in unanswered:
            self.submit(session_id, n, answer_only=True)
        return len(pending) + len(unanswered)

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until every queued check is recorded (for tests and the CLI)."""
        with self._guard:
            return self._idle.wait_for(lambda: self._outstanding == 0, timeout)

    def _worker(self) -> Executor:
        if self._executor is None:
            # spawn, not fork: the server process has threads (and PyBullet clients).
            self._executor = ProcessPoolExecutor(
                max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                initializer=_start_worker, initargs=(os.getpid(),))
        return self._executor

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            session_id, n, answer_only = item
            try:
                self.check_one(session_id, n, answer_only)
            except Exception:  # a check must never take the server down
                log.exception("safety check of proposal %s failed", item)
            finally:
                with self._guard:
                    self.checked += 1
                    self._outstanding -= 1
                    self._idle.notify_all()

    def check_one(self, session_id: int, n: int, answer_only: bool = False) -> None:
        """Check proposal ``n`` now and record it (a queue worker calls this directly);
        ``answer_only``: only its automatic teacher's answer is still to come."""
        if answer_only:
            self._answer(session_id, n)
        else:
            self._check(session_id, n)

    def _check(self, session_id: int, n: int) -> None:
        robot, times, positions, demo = self.service.check_input(session_id, n)
        if not robot:  # a demonstration of no known robot: nothing to simulate
            self.service.record_safety(session_id, n, None, "no robot model to simulate")
            return
        result = self._worker().submit(check_trajectory, robot, times, positions,
                                       self.config, demo).result()
        note = result["model_note"]
        if demo is None and n == 0:  # not the arm's own: does the demonstration pass?
            note = self._demonstration_note(session_id, robot) or note
        self.service.record_safety(session_id, n, result["safe"], result["reason"],
                                   [v["t"] for v in result["violations"]], model_note=note)
        self.teacher.answer(session_id, n, result["safe"], result["reason"], self._worker())

    def _demonstration_note(self, session_id: int, robot: str) -> str:
        """Whether the demonstration itself fails (checked with the first proposal of a
        session it was not marked the arm's own): said once, on the session, instead of
        a session of failures nobody explains."""
        demo = self.service.get_demonstration(
            self.service.get_session(session_id).demonstration_id)
        safe, reason = self.check_now(robot, np.array(demo.times), np.array(demo.positions),
                                      performed=False)
        return "" if safe else own_failure_note(reason)

    def check_here(self, robot: str, times: np.ndarray, positions: np.ndarray,
                   performed: bool) -> tuple[bool, str]:
        """:meth:`check_now` in this very process (a job's process, which has no server
        to keep responsive)."""
        result = check_trajectory(robot, times, positions, self.config,
                                  positions if performed else None)
        return bool(result["safe"]), str(result["reason"])

    def check_now(self, robot: str, times: np.ndarray, positions: np.ndarray,
                  performed: bool) -> tuple[bool, str]:
        """One check, waited for (a skill's version): safe, and the reason if not."""
        result = self._worker().submit(check_trajectory, robot, times, positions, self.config,
                                       positions if performed else None).result()
        return bool(result["safe"]), str(result["reason"])

    def _answer(self, session_id: int, n: int) -> None:
        """An automatic teacher's answer alone (the check was done before a restart)."""
        prop = self.service.get_proposal(session_id, n)
        self.teacher.answer(session_id, n, prop.safety != "unsafe", prop.safety_reason,
                            self._worker())

    def close(self) -> None:
        with self._guard:
            thread, self._thread = self._thread, None
        if thread is not None:
            self._queue.put(None)
            thread.join(timeout=10)
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
