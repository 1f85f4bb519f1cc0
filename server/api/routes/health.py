from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import text

from forkful import __version__
from forkful.server.api.deps import ServiceDep, SettingsDep
from forkful.server.api.schemas import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health)
def health(service: ServiceDep) -> Health:
    """Liveness and database reachability."""
    with service.db.read() as s:
        s.execute(text("SELECT 1"))
    return Health(database="sqlite" if service.db.is_sqlite else "postgresql",
                  version=__version__)


@router.get("/studio")
def studio(settings: SettingsDep) -> dict[str, str | None]:
    """The 3D studio's address (``url`` is null when it is not running)."""
    return {"url": settings.studio_url()}
