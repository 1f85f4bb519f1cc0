"""Request and response bodies: ``*Create`` for what clients send, ``*Public`` for replies.

Numbers in bodies must be finite (``FiniteFloat``): a NaN or infinity is a 422 with a
message, never a stored value. Times are [s], joint positions [rad], δ in the
demonstration's unit.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, model_validator

from forkful.teaching.trajectory import Source

#: Every request body: no unknown keys, and no coercion: "yes" is not a boolean, "0.1"
#: is not a number (an int is still a float).
STRICT = ConfigDict(extra="forbid", strict=True)

Interval = Annotated[list[FiniteFloat], Field(min_length=2, max_length=2,
                                              description="[t0, t1] in seconds, t0 <= t1")]
#: A name: one line of at most 200 characters, no control characters (NUL included).
Name = Annotated[str, Field(max_length=200, pattern=r"^[^\x00-\x1f\x7f]*$",
                            description="at most 200 characters, one line")]
#: Free text: at most 2000 characters, lines allowed, no NUL or other control characters.
Note = Annotated[str, Field(max_length=2000, pattern=r"^[^\x00-\x08\x0b\x0c\x0e-\x1f\x7f]*$")]


class Health(BaseModel):
    status: Literal["ok"] = "ok"
    database: str
    version: str
    events: Literal["local", "listening"] = Field(
        default="local", description="how events reach this replica's streams: in process "
        "(SQLite), or LISTEN/NOTIFY shared with every replica (PostgreSQL)")
    jobs: Literal["in-process", "queue"] = Field(
        default="in-process", description="where jobs and safety checks run")
    workers: int | None = Field(default=None, description=(
        "queue consumers with a heartbeat in the last 30 s (each `forkful worker` runs "
        "two: safety checks and jobs); None in process"))


class RobotPublic(BaseModel):
    name: str
    description: str
    dof: int
    joint_names: list[str]
    lower: list[float] = Field(description="joint lower limits [rad]")
    upper: list[float] = Field(description="joint upper limits [rad]")
    velocity_limits: list[float] = Field(description="[rad/s]")
    acceleration_limits: list[float] = Field(description="[rad/s^2]")
    tool_frame: str


class DemonstrationCreate(BaseModel):
    """A demonstration as JSON: one row of joint positions [rad] per time [s]."""

    model_config = STRICT
    robot: str = Field(description="a name from GET /api/robots", max_length=64)
    joint_names: list[str] | None = Field(default=None, description="default: the robot's")
    times: list[FiniteFloat] = Field(min_length=4, max_length=200_000)
    positions: list[list[FiniteFloat]] = Field(min_length=4, max_length=200_000)
    name: Name = ""
    source: Source = Field(default=Source.UPLOAD, strict=False)  # its value, as text


class DemonstrationSummary(BaseModel):
    id: int
    name: str
    robot: str | None
    source: str
    joint_names: list[str]
    n: int
    dof: int
    duration: float = Field(description="[s]")
    roughness: float = Field(description="sum of squared 2nd derivatives [rad^2/s^3]")
    time_origin: float = Field(default=0.0, description=(
        "the first sample's time as recorded [s] (e.g. a Unix time); times start at 0"))
    created_at: datetime
    deleted: bool
    combination: dict[str, Any] | None = Field(default=None, description=(
        "for a reference combined from several demonstrations: its members' ids, the "
        "flagged ones with why, each one's distance to it and the spread's median and max"))
    placed: str | None = Field(default=None, description=(
        "in an upload's reply, for a person's fork recording (format=human_fork): where "
        "it was placed on the robot, the turn, and how many times slower than the person "
        "it is, for the arm's joint limits"))
    own_check: dict[str, Any] | None = Field(default=None, description=(
        "in an upload's reply, for a file of a known robot not marked kinesthetic: the "
        "demonstration's own simulation check (safe, reason, and what to do if it fails)"))


class DemonstrationPublic(DemonstrationSummary):
    times: list[float]
    positions: list[list[float]]
    spread: list[float] | None = Field(default=None, description=(
        "a combined reference's per-sample spread (its demonstrations' RMS distance)"))


class DemonstrationCombine(BaseModel):
    """Several demonstrations of one task on one robot, made one reference."""

    model_config = STRICT
    demonstration_ids: list[Annotated[int, Field(ge=1, le=2**31)]] = Field(
        min_length=2, max_length=20, description="2 to 20 demonstration ids")
    name: Name = ""


SafetyMode = Literal["auto", "warn", "off"]
SAFETY_MODE_HELP = ("simulation safety check of each proposal: auto = check, and label "
                    "a failing proposal failure (reason: simulation) without asking; "
                    "warn = check and show the reason, the caretaker decides; off = no check")
Safety = Literal["checking", "safe", "unsafe", "skipped"]
SearchMode = Literal["algorithm1", "robust"]
SEARCH_HELP = ("the δ search: algorithm1 (thesis Algorithm 1: double, then bisect, trusting "
               "every answer) or robust (probabilistic bisection: each answer is evidence, "
               "only an observed success that the belief confirms is kept)")


#: A task frame [x, y, z, qw, qx, qy, qz]: the food, bowl or plate a motion acts on.
Frame = Annotated[list[Annotated[FiniteFloat, Field(ge=-10.0, le=10.0)]],
                  Field(min_length=7, max_length=7, description=(
                      "[x, y, z, qw, qx, qy, qz]: position [m] in the robot's base frame "
                      "(each within ±10) and a unit wxyz quaternion"))]

class TeacherCreate(BaseModel):
    """Let the simulated food answer a session's proposals, unattended."""

    model_config = STRICT
    kind: Literal["simulated food"] = "simulated food"
    food: Literal["rice", "nuts"] = "rice"
    required_grams: float | None = Field(default=None, gt=0, le=20, allow_inf_nan=False,
                                         description="default: half of what the "
                                                     "demonstration scoops (thesis §4.3.3)")
    required_share: float | None = Field(default=None, gt=0, le=1, allow_inf_nan=False,
                                         description=(
        "instead of required_grams: the share of the demonstration's grams a proposal "
        "must keep, e.g. 0.8 for a margin over the thesis's 0.5 (the default)"))
    frame: Frame | None = Field(default=None, description=(
        "where the food lies; default: level, just under the demonstration's deepest "
        "tool point"))

    @model_validator(mode="after")
    def _one_requirement(self) -> TeacherCreate:
        if self.required_grams is not None and self.required_share is not None:
            raise ValueError("give required_grams or required_share, not both")
        return self


class SessionCreate(BaseModel):
    model_config = STRICT
    demonstration_id: int = Field(ge=1, le=2**53)
    delta0: float = Field(default=0.1, gt=0, le=1e4, allow_inf_nan=False,
                          description="first δ, in the demonstration's unit (rad), at most 1e4")
    max_iterations: int = Field(default=10, ge=1, le=100)
    endpoint_weight: float = Field(default=100.0, gt=0, le=1e6, allow_inf_nan=False,
                                   description="weight of the first and last samples, ≤ 1e6")
    failure_weight: float = Field(default=10.0, ge=1, le=1e6, allow_inf_nan=False,
                                  description="weight inside failure intervals, 1 to 1e6")
    name: Name = ""
    safety_check: SafetyMode = Field(default="auto", description=SAFETY_MODE_HELP)
    skill_id: int | None = Field(default=None, ge=1, le=2**53, description=(
        "the skill this session improves (same robot); promote then adds to it"))
    teacher: TeacherCreate | None = Field(default=None, description=(
        "an automatic teacher in simulation; default: a person answers"))
    search: SearchMode = Field(default="algorithm1", description=SEARCH_HELP)
    label_error: float | None = Field(default=0.1, gt=0, lt=0.5, allow_inf_nan=False,
                                      description=(
        "robust search: how often an answer is wrong (a wrong tap, a chance failure); "
        "null: estimate it from the answers"))


class SessionUpdate(BaseModel):
    """What can change in a running session."""

    model_config = STRICT
    safety_check: SafetyMode | None = Field(default=None, description=SAFETY_MODE_HELP)
    name: Name | None = None


class ProposalRef(BaseModel):
    n: int
    delta: float
    safety: Safety = "skipped"


class ProposalSummary(BaseModel):
    n: int
    delta: float
    roughness: float = Field(description="[rad^2/s^3]")
    distance: float = Field(description="weighted RMS distance to the demonstration [rad]")
    label: bool | None = Field(description="None until labelled")
    failure_intervals: list[list[float]] = Field(default_factory=list)
    note: str = ""
    reason: str = Field(default="", description="who labelled: teacher | simulation")
    labelled_at: datetime | None = None
    safety: Safety = Field(default="skipped", description=(
        "simulation check: checking until done, then safe or unsafe; skipped when off"))
    safety_reason: str = Field(default="", description=(
        "why it is unsafe, e.g. 'joint_3 exceeds 2.0 rad/s at t = 3.4 s'"))
    grams: float | None = Field(default=None, description=(
        "[g] what the automatic teacher saw it keep in the spoon (None: a person answered)"))


class ProposalPublic(ProposalSummary):
    joint_names: list[str]
    times: list[float]
    positions: list[list[float]]


class SessionPublic(BaseModel):
    id: int
    name: str
    demonstration_id: int
    robot: str | None
    state: Literal["active", "done"]
    iteration: int = Field(description="labels given so far")
    max_iterations: int
    delta0: float
    delta_min: float
    delta_max: float | None
    best_proposal_id: int | None = Field(
        description="number n of the best successful proposal (GET .../proposals/{n}), if any")
    demo_roughness: float
    best_roughness: float = Field(description="best success's roughness, or the demo's")
    current_proposal: ProposalRef | None
    safety_check: SafetyMode = Field(default="auto", description=SAFETY_MODE_HELP)
    model_note: str = Field(default="", description=(
        "said once: contacts the demonstration itself makes in simulation (a fault of the "
        "model or its scene, not held against the proposals)"))
    skill_id: int | None = None
    teacher: dict[str, Any] | None = Field(default=None, description=(
        "the automatic teacher answering (food, required grams, task frame), if any"))
    search: SearchMode = Field(default="algorithm1", description=SEARCH_HELP)
    confidence: str = Field(default="", description=(
        "robust search: its belief, e.g. 'δ* in [0.15, 0.16] with 90% belief'"))
    history: list[ProposalSummary] = Field(default_factory=list)
    created_at: datetime
    updated_at: datetime


class LabelCreate(BaseModel):
    model_config = STRICT
    success: bool
    failure_intervals: list[Interval] | None = Field(
        default=None, max_length=100, description="where it failed, [[t0, t1], ...] [s]")
    note: Note | None = None


class ProposalNext(ProposalSummary):
    """The next proposal without its samples: they never change, so fetch (and cache)
    them once from ``samples_url``."""

    samples_url: str = Field(description=(
        "GET it for joint_names, times and positions; immutable (ETag, cached a year)"))


class ProposalSamples(BaseModel):
    joint_names: list[str]
    times: list[float] = Field(description="[s]")
    positions: list[list[float]] = Field(description="[rad], one row per time")


class LabelResult(BaseModel):
    done: bool
    session: SessionPublic = Field(description=(
        "the session after the label; its history is left out unless samples=inline "
        "(GET the session for it)"))
    next_proposal: ProposalPublic | ProposalNext | None = Field(description=(
        "the next proposal: its metadata and samples_url, or with samples=inline its "
        "samples too"))
    replayed: bool = Field(description="true when this exact label was already recorded")


class ShareCreate(BaseModel):
    model_config = STRICT
    expires_hours: float | None = Field(default=None, gt=0, le=24 * 30, allow_inf_nan=False)


class SharePublic(BaseModel):
    url: str
    token: str
    session_id: int
    expires_at: datetime


class ErrorBody(BaseModel):
    detail: str


Coordinate = Annotated[float, Field(ge=-3.0, le=3.0, allow_inf_nan=False)]


class FeedingStart(BaseModel):
    """A feeding run on a simulated arm (thesis chapter 3)."""

    model_config = STRICT
    robot: Literal["ur5", "niryo_one", "niryo_one_v2", "kinova_mico",
                   "pepper_left_arm"] = "ur5"
    food: Literal["rice", "nuts"] = "rice"
    bites: int = Field(default=3, ge=1, le=50)
    location: Literal["fixed", "random"] = Field(
        default="random", description="scoop at the plate's centre, or uniformly in 6 x 3 cm")
    feedback: bool = Field(default=True, description="re-scoop when the spoon is not full enough")
    required_grams: float = Field(default=3.5, gt=0, le=20, allow_inf_nan=False)
    seed: int = Field(default=0, ge=0, le=2**31)
    speed: float = Field(default=0.08, gt=0, le=0.15, allow_inf_nan=False,
                         description="tool speed between plate and mouth [m/s]")
    mouth: list[Coordinate] | None = Field(
        default=None, min_length=3, max_length=3, description=(
            "[x, y, z] in the base frame [m], each within ±3 m and within the arm's reach "
            "(as for /feeding/mouth); default: the robot's usual"))
    realtime: bool = Field(default=True, description="run at wall-clock speed (to watch it)")
    scoop_version: int | None = Field(default=None, ge=1, le=10_000, description=(
        "the version of the robot's \"scoop\" skill to scoop with; default: its current"))


class FeedingStop(BaseModel):
    model_config = STRICT
    emergency: bool = Field(default=False, description="hold the arm at once (e-stop)")


class MouthUpdate(BaseModel):
    model_config = STRICT
    position: list[Coordinate] = Field(min_length=3, max_length=3, description=(
        "[x, y, z] in the base frame [m], each within ±3 m; the server also checks the "
        "arm's reach and that the mouth moved no faster than 0.5 m/s"))


class FeedingTransition(BaseModel):
    t: float = Field(description="robot time [s]")
    state: str
    note: str = ""


class FeedingPublic(BaseModel):
    running: bool
    robot: str | None
    state: str = Field(description="idle, move_to_plate, scoop, check_spoon, move_to_mouth, "
                                   "wait_for_bite, return, done, stopped, estopped or failed")
    bite: int
    bites: int
    scoops: int
    grams_fed: float = Field(description="[g] eaten so far")
    grams_on_spoon: float = Field(description="[g]")
    target: list[float] = Field(description="tool target [m]")
    mouth: list[float] = Field(description="[m]")
    q: list[float] = Field(description="joint positions [rad]")
    skill: str = Field(default="", description="the scoop skill and version every bite uses")
    scoop_log: list[dict[str, Any]] = Field(default_factory=list, description=(
        "every scoop: its bite, the skill version, the place on the plate [m], grams"))
    log: list[FeedingTransition]


class DriverConnect(BaseModel):
    """Which driver to connect for a robot model, and its options (the config fields)."""

    model_config = STRICT
    type: str = Field(default="sim", max_length=32,
                      description="sim, niryo_serial, ur_rtde, pepper_naoqi or ros_bridge")
    options: dict[str, str | float | int | bool | list[str] | list[float]] = Field(
        default_factory=dict, description="e.g. {\"port\": \"/dev/ttyACM0\"} or {\"host\": ...}")


class DriverPublic(BaseModel):
    type: str
    connected: bool
    q: list[float] = Field(description="joint positions [rad]")
    time: float = Field(description="the robot's clock [s]")
    teach_mode: bool
    error: str = ""
    estopped: bool
    capabilities: dict[str, float | bool]
    motion: dict[str, str] | None
    recording: dict[str, str | int] | None


class RobotStatus(RobotPublic):
    driver: DriverPublic | None = Field(default=None, description="the connected driver, if any")


class TeachMode(BaseModel):
    model_config = STRICT
    enabled: bool


class RecordStart(BaseModel):
    model_config = STRICT
    name: Name = ""
    rate_hz: float = Field(default=20.0, ge=1, le=250, allow_inf_nan=False)


class ExecuteRequest(BaseModel):
    model_config = STRICT
    robot: str | None = Field(default=None, description="default: the session's robot")
    confirm: bool = Field(default=False, description="must be true: the real robot moves")
    hold_to_run: bool = Field(default=False, description=(
        "dead-man mode: POST /api/robots/{name}/heartbeat at least every 0.5 s, or it stops"))


class StopRequest(BaseModel):
    model_config = STRICT
    emergency: bool = Field(default=False, description="latch an e-stop on every driver")


class StopResult(BaseModel):
    stopped: list[str] = Field(description="robots told to stop")
    feeding: str = Field(description="the feeding run's state afterwards")
    plating: str = Field(default="idle", description="the plating run's state afterwards")
