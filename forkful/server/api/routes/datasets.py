"""Sessions and skills as datasets: LeRobot (zipped folder), MCAP, JSON or CSV downloads."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response

from forkful.server.api.deps import HeavyDep, ServiceDep, SessionId
from forkful.server.api.routes.skills import SkillId, SkillsDep
from forkful.server.services import dataset_files

router = APIRouter(tags=["datasets"])
FORMAT_HELP = ("lerobot: a LeRobot v3.0 dataset folder, zipped; mcap: for Foxglove; json or "
               "csv: every episode's samples and label")
Format = Annotated[Literal["lerobot", "mcap", "json", "csv"], Query(description=FORMAT_HELP)]
_DOWNLOAD = {200: {"content": {"application/zip": {}, "application/octet-stream": {},
                               "application/json": {}, "text/csv": {}}}}


def _download(body: bytes, media: str, name: str) -> Response:
    return Response(body, media_type=media,
                    headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/sessions/{session_id}/dataset", response_class=Response, responses=_DOWNLOAD)
async def session_dataset(session_id: SessionId, service: ServiceDep, heavy: HeavyDep,
                          format: Format = "lerobot") -> Response:
    """The demonstration and every proposal as episodes, each with the caretaker's label
    as its success, and its δ, failure intervals and reason."""
    task = dataset_files.session_task(service, session_id)
    return _download(*await heavy.run(dataset_files.as_bytes, service, [session_id],
                                      format, task))


@router.get("/skills/{skill_id}/dataset", response_class=Response, responses=_DOWNLOAD)
async def skill_dataset(skill_id: SkillId, skills: SkillsDep, service: ServiceDep,
                        heavy: HeavyDep,
                        format: Format = "lerobot") -> Response:
    """Every session improving the skill, as one dataset of episodes."""
    skill = skills.get(skill_id)
    return _download(*await heavy.run(dataset_files.as_bytes, service, skill.sessions,
                                      format, skill.name))
