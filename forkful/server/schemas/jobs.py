"""Bodies of the job routes: what a client asks to run, and the job it gets back.

A job is long work done away from the request: a workspace map (thesis §5.4), a
skill's transfer to another arm (§5.3), the food-acquisition ablation (§3.4) or the
plating evaluation over seeded layouts (§5.5). Its ``progress`` is the finished share [0, 1];
``timeout_s`` [s] bounds one attempt.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, Field

from forkful.server.schemas.core import STRICT
from forkful.server.schemas.skills import MAX_ID, SkillTransferCreate

JobKind = Literal["workspace-map", "transfer", "ablation", "plating-evaluation"]
JobState = Literal["queued", "running", "done", "failed"]


TIMEOUT_HELP = ("one attempt's limit [s]: checked at each progress step (a map's row, a "
                "trial, a layout), so an attempt ends within one step past it; a queue "
                "worker also kills the attempt's process past it")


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
    timeout_s: float = Field(default=900, ge=10, le=3600, description=TIMEOUT_HELP)


class TransferJobCreate(SkillTransferCreate):
    """A derived skill for another robot, made by a job (the transfer route's body)."""

    skill_id: int = Field(ge=1, le=MAX_ID, description="the skill to move")
    timeout_s: float = Field(default=300, ge=10, le=3600, description=TIMEOUT_HELP)


class AblationCreate(BaseModel):
    """Feedback and random scoop locations against none, in simulated food."""

    model_config = STRICT
    food: Literal["rice", "nuts", "both"] = "both"
    bites: int = Field(default=20, ge=2, le=100, description="bites per trial")
    trials: int = Field(default=3, ge=1, le=20)
    seed: int = Field(default=0, ge=0, le=2**31)
    timeout_s: float = Field(default=1800, ge=10, le=3600, description=TIMEOUT_HELP)


class PlatingEvaluationCreate(BaseModel):
    """The caprese plating task over seeded layouts, with or without the rotation search."""

    model_config = STRICT
    slices: int = Field(default=6, ge=1, le=8, description="slices on the board")
    pattern: Literal["ring", "row"] = "ring"
    layouts: int = Field(default=5, ge=1, le=200, description="layouts, seeds seed..seed+K-1")
    seed: int = Field(default=0, ge=0, le=2**31)
    rotation: bool = Field(default=True, description="turn the pickup about each slice")
    timeout_s: float = Field(default=1800, ge=10, le=3600, description=TIMEOUT_HELP)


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
    worker: str = Field(description="host:pid of the process running its last attempt")
    timeout_s: float
    runner: Literal["in-process", "queue"] = Field(
        description="run in the server's process (SQLite) or by `forkful worker` processes")
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    events_url: str = Field(description="Server-Sent Events of every job's progress")
