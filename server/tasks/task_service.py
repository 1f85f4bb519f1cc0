"""One run of a task loop at a time, in a thread, on a simulated arm, for the REST API
and the studio.

A second start while one runs is a conflict. ``stop`` and ``estop`` always win. Every
event of the loop goes to the broker on the service's channel, which the task's
``/events`` route streams; the final status follows when the run ends. Each run gets a
fresh simulation; the previous run's is closed then, or at :meth:`close`.
"""

from __future__ import annotations

import threading
from typing import Any

from forkful.robots.robot import make_robot
from forkful.robots.simulation.sim_robot import SimRobot, SimRobotConfig
from forkful.server.errors import ConflictError
from forkful.server.events import EventBroker
from forkful.server.tasks.arm_loop import ArmLoop


class TaskService:
    """Subclasses set ``channel`` and ``stop_route`` and write ``status``."""

    channel = "task"
    stop_route = "/api/.../stop"

    def __init__(self, broker: EventBroker | None = None) -> None:
        self.broker = broker or EventBroker()
        self._guard = threading.Lock()
        self.loop: ArmLoop | None = None
        self.robot: SimRobot | None = None
        self._thread: threading.Thread | None = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _check_idle(self) -> None:
        """Under ``_guard``: ConflictError while a run is going."""
        if self.running:
            raise ConflictError(f"a {self.channel} run is already going; stop it first "
                                f"(POST {self.stop_route})")

    def _simulation(self, config: SimRobotConfig) -> SimRobot:
        """Under ``_guard``: a connected simulated arm for the next run (the previous
        run's simulation closed)."""
        if self.robot is not None:
            self.robot.disconnect()
        sim = make_robot(config)
        assert isinstance(sim, SimRobot)
        sim.connect()
        self.robot = sim
        return sim

    def _launch(self, loop: ArmLoop) -> None:
        """Under ``_guard``: run ``loop`` in a thread."""
        self.loop = loop
        self._thread = threading.Thread(target=self._run, name=f"forkful-{self.channel}",
                                        daemon=True)
        self._thread.start()

    def _run(self) -> None:
        assert self.loop is not None
        try:
            self.loop.run()  # type: ignore[attr-defined]
        finally:
            self._publish("status", self.status())

    def _publish(self, kind: str, data: dict[str, Any]) -> None:
        self.broker.publish(self.channel, kind, data)

    def stop(self, emergency: bool = False, wait: bool = True) -> dict[str, Any]:
        """Stop the run (hold the arm); ``emergency`` holds it at once. Idempotent.
        ``wait=False`` only tells the loop, for callers that must not block (STOP); then
        :meth:`wait_stopped` waits for it to end."""
        loop, thread = self.loop, self._thread
        if loop is not None and thread is not None and thread.is_alive():
            loop.estop() if emergency else loop.stop()
            if wait:
                self.wait_stopped()
        return self.status()

    def wait_stopped(self, timeout_s: float = 5.0) -> dict[str, Any]:
        """Wait (at most ``timeout_s``) for a stopped run's thread to end; its status."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout=timeout_s)
        return self.status()

    def status(self) -> dict[str, Any]:
        raise NotImplementedError

    def close(self) -> None:
        """E-stop any run and close the simulation."""
        self.stop(emergency=True)
        if self.robot is not None:
            self.robot.disconnect()
