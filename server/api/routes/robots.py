from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import ServiceDep
from server.api.schemas import RobotPublic
from server.errors import NotFoundError

router = APIRouter(prefix="/robots", tags=["robots"])


@router.get("", response_model=list[RobotPublic])
def list_robots(service: ServiceDep) -> list[RobotPublic]:
    """Every robot model: joint names and limits."""
    return service.list_robots()


@router.get("/{name}", response_model=RobotPublic)
def get_robot(name: str, service: ServiceDep) -> RobotPublic:
    robots = service.list_robots()
    for robot in robots:
        if robot.name == name:
            return robot
    raise NotFoundError(f"no robot {name!r}; choose one of: {', '.join(r.name for r in robots)}")
