"""The FastAPI application: ``create_app(settings)``.

Routes live under ``/api`` (one router per resource), OpenAPI at ``/docs`` and
``/openapi.json``, and the tablet page at ``/``. Project errors become JSON
``{"detail": "..."}`` responses with the status their class names.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import APIRouter, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from forkful import __version__
from forkful.errors import (
    AuthenticationError,
    ConflictError,
    ForkfulError,
    InputTooLargeError,
    MotionError,
    NotFoundError,
    PermissionDeniedError,
    RateLimitedError,
    ServerBusyError,
)
from forkful.robots.robot import RobotConnectionError
from forkful.server.api.heavy_work import HeavyWork
from forkful.server.api.limits import BodySizeLimit, ServerTiming
from forkful.server.api.routes import (
    datasets,
    demonstrations,
    feeding,
    health,
    perception,
    plating,
    proposals,
    robots,
    roles,
    sessions,
    skills,
    stop,
    studio,
)
from forkful.server.api.routes import jobs as jobs_routes
from forkful.server.api.routes.docs import add_docs
from forkful.server.api.samples_cache import SamplesCache
from forkful.server.api.security_headers import SecurityHeaders
from forkful.server.api.sse import StreamSlots
from forkful.server.auth.studio_tickets import RemoteStudio
from forkful.server.auth.tokens import Authenticator
from forkful.server.config import Settings
from forkful.server.events.broker import EventBroker
from forkful.server.events.postgres import PostgresRelay
from forkful.server.jobs.job_queue import make_queue
from forkful.server.services.driver_service import DriverService
from forkful.server.services.feeding_service import FeedingService
from forkful.server.services.plating_service import PlatingService
from forkful.server.services.run_board import RunBoard
from forkful.server.services.safety_service import SafetyService
from forkful.server.services.skill_service import SkillService
from forkful.server.services.stop_everywhere import ORIGIN, obey
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.database import Database
from forkful.server.storage.loop_connections import LoopConnections
from forkful.server.web_files import TABLET_DIR
from forkful.teaching.kernels import load_psps_kernels

STATIC_DIR = TABLET_DIR
#: The order of the API's resources in /docs (whatever order their routes match in).
DOCS_ORDER = ("health", "robots", "demonstrations", "sessions", "proposals", "perception",
              "feeding", "plating", "stop", "jobs", "skills", "datasets", "studio")

_STATUS: list[tuple[type[ForkfulError], int]] = [
    (NotFoundError, 404), (ConflictError, 409), (MotionError, 409), (AuthenticationError, 401),
    (RobotConnectionError, 503), (ServerBusyError, 503), (InputTooLargeError, 413),
    (PermissionDeniedError, 403), (RateLimitedError, 429), (ForkfulError, 422),
]


def _error_response(_request: Request, exc: Exception) -> JSONResponse:
    status = next(code for cls, code in _STATUS if isinstance(exc, cls))
    headers = {}
    if isinstance(exc, AuthenticationError):
        headers["WWW-Authenticate"] = "Bearer"
    if isinstance(exc, RateLimitedError | ServerBusyError):
        headers["Retry-After"] = str(exc.retry_after_s)
    return JSONResponse({"detail": str(exc)}, status_code=status, headers=headers)


def _validation_response(_request: Request, exc: Exception) -> JSONResponse:
    """422 naming each bad field; the input is never echoed (it may be NaN or huge)."""
    assert isinstance(exc, RequestValidationError)
    errors = [{"loc": [str(p) for p in e.get("loc", ())], "msg": str(e.get("msg", "")),
               "type": str(e.get("type", ""))} for e in exc.errors()]
    detail = "; ".join(f"{'.'.join(e['loc'])}: {e['msg']}" for e in errors) or "invalid request"
    return JSONResponse({"detail": detail, "errors": errors}, status_code=422)


def create_app(settings: Settings, db: Database | None = None) -> FastAPI:
    """The app over ``db`` (opened from ``settings`` when not given)."""
    db = db or Database(settings.resolved_database_url())
    db.create_all()
    broker = EventBroker()
    relay = None if db.is_sqlite else PostgresRelay(db, broker)  # replicas hear each other
    broker.relay = relay
    service = TeachingService(db, broker)
    safety = SafetyService(service, settings.safety_config())
    drivers = DriverService(service)
    skill_service = SkillService(service, check=safety.check_now)
    skill_service.seed_samples()  # every arm can feed before anything is taught
    board = None if relay is None else RunBoard(db, broker, ORIGIN)  # runs any replica sees
    feeding_service = FeedingService(broker, skill_service, board)
    plating_service = PlatingService(broker, skill_service, board)
    jobs = make_queue(db, broker, settings, safety, lambda: skill_service)
    obey(broker, drivers, [feeding_service, plating_service])  # STOPs from other processes

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        import asyncio
        import gc

        import anyio.to_thread

        broker.loop = asyncio.get_running_loop()
        # A few worker threads, not 40: requests are CPU-bound under one GIL, and more
        # threads only take turns more often.
        anyio.to_thread.current_default_thread_limiter().total_tokens = settings.worker_threads
        # Before the first request: its label would load them (0.3 s), every other
        # label waiting behind numba's lock (forkful.teaching.kernels).
        await anyio.to_thread.run_sync(load_psps_kernels)
        gc.collect()
        gc.freeze()  # start-up objects never need scanning again: shorter GC pauses
        if relay is not None:
            relay.start()  # listening before the first request: no event is missed
        if not db.is_sqlite and settings.loop_statements:  # this loop's own connections
            _app.state.loop_connections = LoopConnections(db)
        if jobs.runner == "in-process":  # (queue workers re-queue them themselves)
            safety.resume()  # proposals an earlier run left unchecked
        yield
        if _app.state.loop_connections is not None:
            await _app.state.loop_connections.close()
            _app.state.loop_connections = None
        jobs.close()
        if relay is not None:
            relay.close()
        feeding_service.close()
        plating_service.close()
        drivers.close()
        safety.close()
        _app.state.heavy.close()  # the heavy-work processes
        db.dispose()

    app = FastAPI(title="Forkful", version=__version__, lifespan=lifespan, docs_url=None,
                  redoc_url=None, openapi_tags=[{"name": tag} for tag in DOCS_ORDER],
                  description="Teach feeding robots by demonstration; improve them with PSPS.")
    app.state.settings = settings
    app.state.relay = relay
    app.state.service = service
    app.state.safety = safety
    app.state.feeding = feeding_service
    app.state.plating = plating_service
    app.state.drivers = drivers
    app.state.skills = skill_service
    app.state.jobs = jobs
    app.state.auth = Authenticator(db, settings.auth_failures_per_minute)
    app.state.heavy = HeavyWork(memory_mb=settings.worker_memory_mb)
    app.state.samples = SamplesCache()  # the samples a label's reply names, rendered
    app.state.loop_connections = None  # PostgreSQL: the event loop's, from its start
    app.state.streams = StreamSlots(settings.sse_per_address, settings.sse_total)
    api = APIRouter(prefix="/api")
    # Routes are matched in turn: the label and its samples, the hot routes, come first,
    # on the app itself (see add_hot_routes), then the rest of their router.
    proposals.add_hot_routes(app, api.prefix)
    for module in (proposals, health, robots, demonstrations, sessions, perception, feeding,
                   plating, stop, jobs_routes):
        api.include_router(module.router)
    api.include_router(skills.router)
    api.include_router(skills.promote_router)
    api.include_router(roles.router)
    api.include_router(datasets.router)
    api.include_router(studio.api_router)
    app.include_router(api)
    app.include_router(studio.page_router)
    add_docs(app)  # /docs and /redoc, their assets served here (no CDN)
    app.state.studio_gate = None  # set by `forkful serve` when the studio runs here
    if settings.studio_upstream:  # a `forkful studio` process: /studio relays there
        app.state.studio_gate = RemoteStudio(db, settings.studio_upstream)
    app.add_exception_handler(ForkfulError, _error_response)
    app.add_exception_handler(RequestValidationError, _validation_response)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_upload_bytes)
    app.add_middleware(ServerTiming)
    app.add_middleware(SecurityHeaders)
    if STATIC_DIR.is_dir():
        app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="tablet")
    return app


def app_from_environment() -> FastAPI:
    """The app of one of ``forkful serve --workers N``'s processes, its settings from the
    ``FORKFUL_*`` variables the command set (uvicorn's factory)."""
    settings = Settings()
    return create_app(settings, Database(settings.resolved_database_url()))
