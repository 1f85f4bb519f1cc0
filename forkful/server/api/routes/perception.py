"""Perception over HTTP: find food by colour in an uploaded image; pixels to table points."""

from __future__ import annotations

from typing import Annotated, Any

import cv2
import numpy as np
from fastapi import APIRouter, Request
from pydantic import BaseModel, ConfigDict, Field, FiniteFloat
from starlette.datastructures import UploadFile

from forkful.perception.camera import PinholeCamera, locate_on_table
from forkful.perception.segmentation import ImageTooLargeError, PerceptionError, image_size
from forkful.server.api import perception_work
from forkful.server.api.deps import AdminDep, HeavyDep, SettingsDep
from forkful.server.config import Settings

router = APIRouter(prefix="/perception", tags=["perception"])

_DETECT_DOC: dict[str, Any] = {"requestBody": {"required": True, "content": {
    "multipart/form-data": {"schema": {
        "type": "object", "required": ["image", "background"],
        "properties": {
            "image": {"type": "string", "format": "binary"},
            "background": {"type": "string", "format": "binary",
                           "description": "a tiny image of the table (repeatable)"},
            "sample_tomato": {"type": "string", "format": "binary",
                              "description": "one field sample_<class> per food class"},
            "roi": {"type": "string", "description": "x,y;x,y;... [px]"},
        }}}}}}


MAX_FILES = 64  # image files in one perception request


async def _files(form: Any, settings: Settings) -> dict[str, list[tuple[str, bytes]]]:
    """The uploaded files of ``form`` by field, each as (label, bytes). Nothing is decoded
    here, but every image's size is read from its header, and together they must stay
    within ``settings.max_request_pixels`` (one image within ``max_image_pixels``): what
    a request may cost in decoded memory is known before anything is decoded."""
    out: dict[str, list[tuple[str, bytes]]] = {}
    total, count = 0, 0
    for key, value in form.multi_items():
        if isinstance(value, UploadFile):
            count += 1
            if count > MAX_FILES:
                raise PerceptionError(f"at most {MAX_FILES} image files in one request")
            label = f"{key} ({value.filename or 'upload'})"
            data = await value.read()
            if data:
                width, height = image_size(data, label)
                total += width * height
                if total > settings.max_request_pixels:
                    raise ImageTooLargeError(
                        f"the images of this request add up to more than "
                        f"{settings.max_request_pixels} pixels (at {label}); send fewer or "
                        "smaller images")
            out.setdefault(key, []).append((label, data))
    return out


@router.post("/detect", openapi_extra=_DETECT_DOC)
async def detect(request: Request, _admin: AdminDep, heavy: HeavyDep,
                 settings: SettingsDep) -> dict[str, Any]:
    """Food instances in ``image``, taught by ``sample_<class>`` and ``background`` images;
    each class's largest is its target, and blobs of a food's colour but many times the
    size of its other items are listed in ``rejected``, with why, never targets."""
    form = await request.form()
    files = await _files(form, settings)
    if "image" not in files:
        raise PerceptionError("send the camera image as a file field named 'image'")
    classes = sorted(k[len("sample_"):] for k in files
                     if k.startswith("sample_") and len(k) > len("sample_"))
    if not classes:
        raise PerceptionError("teach at least one class: a file field sample_<class>")
    roi_text = form.get("roi")
    corners = None
    if isinstance(roi_text, str) and roi_text.strip():
        try:
            corners = np.array([[float(v) for v in c.split(",")] for c in roi_text.split(";")])
            assert corners.ndim == 2 and corners.shape[1] == 2 and len(corners) <= 1000
            assert np.all(np.isfinite(corners))
        except (ValueError, AssertionError):
            raise PerceptionError("roi takes x,y;x,y;... pixel corners (at most 1000)"
                                  ) from None
    return await heavy.run_apart(perception_work.detect, files, classes, corners,
                                 settings.max_image_pixels)


Row3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
Row4 = Annotated[list[FiniteFloat], Field(min_length=4, max_length=4)]
Pixel = Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)]


class CameraModel(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    K: list[Row3] = Field(min_length=3, max_length=3, description="3x3 [px]")
    width: int = Field(gt=0, le=20000)
    height: int = Field(gt=0, le=20000)
    dist: list[FiniteFloat] = Field(default_factory=lambda: [0.0] * 5, min_length=4,
                                    max_length=8, description="k1 k2 p1 p2 [k3 [k4 k5 k6]]")


class LocateRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    camera: CameraModel
    T_world_camera: list[Row4] = Field(min_length=4, max_length=4,
                                       description="4x4, OpenCV camera axes")
    pixels: list[Pixel] = Field(min_length=1, max_length=10000)
    table_z: FiniteFloat = 0.0
    height: FiniteFloat = Field(default=0.0, description="object centre above the table [m]")


@router.post("/locate")
def locate(body: LocateRequest, _admin: AdminDep) -> dict[str, Any]:
    """World points [m] where the pixels' rays meet the table raised by ``height``."""
    dist = np.array(body.camera.dist, dtype=float)
    if dist.size not in (4, 5, 8):
        raise PerceptionError("dist takes 4, 5 or 8 coefficients (OpenCV order)")
    K = np.array(body.camera.K, dtype=float)
    if abs(np.linalg.det(K)) < 1e-12:
        raise PerceptionError("K must be an invertible camera matrix")
    camera = PinholeCamera(K, body.camera.width, body.camera.height, dist)
    try:
        points = locate_on_table(camera, np.array(body.T_world_camera, dtype=float),
                                 np.array(body.pixels, dtype=float), body.table_z, body.height)
    except cv2.error as exc:
        raise PerceptionError(f"OpenCV cannot use this camera model: {exc.err}") from None
    if not np.all(np.isfinite(points)):
        raise PerceptionError("these pixels do not meet the table with this camera model")
    return {"points": points.tolist()}


Point = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]


class MouthRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    points: list[Point] = Field(min_length=50, max_length=200_000,
                                description="the depth cloud in the robot frame [m]")
    guess: list[Row4] = Field(min_length=4, max_length=4,
                              description="rough T_world_head, 4x4 (head x towards the face)")
    viewpoint: Point = Field(description="where the depth camera is [m]")


@router.post("/mouth")
async def mouth(body: MouthRequest, _admin: AdminDep, heavy: HeavyDep) -> dict[str, Any]:
    """The mouth point [m] and head pose from a depth cloud (ICP to the head model)."""
    return await heavy.run_apart(perception_work.mouth, body.points, body.guess,
                                 body.viewpoint)


class ProxyRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    class_names: list[str] = Field(min_length=1, max_length=1000)
    objects: dict[str, list[list[FiniteFloat]]] = Field(
        description="per known object, its detector score vectors (many images)")
    detections: list[list[FiniteFloat]] = Field(default_factory=list, max_length=1000)


@router.post("/proxy-classes")
async def proxy_classes(body: ProxyRequest, _admin: AdminDep, heavy: HeavyDep
                        ) -> dict[str, Any]:
    """Learn each object's proxy classes; identify the given detections."""
    return await heavy.run_apart(perception_work.proxy_classes, body.class_names,
                                 body.objects, body.detections)


@router.post("/spoon", openapi_extra={"requestBody": {"required": True, "content": {
    "multipart/form-data": {"schema": {"type": "object", "required": ["empty", "image"],
                                       "properties": {
        "empty": {"type": "string", "format": "binary",
                  "description": "the empty spoon before a light background (repeatable)"},
        "image": {"type": "string", "format": "binary"},
        "threshold": {"type": "number", "description": "a tuned 'enough food' score"}}}}}}})
async def spoon(request: Request, _admin: AdminDep, heavy: HeavyDep,
                settings: SettingsDep) -> dict[str, Any]:
    """Food score of a spoon image against empty-spoon calibration images."""
    form = await request.form()
    files = await _files(form, settings)
    if not files.get("empty") or not files.get("image"):
        raise PerceptionError("send one or more 'empty' spoon images and the 'image' to check")
    raw = form.get("threshold")
    try:
        threshold = float(raw) if isinstance(raw, str) and raw.strip() else None
    except ValueError:
        raise PerceptionError("threshold must be a number") from None
    if threshold is not None and not np.isfinite(threshold):
        raise PerceptionError("threshold must be a finite number")
    limit = settings.max_image_pixels
    return await heavy.run_apart(perception_work.spoon, files, threshold, limit)
