"""Skills: what a caretaker taught and improved, as the motions the robot performs.

``/api/skills`` creates, lists, reads, renames and deletes skills and their versions,
rolls back, transfers to another robot and executes a version on a connected arm.
Promoting a session's success is ``POST /api/sessions/{id}/promote``; which skill a
task uses is its robot's role (``/api/robots/{name}/roles``).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from fastapi import APIRouter, Depends, Path, Query, Request, Response

from forkful.errors import ConflictError
from forkful.server.api.deps import MAX_ID, AdminDep, DriversDep, HeavyDep, SessionId
from forkful.server.schemas.core import DriverPublic
from forkful.server.schemas.skills import (
    PromoteCreate,
    RollbackCreate,
    SkillCreate,
    SkillExecute,
    SkillPublic,
    SkillTransferCreate,
    SkillUpdate,
    SkillVersionPublic,
    SkillVersionSummary,
)
from forkful.server.services.skill_service import SkillService

router = APIRouter(prefix="/skills", tags=["skills"])
promote_router = APIRouter(prefix="/sessions", tags=["skills"])


async def get_skills(request: Request) -> SkillService:
    return request.app.state.skills


SkillsDep = Annotated[SkillService, Depends(get_skills)]
SkillId = Annotated[int, Path(ge=1, le=MAX_ID, description="skill id")]
VersionN = Annotated[int, Path(ge=1, le=10_000, description="version number, from 1")]


@router.post("", response_model=SkillPublic, status_code=201)
async def create_skill(body: SkillCreate, skills: SkillsDep, heavy: HeavyDep,
                       admin: AdminDep) -> SkillPublic:
    """A skill from a demonstration (its version 1), checked in simulation."""
    return await heavy.run(skills.create, body, admin.id)


@router.get("", response_model=list[SkillPublic])
def list_skills(skills: SkillsDep, robot: Annotated[str | None, Query(max_length=64)] = None
                ) -> list[SkillPublic]:
    return skills.list_skills(robot)


@router.get("/{skill_id}", response_model=SkillPublic)
def get_skill(skill_id: SkillId, skills: SkillsDep) -> SkillPublic:
    """The skill, its current version, every version and its promotion log."""
    return skills.get(skill_id)


@router.patch("/{skill_id}", response_model=SkillPublic)
def rename_skill(skill_id: SkillId, body: SkillUpdate, skills: SkillsDep,
                 admin: AdminDep) -> SkillPublic:
    """Rename the skill (409 if its robot has a skill of that name); tasks find it by
    its role, so they keep using it."""
    return skills.rename(skill_id, body, admin.id)


@router.delete("/{skill_id}", status_code=204)
def delete_skill(skill_id: SkillId, skills: SkillsDep, _admin: AdminDep) -> Response:
    """Delete the skill and its versions: 409 while a role holds it (a task uses it)."""
    skills.delete(skill_id)
    return Response(status_code=204)


@router.get("/{skill_id}/versions", response_model=list[SkillVersionSummary])
def list_versions(skill_id: SkillId, skills: SkillsDep) -> list[SkillVersionSummary]:
    return skills.versions(skill_id)


@router.get("/{skill_id}/versions/{number}", response_model=SkillVersionPublic)
def get_version(skill_id: SkillId, number: VersionN, skills: SkillsDep) -> SkillVersionPublic:
    """One version with its samples and its tool path in the task frame."""
    return skills.version(skill_id, number)


@router.post("/{skill_id}/rollback", response_model=SkillPublic)
def rollback(skill_id: SkillId, body: RollbackCreate, skills: SkillsDep,
             admin: AdminDep) -> SkillPublic:
    """Use an earlier version again (default: the one before the current)."""
    return skills.rollback(skill_id, body, admin.id)


@router.post("/{skill_id}/transfer", response_model=SkillPublic, status_code=201)
async def transfer(skill_id: SkillId, body: SkillTransferCreate, skills: SkillsDep,
                   heavy: HeavyDep, admin: AdminDep) -> SkillPublic:
    """A derived skill for another robot (thesis chapter 5), linked to this one."""
    return await heavy.run(skills.transfer, skill_id, body, admin.id)


@router.post("/{skill_id}/versions/{number}/execute", response_model=DriverPublic,
             status_code=202)
def execute_version(skill_id: SkillId, number: VersionN, body: SkillExecute,
                    skills: SkillsDep, drivers: DriversDep, admin: AdminDep) -> dict:
    """Run a version on the connected robot (202: the motion has started): only one that
    passed the simulation check, only with ``"confirm": true``, one motion at a time."""
    skill = skills.get(skill_id)
    robot = body.robot or skill.robot
    if robot != skill.robot:
        raise ConflictError(f"skill {skill_id} is for {skill.robot}, not {robot}; transfer it "
                            "first (POST /api/skills/{id}/transfer)")
    if skill.kind != "joint":
        raise ConflictError(f"skill {skill_id} holds tool poses, which only a task follows; "
                            "a joint skill executes")
    motion, _ = skills.motion(skill_id, number)  # 404 for an unknown version
    version = next(v for v in skill.versions if v.number == number)
    assert motion.joints is not None
    return drivers.execute_skill(robot, f"skill {skill.name!r} v{number}", motion.times,
                                 np.asarray(motion.joints), version.safety,
                                 version.safety_reason, body.confirm, body.hold_to_run,
                                 admin.id)


@promote_router.post("/{session_id}/promote", response_model=SkillPublic)
def promote(session_id: SessionId, body: PromoteCreate, skills: SkillsDep,
            admin: AdminDep) -> SkillPublic:
    """Make a success of this session (default: its best) its skill's current version."""
    return skills.promote(session_id, body, admin.id)
