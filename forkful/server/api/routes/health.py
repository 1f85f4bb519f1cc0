from __future__ import annotations

from fastapi import APIRouter, Request
from sqlalchemy import text

from forkful import __version__
from forkful.errors import ServerBusyError
from forkful.server.api.deps import ServiceDep
from forkful.server.schemas.core import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health)
def health(service: ServiceDep, request: Request) -> Health:
    """Liveness, database reachability and, for a replica, that it hears the others
    (503 while its listener reconnects, so a load balancer sends tablets elsewhere)."""
    with service.db.read() as s:
        s.execute(text("SELECT 1"))
    relay = request.app.state.relay
    if relay is not None and not relay.listening:
        raise ServerBusyError("this replica is not hearing events from the others yet "
                              "(its LISTEN connection is reconnecting)", retry_after_s=2)
    jobs = request.app.state.jobs
    return Health(database="sqlite" if service.db.is_sqlite else "postgresql",
                  version=__version__, events="local" if relay is None else "listening",
                  jobs=jobs.runner, workers=jobs.workers())

