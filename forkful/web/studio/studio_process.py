"""``forkful studio``: the 3D studio as its own process, beside the API replicas.

It opens the store the replicas share (PostgreSQL), hears their events, sends its
proposals' safety checks and its workspace maps to the job queue, and serves the
viser studio on ``--viser-host:--viser-port``. Browsers never dial it: they open the
API's ``/studio/``, which checks their origin and token and relays the WebSocket here
(``FORKFUL_STUDIO_UPSTREAM=ws://host:port`` on the replicas) with a one-time ticket
kept in the store; a connection without a ticket it can redeem is closed. So the
tokens and roles hold as they do in ``forkful serve``, and the API's processes run
no studio and no PyBullet replay.

STOP pressed here stops this process's runs and tells every other process; a STOP
anywhere else stops this process's runs too (:mod:`forkful.server.services.stop_everywhere`).
"""

from __future__ import annotations

import signal
import threading

from forkful.errors import ForkfulError
from forkful.server.config import Settings


def run_studio(settings: Settings, viser_host: str, viser_port: int) -> int:

    from forkful.server.auth.studio_tickets import StoreTickets
    from forkful.server.bootstrap import open_database
    from forkful.server.events.broker import EventBroker
    from forkful.server.events.postgres import PostgresRelay
    from forkful.server.jobs.job_queue import make_queue
    from forkful.server.services.driver_service import DriverService
    from forkful.server.services.feeding_service import FeedingService
    from forkful.server.services.plating_service import PlatingService
    from forkful.server.services.run_board import RunBoard
    from forkful.server.services.safety_service import SafetyService
    from forkful.server.services.skill_service import SkillService
    from forkful.server.services.stop_everywhere import ORIGIN, obey
    from forkful.server.services.teaching_service import TeachingService
    from forkful.web.studio.studio import Studio
    from forkful.web.studio.viser_port import start_viser

    db = open_database(settings)
    if db.is_sqlite:
        raise ForkfulError("forkful studio shares a PostgreSQL store with the API replicas "
                           "(--database-url postgresql://...); with SQLite, `forkful serve` "
                           "runs the studio in its own process")
    broker = EventBroker()
    relay = PostgresRelay(db, broker)
    broker.relay = relay
    relay.start()
    service = TeachingService(db, broker)
    safety = SafetyService(service, settings.safety_config())
    skills = SkillService(service, check=safety.check_now)
    jobs = make_queue(db, broker, settings, safety, lambda: skills)
    board = RunBoard(db, broker, ORIGIN)  # its runs are the deployment's, as a replica's
    feeding = FeedingService(broker, skills, board)
    plating = PlatingService(broker, skills, board)
    drivers = DriverService(service)
    obey(broker, drivers, [feeding, plating])
    server = start_viser(viser_host, viser_port)
    studio = Studio(server, service, feeding=feeding, drivers=drivers, skills=skills,
                    plating=plating, jobs=jobs, tickets=StoreTickets(db))
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    print(f"forkful studio: viser on ws://{viser_host}:{server.get_port()}, store "
          f"{db.safe_url}, jobs {jobs.runner}; browsers open it through the API's /studio/ "
          f"(set FORKFUL_STUDIO_UPSTREAM=ws://<this host>:{server.get_port()} there)",
          flush=True)
    try:
        stop.wait()
    finally:
        studio.close()
        server.stop()
        for part in (feeding, plating, drivers, jobs, safety, relay):
            part.close()
        db.dispose()
    return 0
