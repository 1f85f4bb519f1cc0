"""One run of a task loop at a time, in a thread, on a simulated arm, for the REST API
and the studio.

A second start while one runs is a conflict. ``stop`` and ``estop`` always win. Every
event of the loop goes to the broker on the service's channel, which the task's
``/events`` route streams; the final status follows when the run ends. Each run gets a
fresh simulation; the previous run's is closed then, or at :meth:`close`.

With a :class:`~forkful.server.services.run_board.RunBoard` (replicas over PostgreSQL) the
run is the deployment's, not only this process's: a start elsewhere is a conflict while
it goes, its status is on the board for every replica, and a stop or a call taken by
another replica is forwarded here.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING, Any, Generic, TypeVar, cast

from forkful.errors import ConflictError
from forkful.robots.robot import make_robot
from forkful.server.events.broker import EventBroker
from forkful.server.services.run_board import BEAT_S, CALL_S, RunBoard, RunRecord
from forkful.tasks.arm_loop import ArmLoop

if TYPE_CHECKING:  # PyBullet loads with the first run's simulation, not with the API
    from forkful.robots.simulation.sim_config import SimRobotConfig
    from forkful.robots.simulation.sim_robot import SimRobot

log = logging.getLogger(__name__)

LoopT = TypeVar("LoopT", bound=ArmLoop)


class TaskService(Generic[LoopT]):
    """Subclasses name their loop's kind (``TaskService[FeedingLoop]``), set ``channel``
    and ``stop_route``, write ``local_status`` and add what their run answers to
    :meth:`_answer`."""

    channel = "task"
    stop_route = "/api/.../stop"

    def __init__(self, broker: EventBroker | None = None, board: RunBoard | None = None
                 ) -> None:
        self.broker = broker or EventBroker()
        self.board = board
        if board is not None:
            board.answer(self.channel, self._answer)
        self._guard = threading.Lock()
        self._posting = threading.Lock()  # a run's beats and its last word, one at a time
        self._reading = threading.Lock()  # the board's record, kept for BEAT_S
        self._record: RunRecord | None = None
        self._read_at: float | None = None  # [s] time.monotonic of that read
        self.robot: SimRobot | None = None
        # the run's loop and its thread, published as one: a STOP sees both or neither
        self._current: tuple[LoopT, threading.Thread] | None = None
        self._stops = 0  # every stop() counts here, and every emergency one below too
        self._emergencies = 0

    @property
    def loop(self) -> LoopT | None:
        """The current (or last) run's loop."""
        current = self._current
        return None if current is None else current[0]

    @property
    def _thread(self) -> threading.Thread | None:
        current = self._current
        return None if current is None else current[1]

    def _stop_mark(self) -> tuple[int, int]:
        """Where the stops stand as a start begins: :meth:`_launch` halts its run if any
        came since (a STOP pressed while the start was under way)."""
        return self._stops, self._emergencies

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _check_idle(self) -> None:
        """Under ``_guard``: ConflictError while a run is going."""
        if self.running:
            raise ConflictError(f"a {self.channel} run is already going; stop it first "
                                f"(POST {self.stop_route})")
        if self.board is not None:  # nor in another process of the deployment
            self.board.claim(self.channel, {**self.local_status(), "running": True,
                                            "state": "starting"})

    def _simulation(self, config: SimRobotConfig) -> SimRobot:
        """Under ``_guard``: a connected simulated arm for the next run (the previous
        run's simulation closed)."""
        if self.robot is not None:
            self.robot.disconnect()
        sim = cast("SimRobot", make_robot(config))
        sim.connect()
        self.robot = sim
        return sim

    def _launch(self, loop: LoopT, mark: tuple[int, int]) -> None:
        """Under ``_guard``: run ``loop`` in a thread; halted at its first cycle if a
        stop came since ``mark`` (:meth:`_stop_mark`, taken as the start began)."""
        ended = threading.Event()
        thread = threading.Thread(target=self._run, args=(loop, ended),
                                  name=f"forkful-{self.channel}", daemon=True)
        self._current = (loop, thread)
        # read after publishing, as stop() counts before it reads: one of the two sees
        # the other, so a STOP during the start always reaches this run
        if self._emergencies != mark[1]:
            loop.estop()
        elif self._stops != mark[0]:
            loop.stop()
        thread.start()
        if self.board is not None:
            threading.Thread(target=self._beat, args=(ended,), daemon=True,
                             name=f"forkful-{self.channel}-beat").start()

    def _run(self, loop: LoopT, ended: threading.Event) -> None:
        try:
            loop.run()  # type: ignore[attr-defined]
        finally:
            status = self.local_status()
            with self._posting:  # the last word: no beat after it says "running"
                ended.set()
                self._post(status, running=False)
            self._publish("status", status)

    def _beat(self, ended: threading.Event) -> None:
        """Until the run has ``ended``, write its status to the board every BEAT_S."""
        while not ended.wait(BEAT_S):
            status = self.local_status()
            with self._posting:
                if not ended.is_set():
                    self._post(status, running=True)

    def _post(self, status: dict[str, Any], running: bool) -> None:
        if self.board is None:
            return
        try:
            self.board.post(self.channel, status, running)
        except Exception:  # the store is away: the run goes on; replicas see it stale
            log.exception("could not post the %s run's status", self.channel)

    def _publish(self, kind: str, data: dict[str, Any]) -> None:
        self.broker.publish(self.channel, kind, data)

    def stop(self, emergency: bool = False, wait: bool = True) -> dict[str, Any]:
        """Stop the run (hold the arm); ``emergency`` holds it at once. Idempotent.
        ``wait=False`` only tells the loop, for callers that must not block (STOP); then
        :meth:`wait_stopped` waits for it to end. A start under way is halted too
        (:meth:`_launch`)."""
        self._stops += 1  # counted before the run is read (see _launch)
        if emergency:
            self._emergencies += 1
        current = self._current
        loop, thread = current if current is not None else (None, None)
        # A run whose thread is made but not yet started is going too: it halts at its
        # first cycle (a STOP that arrives while a start is under way).
        if loop is not None and thread is not None and (thread.is_alive()
                                                        or thread.ident is None):
            loop.estop() if emergency else loop.stop()
            if wait:
                self.wait_stopped()
        return self.status()

    def wait_stopped(self, timeout_s: float = 5.0, emergency: bool = False
                     ) -> dict[str, Any]:
        """Wait (at most ``timeout_s``) for a stopped run's thread to end; its status.
        A run going on in another process is stopped there (``emergency`` as asked)."""
        thread = self._thread
        if thread is not None and thread.ident is not None:  # (not yet started: it halts)
            thread.join(timeout=timeout_s)
        if (owner := self.elsewhere()) is not None:
            return self.board.call(self.channel, "stop", {"emergency": emergency}, owner)
        return self.status()

    def elsewhere(self) -> str | None:
        """The process running the deployment's run, when that is not this one."""
        if self.running or self.board is None:
            return None
        record = self.board.elsewhere(self.channel)
        return None if record is None else record.owner

    def status(self) -> dict[str, Any]:
        """The run's status: this process's, or, with a board, the deployment's last run
        when another process has it (``running`` only while its owner still beats)."""
        if self.board is not None and not self.running:
            record = self._board_record(self.board)
            if record is not None and record.owner != self.board.origin:
                return {**record.status, "running": record.live}
        return self.local_status()

    def _board_record(self, board: RunBoard) -> RunRecord | None:
        """The board's record, read at most once per BEAT_S (as often as an owner writes
        it): the studio asks for the status 40 times a second."""
        now = time.monotonic()
        with self._reading:
            if self._read_at is None or now - self._read_at >= BEAT_S:
                self._record, self._read_at = board.read(self.channel), now
            return self._record

    def local_status(self) -> dict[str, Any]:
        """This process's run (or the last one, or idle)."""
        raise NotImplementedError

    def _answer(self, call: str, args: dict[str, Any]) -> Any:
        """A call another replica forwarded to this process's run (see :meth:`RunBoard.call`)."""
        if not self.running:
            raise ConflictError(f"the {self.channel} run here has ended")
        if call == "stop":
            self.stop(emergency=bool(args.get("emergency")), wait=False)
            return self.wait_stopped(timeout_s=CALL_S - 1)  # within the caller's wait
        raise ConflictError(f"a {self.channel} run cannot answer {call!r}")

    def close(self) -> None:
        """E-stop any run and close the simulation."""
        self.stop(emergency=True)
        if self.robot is not None:
            self.robot.disconnect()
