"""Bodies of the job routes: what a client asks to run, and the job it gets back.

A job is long work done away from the request: a workspace map (thesis §5.4) or a
skill's transfer to another arm (§5.3). Its ``progress`` is the finished share [0, 1];
``timeout_s`` [s] bounds one attempt.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, Field

from forkful.server.api.schemas import STRICT
from forkful.server.api.skill_schemas import MAX_ID, SkillTransferCreate

JobKind = Literal["workspace-map", "transfer"]
JobState = Literal["queued", "running", "done", "failed"]


class WorkspaceMapCreate(BaseModel):
    """Where on the table an arm can perform a pickup, as recorded and with rotation."""

    model_config = STRICT
    robot: str = Field(max_length=64, description="the arm to map")
    skill_id: int | None = Field(default=None, ge=1, le=MAX_ID, description=(
        "a skill whose current version is the pickup (joints of its own robot); "
        "default: the generated fork pickup"))
    resolution: float = Field(default=0.05, ge=0.02, le=0.2, description="cell side [m]")
    extent: float | None = Field(default=None, gt=0.1, le=3.0, description=(
        "side of the mapped square [m], centred on the base; default: the arm's reach "
        "(1.6 m for the UR5)"))
    rotations: int = Field(default=16, ge=1, le=64, description="turns tried about the food")
    timeout_s: float = Field(default=900, ge=10, le=3600, description="one attempt's limit [s]")


class TransferJobCreate(SkillTransferCreate):
    """A derived skill for another robot, made by a job (the transfer route's body)."""

    skill_id: int = Field(ge=1, le=MAX_ID, description="the skill to move")
    timeout_s: float = Field(default=300, ge=10, le=3600, description="one attempt's limit [s]")


class JobPublic(BaseModel):
    id: int
    kind: JobKind
    args: dict[str, Any]
    state: JobState
    progress: float = Field(description="finished share [0, 1]")
    message: str = Field(description="what it is doing, or what it did")
    result: dict[str, Any] | None = Field(description="the answer, once done")
    error: str = Field(description="why it failed, if it did")
    attempts: int
    timeout_s: float
    runner: Literal["in-process", "queue"] = Field(
        description="run in the server's process (SQLite) or by `forkful worker` processes")
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    events_url: str = Field(description="Server-Sent Events of every job's progress")
