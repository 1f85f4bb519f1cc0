from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import text

from forkful import __version__
from forkful.server.api.deps import ServiceDep
from forkful.server.api.schemas import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health)
def health(service: ServiceDep) -> Health:
    """Liveness and database reachability."""
    with service.db.read() as s:
        s.execute(text("SELECT 1"))
    return Health(database="sqlite" if service.db.is_sqlite else "postgresql",
                  version=__version__)

