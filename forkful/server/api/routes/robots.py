"""Robot models, their connected drivers, teach mode and recording from a real arm."""

from __future__ import annotations

from fastapi import APIRouter, Response

from forkful.errors import NotFoundError
from forkful.server.api.deps import AdminDep, DriversDep, ServiceDep, TokenDep
from forkful.server.schemas.core import (
    DemonstrationSummary,
    DriverConnect,
    DriverPublic,
    RecordStart,
    RobotPublic,
    RobotStatus,
    TeachMode,
)

router = APIRouter(prefix="/robots", tags=["robots"])


def _model(service: ServiceDep, name: str) -> RobotPublic:
    robots = service.list_robots()
    for robot in robots:
        if robot.name == name:
            return robot
    raise NotFoundError(f"no robot {name!r}; choose one of: {', '.join(r.name for r in robots)}")


@router.get("", response_model=list[RobotStatus])
def list_robots(service: ServiceDep, drivers: DriversDep) -> list[RobotStatus]:
    """Every robot model (joint names, limits) and its connected driver's state."""
    status = drivers.all_status()
    return [RobotStatus(**r.model_dump(), driver=status.get(r.name))
            for r in service.list_robots()]


@router.get("/{name}", response_model=RobotStatus)
def get_robot(name: str, service: ServiceDep, drivers: DriversDep) -> RobotStatus:
    model = _model(service, name)
    return RobotStatus(**model.model_dump(), driver=drivers.all_status().get(name))


@router.post("/{name}/connect", response_model=DriverPublic, status_code=201)
def connect_driver(name: str, body: DriverConnect, service: ServiceDep, drivers: DriversDep,
                   _admin: AdminDep) -> dict:
    """Connect a driver (``sim`` or a real arm's) for this robot model."""
    _model(service, name)
    return drivers.connect(name, body.type, dict(body.options))


@router.post("/{name}/disconnect", status_code=204)
def disconnect_driver(name: str, drivers: DriversDep, _admin: AdminDep) -> Response:
    drivers.disconnect(name)
    return Response(status_code=204)


@router.post("/{name}/teach-mode", response_model=DriverPublic)
def set_teach_mode(name: str, body: TeachMode, drivers: DriversDep, _admin: AdminDep) -> dict:
    """Free the arm for kinesthetic teaching (or take control back)."""
    return drivers.teach_mode(name, body.enabled)


@router.post("/{name}/record/start", response_model=DriverPublic)
def record_start(name: str, body: RecordStart, drivers: DriversDep, _admin: AdminDep) -> dict:
    """Record joint states at ``rate_hz`` until ``.../record/stop``."""
    return drivers.record_start(name, body.name, body.rate_hz)


@router.post("/{name}/record/stop", response_model=DemonstrationSummary, status_code=201)
def record_stop(name: str, drivers: DriversDep, _admin: AdminDep) -> DemonstrationSummary:
    """Stop recording and store the samples as a kinesthetic demonstration."""
    return drivers.record_stop(name)


@router.post("/{name}/heartbeat", response_model=DriverPublic)
def heartbeat(name: str, drivers: DriversDep, token: TokenDep) -> dict:
    """Keep a hold-to-run motion going (it stops 0.5 s after the last heartbeat). Only the
    token that started the motion may (403 for any other)."""
    return drivers.heartbeat(name, token.id)


@router.post("/{name}/reset-estop", response_model=DriverPublic)
def reset_estop(name: str, drivers: DriversDep, _admin: AdminDep) -> dict:
    """Release a latched e-stop (after checking the arm is clear)."""
    return drivers.reset_estop(name)
