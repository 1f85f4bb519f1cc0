"""Roles: which of a robot's skills each task uses (``scoop`` for feeding, ``pickup``
for plating), and every skill each role had before."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path

from forkful.server.api.deps import AdminDep
from forkful.server.api.routes.skills import SkillsDep
from forkful.server.schemas.skills import RoleAssign, RolePublic

router = APIRouter(prefix="/robots", tags=["skills"])
RobotName = Annotated[str, Path(max_length=64, description="the robot's model name")]
RoleName = Annotated[str, Path(max_length=32, description="scoop or pickup")]


@router.get("/{name}/roles", response_model=list[RolePublic])
def list_roles(name: RobotName, skills: SkillsDep) -> list[RolePublic]:
    """Every role of the robot: the skill in it now (None: the task's built-in sample)
    and its history, newest first."""
    return skills.roles.of_robot(name)


@router.put("/{name}/roles/{role}", response_model=RolePublic)
def assign_role(name: RobotName, role: RoleName, body: RoleAssign, skills: SkillsDep,
                admin: AdminDep) -> RolePublic:
    """Put one of the robot's skills in the role: its task uses that skill's current
    version from now on. The skill there before stays in the history (assign it again
    to put it back)."""
    return skills.roles.assign(name, role, body.skill_id, admin.id)
