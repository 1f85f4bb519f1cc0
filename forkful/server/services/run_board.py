"""Which process runs each task loop, and how it is doing, for every replica to answer.

A feeding or plating run lives in the process that started it (its simulation and its
thread). With replicas over PostgreSQL a request about that run may land on any of
them, so the owner keeps a row of ``task_runs`` up to date: who it is, whether the run
goes on, and its last status, written every :data:`BEAT_S` and when it ends. Any
replica then:

- answers ``GET /api/feeding`` from the row when the run is not its own;
- refuses a second start while another process's run goes on (409);
- forwards a call the run must answer itself (the mouth moved, the camera's frame) to
  the owner over the event relay, and waits for its reply (at most :data:`CALL_S`).

An owner that stops beating for :data:`STALE_S` (it crashed, or was killed) no longer
holds the run. STOP does not come this way: it reaches every process on its own
(:mod:`forkful.server.services.stop_everywhere`). One process (SQLite) needs no board.
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from datetime import timedelta
from typing import Any

from sqlalchemy.exc import IntegrityError

from forkful.errors import ConflictError, ForkfulError, NotFoundError, ServerBusyError
from forkful.server.events.broker import EventBroker
from forkful.server.storage.database import Database
from forkful.server.storage.models import TaskRunRow, aware, utcnow

BEAT_S = 0.5  # [s] how often an owner writes its run's status
STALE_S = 5.0  # [s] an owner silent this long has gone
CALL_S = 5.0  # [s] how long a forwarded call waits for the owner's reply
CALLS = "run-calls"  # relay channels: a call to a run's owner, and its reply
REPLIES = "run-replies"
_ERRORS: dict[int, type[ForkfulError]] = {404: NotFoundError, 409: ConflictError}

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunRecord:
    """A run as the board knows it: its owner, whether it goes on, its last status."""

    owner: str
    running: bool
    status: dict[str, Any]
    live: bool  # running, and its owner beat within STALE_S


class RunBoard:
    """The ``task_runs`` rows of one store, and the call relay between their owners."""

    def __init__(self, db: Database, broker: EventBroker, origin: str | None = None) -> None:
        self.db, self.broker = db, broker
        self.origin = origin or uuid.uuid4().hex  # this process
        self._answers: dict[str, Callable[[str, dict[str, Any]], Any]] = {}
        self._waiting: dict[str, tuple[threading.Event, list[dict[str, Any]]]] = {}
        self._lock = threading.Lock()
        self._shared: dict[tuple[str, str], tuple[float, Any]] = {}  # monotonic [s], outcome
        self._shared_guards: dict[tuple[str, str], threading.Lock] = {}
        broker.watch(CALLS, self._heard_call)
        broker.watch(REPLIES, self._heard_reply)

    # -- the rows ----------------------------------------------------------------------
    def claim(self, channel: str, status: dict[str, Any]) -> None:
        """Take ``channel``'s run for this process; ConflictError while another
        process's run goes on. Two first claims of a channel race to insert its row: the
        loser claims again, and finds the winner's row to lock and judge."""
        try:
            self._claim(channel, status)
        except IntegrityError:
            self._claim(channel, status)

    def _claim(self, channel: str, status: dict[str, Any]) -> None:
        with self.db.write() as s:
            row = s.get(TaskRunRow, channel, with_for_update=True)
            if row is None:
                row = TaskRunRow(channel=channel)
                s.add(row)
            elif row.owner != self.origin and self._live(row):
                raise ConflictError(f"a {channel} run is already going in another server "
                                    f"process; stop it first (POST /api/{channel}/stop)")
            row.owner, row.running, row.status, row.updated_at = (
                self.origin, True, status, utcnow())

    def post(self, channel: str, status: dict[str, Any], running: bool) -> None:
        """Write this process's run's ``status`` (its beat); nothing if it is not ours."""
        with self.db.write() as s:
            row = s.get(TaskRunRow, channel, with_for_update=True)
            if row is None or row.owner != self.origin:
                return
            row.running, row.status, row.updated_at = running, status, utcnow()

    def read(self, channel: str) -> RunRecord | None:
        """The board's record of ``channel``'s last run; None before the first."""
        with self.db.read() as s:
            row = s.get(TaskRunRow, channel)
            if row is None:
                return None
            return RunRecord(row.owner, row.running, dict(row.status), self._live(row))

    def elsewhere(self, channel: str) -> RunRecord | None:
        """``channel``'s run when another process runs it now, else None."""
        record = self.read(channel)
        return record if record is not None and record.live and \
            record.owner != self.origin else None

    @staticmethod
    def _live(row: TaskRunRow) -> bool:
        return row.running and utcnow() - aware(row.updated_at) < timedelta(seconds=STALE_S)

    # -- calls to the owner ------------------------------------------------------------
    def answer(self, channel: str, handler: Callable[[str, dict[str, Any]], Any]) -> None:
        """Answer calls for ``channel``'s run with ``handler(call, args)`` while it is
        this process's."""
        self._answers[channel] = handler

    def call(self, channel: str, call: str, args: dict[str, Any], owner: str | None = None
             ) -> Any:
        """``call`` on ``channel``'s run in the process that owns it (``owner``, when the
        caller has just read it from :meth:`elsewhere`); its answer, or its error raised
        here (503 when it does not answer within CALL_S)."""
        if owner is None:
            record = self.elsewhere(channel)
            if record is None:
                raise ConflictError(f"no {channel} run: start one first "
                                    f"(POST /api/{channel}/start)")
            owner = record.owner
        call_id = uuid.uuid4().hex
        done, reply = threading.Event(), []
        with self._lock:
            self._waiting[call_id] = (done, reply)
        try:
            self.broker.publish(CALLS, "call", {"id": call_id, "to": owner,
                                                "channel": channel, "call": call,
                                                "args": args})
            if not done.wait(CALL_S):
                raise ServerBusyError(f"the server process running the {channel} run did "
                                      f"not answer within {CALL_S:g} s; try again",
                                      retry_after_s=1)
        finally:
            with self._lock:
                self._waiting.pop(call_id, None)
        answer = reply[0]
        if answer.get("code") == 503:
            raise ServerBusyError(answer["error"], retry_after_s=1)
        if "error" in answer:
            raise _ERRORS.get(answer.get("code", 422), ForkfulError)(answer["error"])
        return answer["result"]

    def call_shared(self, channel: str, call: str, reuse_s: float, owner: str | None = None
                    ) -> Any:
        """:meth:`call` without arguments, its answer (or error) shared by every request
        within ``reuse_s`` [s]: one call at a time per kind, so a flood of requests on
        this replica (an open read such as the camera frame) reaches the owner at most
        once per ``reuse_s``."""
        key = (channel, call)
        with self._lock:
            guard = self._shared_guards.setdefault(key, threading.Lock())
        with guard:
            kept = self._shared.get(key)
            if kept is not None and time.monotonic() - kept[0] < reuse_s:
                outcome = kept[1]
            else:
                try:
                    outcome = self.call(channel, call, {}, owner)
                except ForkfulError as exc:
                    outcome = exc
                self._shared[key] = (time.monotonic(), outcome)
        if isinstance(outcome, ForkfulError):
            raise outcome
        return outcome

    def _heard_call(self, _event: str, data: dict[str, Any]) -> None:
        handler = self._answers.get(str(data.get("channel")))
        if data.get("to") != self.origin or handler is None:
            return
        # answered off the relay's listening thread: a handler may take a while
        threading.Thread(target=self._reply, args=(handler, data), daemon=True).start()

    def _reply(self, handler: Callable[[str, dict[str, Any]], Any], data: dict[str, Any]
               ) -> None:
        reply: dict[str, Any] = {"id": data["id"]}
        try:
            reply["result"] = handler(str(data["call"]), dict(data.get("args") or {}))
        except NotFoundError as exc:
            reply |= {"error": str(exc), "code": 404}
        except ConflictError as exc:
            reply |= {"error": str(exc), "code": 409}
        except ForkfulError as exc:
            reply |= {"error": str(exc), "code": 422}
        except Exception:  # a fault of this process, not of the request: the caller says so
            log.exception("answering %s for the %s run failed", data.get("call"),
                          data.get("channel"))
            reply |= {"error": f"the server process running the {data.get('channel')} run "
                               "could not answer; try again", "code": 503}
        self.broker.publish(REPLIES, "reply", reply)

    def _heard_reply(self, _event: str, data: dict[str, Any]) -> None:
        with self._lock:
            waiting = self._waiting.get(str(data.get("id")))
        if waiting is not None:
            waiting[1].append(data)
            waiting[0].set()
