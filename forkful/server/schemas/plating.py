"""Request and response bodies of ``/api/plating`` (thesis chapter 5)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from forkful.server.schemas.core import STRICT, FeedingTransition


class PlatingStart(BaseModel):
    """A caprese plating run on a simulated UR5 with its fork and wrist camera."""

    model_config = STRICT
    slices: int = Field(default=6, ge=1, le=8, description="slices spread on the board")
    pattern: Literal["ring", "row"] = Field(default="ring",
                                            description="how they are laid on the plate")
    ring_radius: float = Field(default=0.05, ge=0.0, le=0.08, allow_inf_nan=False,
                               description="[m] the ring's radius about the plate's centre")
    row_spacing: float = Field(default=0.04, ge=0.02, le=0.08, allow_inf_nan=False,
                               description="[m] between places of a row")
    seed: int = Field(default=0, ge=0, le=2**31, description="the slices' layout")
    rotation: bool = Field(default=True, description=(
        "turn the pickup about each slice (rotation search); false: as recorded"))
    realtime: bool = Field(default=True, description="run at wall-clock speed (to watch it)")


class PlatingStop(BaseModel):
    model_config = STRICT
    emergency: bool = Field(default=False, description="hold the arm at once (e-stop)")


class PlatingPublic(BaseModel):
    running: bool
    state: str = Field(description="idle, move_to_look, look, locate, plan, skip, approach, "
                                   "turn, lift, carry, release, check, done, stopped, "
                                   "estopped or failed")
    place: int = Field(description="the pattern's place being served (1-based)")
    slices: int
    placed: int
    rotation: bool
    skill: str = Field(description="the pickup skill and version")
    detections: list[dict[str, Any]] = Field(description=(
        "slices on the board in the last frame: class, pixel, area [px], xy [m]"))
    plan: dict[str, Any] = Field(description=(
        "the chosen pickup: slice kind, angle [rad], cost [rad], xy [m], fork-tip path [m]"))
    served: list[dict[str, Any]] = Field(description=(
        "every slice served: place, kind, target and landed [m], error_mm, angle [rad]"))
    skipped: list[dict[str, Any]] = Field(description="slices skipped, with reason codes")
    attempts: list[dict[str, Any]] = Field(default_factory=list, description=(
        "every pickup tried or refused, in order: place, kind, xy [m], outcome (placed, "
        "missed, dropped or skipped) and reason"))
    outcomes: dict[str, int] = Field(default_factory=dict, description=(
        "the attempts by outcome; each one counted once"))
    target: list[float] = Field(description="tool target [m]")
    q: list[float] = Field(description="joint positions [rad]")
    log: list[FeedingTransition]
