"""STOP reaches every process that moves an arm, not only the one that was asked.

With replicas and a studio of its own, a feeding run or a driver may live in another
process than the one whose STOP was pressed. After stopping its own, a process
announces the stop on the ``control`` channel; every other process of the deployment
(they hear each other through PostgreSQL, :mod:`forkful.server.events.postgres`) stops its own at
once. Stopping is idempotent, so hearing a stop twice is harmless. With one process
(SQLite) there is nobody else to tell.
"""

from __future__ import annotations

import logging
import uuid
from typing import Any

from forkful.server.events.broker import EventBroker
from forkful.server.services.driver_service import DriverService
from forkful.server.services.task_service import TaskService

log = logging.getLogger(__name__)

CHANNEL = "control"
ORIGIN = uuid.uuid4().hex  # this process, so it does not act on its own announcement


def stop_here(drivers: DriverService | None, tasks: list[TaskService | None],
              emergency: bool) -> list[str]:
    """Stop this process's runs (without waiting for them) and drivers; what stopped."""
    stopped = []
    for task in tasks:
        if task is not None and task.running:
            task.stop(emergency=True, wait=False)
            stopped.append(task.channel)
    if drivers is not None:
        stopped += drivers.stop_all(emergency)
    return stopped


def announce(broker: EventBroker, emergency: bool) -> None:
    """Tell the other processes to stop (a no-op without a relay: nobody else)."""
    if broker.relay is not None:
        broker.publish(CHANNEL, "stop", {"emergency": emergency, "origin": ORIGIN})


def obey(broker: EventBroker, drivers: DriverService | None,
         tasks: list[TaskService | None]) -> None:
    """Stop this process's motion whenever another process announces a stop."""
    def heard(event: str, data: dict[str, Any]) -> None:
        if event == "stop" and data.get("origin") != ORIGIN:
            stopped = stop_here(drivers, tasks, bool(data.get("emergency")))
            log.warning("STOP from another process: stopped %s", ", ".join(stopped) or "nothing")

    if broker.relay is not None:
        broker.watch(CHANNEL, heard)
