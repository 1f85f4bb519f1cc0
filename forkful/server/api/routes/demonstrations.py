"""Demonstrations: JSON bodies or uploaded files (CSV, JSON, plain text)."""

from __future__ import annotations

import json
from typing import Any

from fastapi import APIRouter, Request
from pydantic import TypeAdapter, ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile

from forkful.errors import ForkfulError
from forkful.robots.models.utensils import SKILL_UTENSIL, UTENSILS
from forkful.server.api.deps import AdminDep, DemoId, HeavyDep, ServiceDep
from forkful.server.api.heavy_work import HeavyWork
from forkful.server.schemas.core import (
    DemonstrationCombine,
    DemonstrationCreate,
    DemonstrationPublic,
    DemonstrationSummary,
    Name,
)
from forkful.server.services.safety_service import own_failure_note
from forkful.skills.skill_transfer import TransferPlace
from forkful.teaching.formats import bag_upload, human_fork
from forkful.teaching.formats.trajectory_io import FORMATS, parse_trajectory
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.task_frame import SCOOP_BOTTOM
from forkful.teaching.trajectory import Source, Trajectory
from forkful.transfer.pose_demonstration import place_human_demonstration, poses_to_joints

router = APIRouter(prefix="/demonstrations", tags=["demonstrations"])
_NAME = TypeAdapter(Name)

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
                    "kind": {"type": "string", "enum": ["joint", "pose"]},
                    "source": {"type": "string", "enum": ["upload", "kinesthetic"],
                               "description": "kinesthetic: the arm itself made it"},
                    "arm": {"type": "integer", "minimum": 0, "maximum": 15,
                            "description": "which arm of a two-arm pose file"},
                    "food_x": {"type": "number", "description": "place the poses here [m]"},
                    "food_y": {"type": "number"},
                    "utensil": {"type": "string", "enum": ["spoon", "fork"],
                                "description": "the tip tool poses are (kind=pose); "
                                               "default spoon"},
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


def _form_int(form: Any, key: str, low: int, high: int) -> int | None:
    raw = form.get(key)
    if raw in (None, ""):
        return None
    try:
        value = int(str(raw))
    except ValueError:
        raise ForkfulError(f"the '{key}' field is a whole number in {low}..{high}") from None
    if not low <= value <= high:
        raise ForkfulError(f"the '{key}' field is a whole number in {low}..{high}")
    return value


def _form_number(form: Any, key: str, low: float, high: float, what: str) -> float | None:
    """A number field within [low, high] (None when absent); the error says ``what``."""
    raw = form.get(key)
    if raw in (None, ""):
        return None
    try:
        value = float(str(raw))
    except ValueError:
        value = float("nan")
    if not low <= value <= high:
        raise ForkfulError(f"the '{key}' field is {what}")
    return value


def _form_float(form: Any, key: str) -> float | None:
    return _form_number(form, key, -10.0, 10.0, "a position in metres, within ±10")


def _form_seconds(form: Any, key: str) -> float | None:
    return _form_number(form, key, 0.0, 1e7, "a time in seconds from the topic's first "
                                             "message, 0 or more")


async def _from_form(request: Request, heavy: HeavyWork) -> Trajectory:
    """A joint demonstration from an uploaded file. Tool poses (``kind=pose``, one arm of
    a two-arm file with ``arm``) become joints of ``robot`` through the transfer
    pipeline: replayed where they were recorded, or placed at ``food_x``, ``food_y``.
    ``format=bag`` reads a ROS bag or MCAP file (``topic``, ``start``, ``end``,
    ``decimate``, ``joint_map``; for poses ``frame`` of ``/tf``)."""
    form = await request.form()
    upload, fmt = form.get("file"), form.get("format")
    if not isinstance(upload, UploadFile):
        raise ForkfulError("the upload needs a 'file' field with the trajectory file")
    if fmt not in (*FORMATS, "bag"):
        raise ForkfulError(f"the 'format' field must be one of: {', '.join(FORMATS)}, bag")
    kind = str(form.get("kind") or "joint")
    if kind not in ("joint", "pose"):
        raise ForkfulError("the 'kind' field is joint (joint angles) or pose (tool poses)")
    arm = _form_int(form, "arm", 0, 15)
    food = (_form_float(form, "food_x"), _form_float(form, "food_y"))
    if (food[0] is None) != (food[1] is None):
        raise ForkfulError("give both food_x and food_y, or neither")
    robot = form.get("robot") or None
    utensil = str(form.get("utensil") or SKILL_UTENSIL)
    if utensil not in UTENSILS:
        raise ForkfulError(f"the 'utensil' field is the one whose tip tool poses are: "
                           f"{', '.join(UTENSILS)}")
    source = str(form.get("source") or "upload")
    if source not in ("upload", "kinesthetic"):
        raise ForkfulError("the 'source' field is upload, or kinesthetic for a recording the "
                           "arm itself made (moved by hand)")
    name = str(form.get("name") or upload.filename or "upload")
    try:
        _NAME.validate_python(name)  # the same rule as every name in a JSON body
    except ValidationError:
        raise ForkfulError("name: at most 200 characters, one line, no control characters"
                           ) from None
    raw = await upload.read()
    if fmt == "bag":
        default_topic = "/joint_states" if kind == "joint" else "/tool_pose"
        frame = str(form.get("frame") or "") or None
        topic = str(form.get("topic") or ("/tf" if frame else default_topic))
        traj = await heavy.run_apart(
            bag_upload.read_upload, raw, str(upload.filename or "upload.bag"), kind,
            str(robot) if robot else None, topic,
            (_form_seconds(form, "start"), _form_seconds(form, "end")),
            _form_int(form, "decimate", 1, 10_000) or 1, str(form.get("joint_map") or ""),
            frame, Source(source), name)
    else:
        for key in ("topic", "decimate", "joint_map", "frame"):
            if form.get(key):
                raise ForkfulError(f"the '{key}' field is for format=bag only")
        if arm is not None and fmt != "text":
            raise ForkfulError(f"the 'arm' field picks one arm of a two-arm text file "
                               f"(format=text); a {fmt} file has one")
        traj = parse_trajectory(raw, str(fmt), kind=kind, arm=arm,  # type: ignore[arg-type]
                                robot=str(robot) if robot else None, name=name,
                                source=source)
        cut = (_form_seconds(form, "start"), _form_seconds(form, "end"))
        if isinstance(traj, PoseTrajectory) and traj.frame == human_fork.FRAME:
            if source == "kinesthetic":
                raise ForkfulError("a human_fork file is a person's fork, not the arm's own "
                                   "recording: leave 'source' out")
            if form.get("kind") == "joint":
                raise ForkfulError("a human_fork file holds a person's fork poses: kind is "
                                   "pose (or leave it out)")
            if not robot:
                raise ForkfulError("add a 'robot' field: the arm this person's motion is "
                                   "placed on")
            return await heavy.run(_placed_human, human_fork.window(traj, *cut), str(robot),
                                   None if food[0] is None else food, utensil)
        if cut != (None, None):
            raise ForkfulError("'start' and 'end' cut a bag or a human_fork recording; a "
                               f"{fmt} file is taken whole")
        if form.get("kind") == "pose" and not isinstance(traj, PoseTrajectory):
            raise ForkfulError(f"kind=pose, but this {fmt} file holds joint columns; a pose "
                               "CSV's header is t,x,y,z,qw,qx,qy,qz")
        if form.get("kind") == "joint" and isinstance(traj, PoseTrajectory):
            raise ForkfulError(f"kind=joint, but this {fmt} file holds tool poses")
    if form.get("utensil") and not isinstance(traj, PoseTrajectory):
        raise ForkfulError("the 'utensil' field is for tool poses (kind=pose) only")
    if isinstance(traj, PoseTrajectory):
        if not robot:
            raise ForkfulError("this file holds tool poses: add a 'robot' field to turn them "
                               "into that robot's joints")
        return await heavy.run(poses_to_joints, traj, str(robot), Source(source),
                               None if food[0] is None else food, utensil)
    if traj.robot is None:
        raise ForkfulError("say which robot recorded it: add a 'robot' field")
    if traj.space != "joint":
        traj = traj.replace(space="joint")
    return traj


def _placed_human(poses: PoseTrajectory, robot: str, food: tuple[float, float] | None,
                  utensil: str) -> Trajectory:
    """A person's fork motion placed on ``robot`` at ``food`` (default: its dish)."""
    place = TransferPlace.at(robot, food)
    placed = place_human_demonstration(poses, robot, (float(place.xy[0]), float(place.xy[1])),
                                       place.config(SCOOP_BOTTOM), utensil)
    note = placed.describe()
    if place.dish is not None:
        note += f" (at {robot}'s {place.dish.name}, the default)"
    return placed.trajectory.replace(meta={**placed.trajectory.meta, "placed": note})


@router.post("", response_model=DemonstrationSummary, status_code=201, openapi_extra=_UPLOAD_DOC)
async def create_demonstration(request: Request, service: ServiceDep, heavy: HeavyDep,
                               _admin: AdminDep) -> DemonstrationSummary:
    """Store a demonstration from a JSON body, or a multipart upload with a ``format``
    (and for tool poses ``kind=pose``, ``arm``, ``robot``, optionally ``food_x``/``food_y``)."""
    content_type = request.headers.get("content-type", "")
    if content_type.startswith("multipart/form-data"):
        traj = await _from_form(request, heavy)
        stored = await run_in_threadpool(service.add_demonstration, traj)
        stored.placed = traj.meta.get("placed")
        if traj.robot and traj.source is not Source.KINESTHETIC:
            stored.own_check = await run_in_threadpool(
                _own_check, request.app.state.safety, traj)
        return stored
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


def _own_check(safety: Any, traj: Trajectory) -> dict[str, Any]:
    """A recording's own simulation check, so an upload says at once when even the
    demonstration fails (every proposal near it would, and nothing else would say why)."""
    assert traj.robot is not None
    safe, reason = safety.check_now(traj.robot, traj.times - traj.times[0], traj.positions,
                                    performed=False)
    return {"safe": safe, "reason": reason,
            "advice": "" if safe else own_failure_note(reason)}


@router.post("/topics", response_model=list[dict[str, Any]])
async def bag_topics(request: Request, heavy: HeavyDep, _admin: AdminDep
                     ) -> list[dict[str, Any]]:
    """The topics of an uploaded ROS bag or MCAP file (multipart ``file``: a ``.bag``, an
    ``.mcap`` or a ``.zip`` of a ROS 2 bag folder), with their types and message counts,
    to pick one for the upload."""
    form = await request.form()
    upload = form.get("file")
    if not isinstance(upload, UploadFile):
        raise ForkfulError("the upload needs a 'file' field with the bag")
    return await heavy.run_apart(bag_upload.upload_topics, await upload.read(),
                           str(upload.filename or "upload.bag"))


@router.post("/combine", response_model=DemonstrationPublic, status_code=201)
async def combine_demonstrations(body: DemonstrationCombine, service: ServiceDep, heavy: HeavyDep,
                           _admin: AdminDep) -> DemonstrationPublic:
    """Several demonstrations of one task made one reference (a new demonstration, source
    ``combined``): aligned in time, averaged, with a per-sample spread that weights its
    sessions' distance. A demonstration that does not fit is flagged, not averaged in."""
    return await heavy.run(service.combine_demonstrations, body.demonstration_ids, body.name)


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
