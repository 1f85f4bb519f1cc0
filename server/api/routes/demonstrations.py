"""Demonstrations: JSON bodies or uploaded files (CSV, JSON, plain text)."""

from __future__ import annotations

import json
from typing import Any

from fastapi import APIRouter, Request
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile

from forkful.server.api.deps import AdminDep, DemoId, ServiceDep
from forkful.server.api.schemas import (
    DemonstrationCreate,
    DemonstrationPublic,
    DemonstrationSummary,
)
from forkful.server.errors import ForkfulError
from forkful.server.teaching.pose_trajectory import PoseTrajectory
from forkful.server.teaching.trajectory import Trajectory
from forkful.server.teaching.trajectory_io import FORMATS, parse_trajectory

router = APIRouter(prefix="/demonstrations", tags=["demonstrations"])

def _inline(schema: dict[str, Any]) -> dict[str, Any]:
    """A JSON schema with its ``$defs`` substituted in place (OpenAPI cannot see them)."""
    defs = schema.pop("$defs", {})

    def walk(node: Any) -> Any:
        if isinstance(node, dict):
            ref = node.get("$ref", "")
            if ref.startswith("#/$defs/"):
                return walk(defs[ref.rsplit("/", 1)[1]])
            return {k: walk(v) for k, v in node.items()}
        if isinstance(node, list):
            return [walk(v) for v in node]
        return node

    return walk(schema)


_UPLOAD_DOC: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "content": {
            "application/json": {"schema": _inline(DemonstrationCreate.model_json_schema())},
            "multipart/form-data": {"schema": {
                "type": "object",
                "required": ["file", "format"],
                "properties": {
                    "file": {"type": "string", "format": "binary"},
                    "format": {"type": "string", "enum": list(FORMATS)},
                    "robot": {"type": "string"},
                    "name": {"type": "string"},
                },
            }},
        },
    }
}


def _from_json(data: Any) -> Trajectory:
    try:
        body = DemonstrationCreate.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "body"
        raise ForkfulError(f"{where}: {first['msg']}") from None
    return Trajectory(times=body.times, positions=body.positions,
                      names=tuple(body.joint_names or ()), robot=body.robot,
                      source=body.source, space="joint", name=body.name)


async def _from_form(request: Request) -> Trajectory:
    form = await request.form()
    upload, fmt = form.get("file"), form.get("format")
    if not isinstance(upload, UploadFile):
        raise ForkfulError("the upload needs a 'file' field with the trajectory file")
    if fmt not in FORMATS:
        raise ForkfulError(f"the 'format' field must be one of: {', '.join(FORMATS)}")
    robot = form.get("robot") or None
    name = str(form.get("name") or upload.filename or "upload")
    if len(name) > 200 or any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise ForkfulError("name: at most 200 characters, one line, no control characters")
    raw = await upload.read()
    traj = parse_trajectory(raw, str(fmt), robot=str(robot) if robot else None, name=name,
                            source="upload")
    if isinstance(traj, PoseTrajectory):
        raise ForkfulError("a demonstration is a joint trajectory; this file holds tool poses")
    if traj.robot is None:
        raise ForkfulError("say which robot recorded it: add a 'robot' field")
    if traj.space != "joint":
        traj = traj.replace(space="joint")
    return traj


@router.post("", response_model=DemonstrationSummary, status_code=201, openapi_extra=_UPLOAD_DOC)
async def create_demonstration(request: Request, service: ServiceDep,
                               _admin: AdminDep) -> DemonstrationSummary:
    """Store a demonstration from a JSON body, or a multipart upload with a ``format``."""
    content_type = request.headers.get("content-type", "")
    if content_type.startswith("multipart/form-data"):
        traj = await _from_form(request)
    elif content_type.startswith("application/json") or not content_type:
        try:
            data = json.loads(await request.body())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ForkfulError(f"the body is not valid JSON: {exc}") from None
        except RecursionError:
            raise ForkfulError("the body is not valid JSON: nested too deeply") from None
        traj = _from_json(data)
    else:
        raise ForkfulError(f"send application/json or multipart/form-data, not {content_type}")
    return await run_in_threadpool(service.add_demonstration, traj)


@router.get("", response_model=list[DemonstrationSummary])
def list_demonstrations(service: ServiceDep,
                        include_deleted: bool = False) -> list[DemonstrationSummary]:
    return service.list_demonstrations(include_deleted)


@router.get("/{demo_id}", response_model=DemonstrationPublic)
def get_demonstration(demo_id: DemoId, service: ServiceDep) -> DemonstrationPublic:
    return service.get_demonstration(demo_id)


@router.delete("/{demo_id}", response_model=DemonstrationSummary)
def delete_demonstration(demo_id: DemoId, service: ServiceDep,
                         _admin: AdminDep) -> DemonstrationSummary:
    """Soft delete: the demonstration disappears from lists; nothing is erased."""
    return service.delete_demonstration(demo_id)
