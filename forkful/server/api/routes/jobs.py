"""Jobs: long work run away from the request, with progress.

``POST /api/jobs/workspace-maps``, ``/transfers``, ``/ablations`` and
``/plating-evaluations`` (admin) answer 202 with the stored job at once;
``GET /api/jobs/{id}`` reads it (its ``result`` once done) and ``GET /api/jobs/events``
streams every job's changes (open for reading, as the other streams). In process
with SQLite; on the PostgreSQL queue, for ``forkful worker``, otherwise.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Query, Request
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from forkful.errors import ConflictError
from forkful.robots.models.registry import robot_spec
from forkful.server.api.deps import MAX_ID, AdminDep
from forkful.server.api.sse import event_stream
from forkful.server.events.broker import format_event
from forkful.server.jobs.job_queue import JobQueue
from forkful.server.jobs.job_store import CHANNEL
from forkful.server.schemas.jobs import (
    AblationCreate,
    JobPublic,
    JobState,
    PlatingEvaluationCreate,
    TransferJobCreate,
    WorkspaceMapCreate,
)
from forkful.server.services.skill_service import SkillService

router = APIRouter(prefix="/jobs", tags=["jobs"])


async def get_jobs(request: Request) -> JobQueue:
    return request.app.state.jobs


async def get_skills(request: Request) -> SkillService:
    return request.app.state.skills


JobsDep = Annotated[JobQueue, Depends(get_jobs)]
SkillsDep = Annotated[SkillService, Depends(get_skills)]
JobId = Annotated[int, Path(ge=1, le=MAX_ID, description="job id")]


@router.post("/workspace-maps", response_model=JobPublic, status_code=202)
def map_workspace(body: WorkspaceMapCreate, jobs: JobsDep, skills: SkillsDep,
                  admin: AdminDep) -> JobPublic:
    """Map where on the table an arm can pick (as recorded and with rotation)."""
    robot_spec(body.robot)  # 422 naming the valid robots
    if body.skill_id is not None:
        skills.get(body.skill_id)  # 404 for no such skill, before anything is queued
    return jobs.submit("workspace-map", body, admin.id)


@router.post("/transfers", response_model=JobPublic, status_code=202)
def transfer_skill(body: TransferJobCreate, jobs: JobsDep, skills: SkillsDep,
                   admin: AdminDep) -> JobPublic:
    """Move a skill to another arm by the rotation search; the result names the new
    skill (``POST /api/skills/{id}/transfer`` does the same while you wait)."""
    robot_spec(body.robot)
    source = skills.get(body.skill_id)  # 404 for no such skill
    if source.robot == body.robot:
        raise ConflictError(f"skill {body.skill_id} is already {body.robot}'s; a transfer "
                            "moves a skill to another robot")
    return jobs.submit("transfer", body, admin.id)


@router.post("/ablations", response_model=JobPublic, status_code=202)
def run_ablation(body: AblationCreate, jobs: JobsDep, admin: AdminDep) -> JobPublic:
    """The food-acquisition ablation in simulated food (``forkful ablation``)."""
    return jobs.submit("ablation", body, admin.id)


@router.post("/plating-evaluations", response_model=JobPublic, status_code=202)
def evaluate_plating(body: PlatingEvaluationCreate, jobs: JobsDep, admin: AdminDep
                     ) -> JobPublic:
    """The caprese plating task over seeded layouts (``forkful plate --layouts K``)."""
    return jobs.submit("plating-evaluation", body, admin.id)


@router.get("", response_model=list[JobPublic])
def list_jobs(jobs: JobsDep, state: Annotated[JobState | None, Query()] = None
              ) -> list[JobPublic]:
    """The newest 50 jobs, newest first (optionally only those in one state)."""
    return jobs.store.list(state)


@router.get("/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}}}})
async def job_events(request: Request, jobs: JobsDep) -> StreamingResponse:
    """``jobs`` (the newest, with how many queue workers are live) at once, then
    ``queued``, ``running``, ``progress``, ``retrying``, ``done`` and ``failed`` as
    each job changes (results left out: GET the job for its result)."""
    async def first() -> str:
        listed = await run_in_threadpool(jobs.store.list)
        workers = await run_in_threadpool(jobs.workers)
        state = {"jobs": [j.model_dump(mode="json", exclude={"result"}) for j in listed],
                 "runner": jobs.runner, "workers": workers}
        return format_event("jobs", state)

    return await event_stream(jobs.store.broker, CHANNEL, request, first)


@router.get("/{job_id}", response_model=JobPublic)
def get_job(job_id: JobId, jobs: JobsDep) -> JobPublic:
    return jobs.store.get(job_id)
