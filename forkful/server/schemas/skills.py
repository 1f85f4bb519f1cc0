"""Bodies of the skill routes: ``*Create`` for what clients send, ``*Public`` for replies.

A task frame travels as 7 numbers ``[x, y, z, qw, qx, qy, qz]``: a position [m] in
the robot's base frame and a wxyz quaternion. Roughness is in the demonstration's
unit (rad²/s³ for joints).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, Field

from forkful.server.schemas.core import STRICT, ExecuteRequest, Frame, Name, Note

MAX_ID = 2**53
Origin = Literal["demonstration", "proposal", "transfer", "sample"]


class SkillCreate(BaseModel):
    """A skill from a demonstration, which becomes its version 1."""

    model_config = STRICT
    name: Name = Field(min_length=1, description="e.g. scoop, pick up a slice, deposit")
    demonstration_id: int = Field(ge=1, le=MAX_ID)
    frame: Frame | None = Field(default=None, description=(
        "the food, bowl or plate it acts on; default: level, just under the "
        "demonstration's deepest tool point"))


class PromoteCreate(BaseModel):
    """Make a session's successful proposal the skill's current version."""

    model_config = STRICT
    proposal: int | None = Field(default=None, ge=0, le=10_000, description=(
        "proposal number n; default: the session's best success"))
    skill_id: int | None = Field(default=None, ge=1, le=MAX_ID, description=(
        "default: the session's own skill"))
    skill_name: Name | None = Field(default=None, min_length=1, description=(
        "a new skill of this name for the session's robot, when it has none"))
    role: str | None = Field(default=None, max_length=32, description=(
        "also put the skill in this role of its robot (scoop, pickup); default: leave the "
        "roles as they are"))
    note: Note = ""


class RollbackCreate(BaseModel):
    model_config = STRICT
    version: int | None = Field(default=None, ge=1, le=10_000, description=(
        "the version to use again; default: the one before the current"))


class SkillTransferCreate(BaseModel):
    """A derived skill for another robot (thesis chapter 5), linked to this one."""

    model_config = STRICT
    robot: str = Field(max_length=64, description="the robot to move the skill to")
    frame: Frame | None = Field(default=None, description=(
        "where the food is for that robot, its surface at the frame's z; default: the "
        "dish that robot's feeding scoops from (its plate, or its first bowl). The reply's "
        "version note names the place used"))
    name: Name | None = Field(default=None, min_length=1, description=(
        "default: the same name, or, when that robot has a skill of that name, "
        "'NAME from ROBOT'"))
    role: str | None = Field(default=None, max_length=32, description=(
        "the role the new skill takes on that robot (scoop, pickup), or none; default: "
        "the roles the skill holds on its own robot, so that the task there uses it"))


class SkillUpdate(BaseModel):
    """A skill renamed (its versions, roles and history stay)."""

    model_config = STRICT
    name: Name = Field(min_length=1, description="unique among the robot's skills")


class RoleAssign(BaseModel):
    """Put one of the robot's skills in a role; the one there before stays in the
    role's history."""

    model_config = STRICT
    skill_id: int = Field(ge=1, le=MAX_ID)


class RoleEntry(BaseModel):
    skill_id: int
    skill_name: str | None = Field(description="None once the skill is deleted")
    action: str = Field(description="assign | promote | transfer | sample | adopt")
    by: int | None = Field(description="id of the token that did it (None: the server)")
    at: datetime


class RolePublic(BaseModel):
    robot: str
    role: str
    task: str = Field(description="the task that uses the role's skill")
    skill_id: int | None = Field(description="the skill in the role now; None: none yet "
                                             "(the task uses its built-in sample)")
    skill_name: str | None
    version: int | None = Field(description="the version the task uses: the skill's current")
    history: list[RoleEntry] = Field(description="every assignment, newest first")


class SkillExecute(ExecuteRequest):
    """The proposal's execute body; the robot defaults to the skill's."""

    robot: str | None = Field(default=None, max_length=64,
                              description="default: the skill's robot")


class SkillVersionSummary(BaseModel):
    number: int
    origin: Origin
    kind: Literal["joint", "pose"] = Field(description="joints [rad], or tool poses")
    frame: list[float] = Field(description="its task frame [x, y, z, qw, qx, qy, qz]")
    demonstration_id: int | None
    session_id: int | None
    proposal: int | None = Field(description="the proposal number n it was promoted from")
    delta: float | None
    roughness: float
    baseline_roughness: float = Field(description="the demonstration's roughness")
    saved: float = Field(description="share of the demonstration's roughness removed, 0..1")
    safety: str = Field(description="safe | unsafe | unchecked: the simulation check")
    safety_reason: str = ""
    promoted_by: int | None = Field(description="id of the token that promoted it")
    note: str = ""
    created_at: datetime
    current: bool


class SkillVersionPublic(SkillVersionSummary):
    joint_names: list[str]
    times: list[float] = Field(description="[s] from 0")
    positions: list[list[float]] = Field(description=(
        "joints [rad] (joint skill) or [x, y, z, qw, qx, qy, qz] in the task frame (pose skill)"))
    tool_path: list[list[float]] = Field(description="the tool's path in the task frame [m]")


class SkillPublic(BaseModel):
    id: int
    name: str
    robot: str
    kind: Literal["joint", "pose"]
    frame: list[float]
    current_version: int
    current: SkillVersionSummary
    versions: list[SkillVersionSummary]
    source_skill_id: int | None = Field(description="the skill this one was transferred from")
    sessions: list[int] = Field(description="the teaching sessions improving it")
    demonstrations: list[int]
    log: list[dict[str, Any]] = Field(description="promotions and rollbacks, oldest first")
    roles: list[str] = Field(default_factory=list, description=(
        "the roles of its robot it holds now: the tasks that use it"))
    created_at: datetime
    updated_at: datetime
