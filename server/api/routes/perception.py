"""Perception over HTTP: find food by colour in an uploaded image; pixels to table points."""

from __future__ import annotations

from typing import Annotated, Any

import cv2
import numpy as np
from fastapi import APIRouter, Request
from pydantic import BaseModel, ConfigDict, Field, FiniteFloat
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile

from server.api.deps import TokenDep
from server.perception.camera import PinholeCamera, locate_on_table
from server.perception.segmentation import (
    ColorSegmenter,
    PerceptionError,
    largest_per_class,
    polygon_mask,
)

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


async def _image(upload: UploadFile, what: str) -> np.ndarray:
    data = np.frombuffer(await upload.read(), np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if image is None:
        raise PerceptionError(f"{what} ({upload.filename or 'upload'}) is not an image")
    return image


@router.post("/detect", openapi_extra=_DETECT_DOC)
async def detect(request: Request, _token: TokenDep) -> dict[str, Any]:
    """Food instances in ``image``, taught by ``sample_<class>`` and ``background`` images."""
    form = await request.form()
    image_field = form.get("image")
    if not isinstance(image_field, UploadFile):
        raise PerceptionError("send the camera image as a file field named 'image'")
    samples: dict[str, list[np.ndarray]] = {}
    backgrounds: list[np.ndarray] = []
    for key, value in form.multi_items():
        if not isinstance(value, UploadFile):
            continue
        if key.startswith("sample_") and len(key) > len("sample_"):
            samples.setdefault(key[len("sample_"):], []).append(await _image(value, key))
        elif key == "background":
            backgrounds.append(await _image(value, key))
    if not samples:
        raise PerceptionError("teach at least one class: a file field sample_<class>")
    image = await _image(image_field, "image")
    roi_text = form.get("roi")
    roi = None
    if isinstance(roi_text, str) and roi_text.strip():
        try:
            corners = np.array([[float(v) for v in c.split(",")] for c in roi_text.split(";")])
            assert corners.ndim == 2 and corners.shape[1] == 2
        except (ValueError, AssertionError):
            raise PerceptionError("roi takes x,y;x,y;... pixel corners") from None
        roi = polygon_mask(image.shape[:2], corners)

    def work() -> dict[str, Any]:
        found = ColorSegmenter(samples, backgrounds).instances(image, roi)
        return {"size": [image.shape[1], image.shape[0]],
                "instances": [i.to_dict() for i in found],
                "targets": {k: v.to_dict() for k, v in largest_per_class(found).items()}}

    return await run_in_threadpool(work)


Row3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
Row4 = Annotated[list[FiniteFloat], Field(min_length=4, max_length=4)]
Pixel = Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)]


class CameraModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    K: list[Row3] = Field(min_length=3, max_length=3, description="3x3 [px]")
    width: int = Field(gt=0, le=20000)
    height: int = Field(gt=0, le=20000)
    dist: list[FiniteFloat] = Field(default_factory=lambda: [0.0] * 5, min_length=4,
                                    max_length=8, description="k1 k2 p1 p2 [k3 [k4 k5 k6]]")


class LocateRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    camera: CameraModel
    T_world_camera: list[Row4] = Field(min_length=4, max_length=4,
                                       description="4x4, OpenCV camera axes")
    pixels: list[Pixel] = Field(min_length=1, max_length=10000)
    table_z: FiniteFloat = 0.0
    height: FiniteFloat = Field(default=0.0, description="object centre above the table [m]")


@router.post("/locate")
def locate(body: LocateRequest, _token: TokenDep) -> dict[str, Any]:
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
