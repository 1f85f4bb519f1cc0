"""Server settings (pydantic-settings): command-line flags override ``FORKFUL_*`` variables.

- data dir: ``FORKFUL_DATA_DIR``, default ``./forkful-data``
- database: ``FORKFUL_DATABASE_URL``, default ``sqlite:///<data dir>/forkful.db``
- upload limit: ``FORKFUL_MAX_UPLOAD_BYTES``, default 10 MiB; image pixels
  ``FORKFUL_MAX_IMAGE_PIXELS``, default 25 megapixels
- reverse proxies: ``FORKFUL_TRUSTED_PROXIES``, ``FORKFUL_ALLOWED_ORIGINS`` (JSON lists)
- safety check: ``FORKFUL_SAFETY_VELOCITY_SCALE`` / ``..._ACCELERATION_SCALE`` (1.0)
- a studio of its own process: ``FORKFUL_STUDIO_UPSTREAM`` (ws://host:port)
- jobs and safety checks: ``FORKFUL_JOBS`` (auto: in process on SQLite, on the
  PostgreSQL queue for ``forkful worker`` otherwise; or in-process, queue)
- database password: ``FORKFUL_DATABASE_PASSWORD_FILE`` (a compose secret), if any
- initial admin token: ``FORKFUL_ADMIN_TOKEN`` or ``FORKFUL_ADMIN_TOKEN_FILE`` (a compose
  secret); otherwise one is generated and printed once
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

if TYPE_CHECKING:
    from forkful.robots.simulation.safety_rules import SafetyConfig


class Settings(BaseSettings):
    """Everything the server and the CLI need to find their data and behave."""

    model_config = SettingsConfigDict(env_prefix="FORKFUL_", extra="ignore")

    data_dir: Path = Field(default=Path("forkful-data"), description="where SQLite and files live")
    database_url: str | None = Field(default=None, description="SQLAlchemy URL; default SQLite")
    database_password_file: Path | None = Field(
        default=None, description="a file holding the database password (a compose secret)")
    host: str = "127.0.0.1"
    port: int = 8000
    public_url: str | None = Field(
        default=None, description="base URL put in share links (default http://host:port)")
    max_upload_bytes: int = Field(default=10 * 1024 * 1024, gt=0)
    max_image_pixels: int = Field(default=25_000_000, gt=0, le=200_000_000,
                                  description="largest image decoded [pixels] (header check)")
    max_request_pixels: int = Field(
        default=30_000_000, gt=0, le=400_000_000, description=(
            "all the images of one perception request together [pixels], checked from "
            "their headers before any is decoded"))
    worker_memory_mb: int = Field(
        default=3072, ge=512, le=1_048_576, description=(
            "[MiB] address space of one heavy-work process (images, clouds, bags); two run "
            "at once, so a deployment's heavy work stays within twice this"))
    admin_token: str | None = Field(default=None, description="initial admin token (compose)")
    admin_token_file: Path | None = None
    share_expires_hours: float = Field(default=8.0, gt=0)
    auth_failures_per_minute: int = Field(
        default=20, gt=0, description="failed token attempts one address may make a minute")
    trusted_proxies: list[str] = Field(
        default_factory=list, description="addresses of reverse proxies whose "
        "X-Forwarded-For is believed (JSON list); none by default")
    allowed_origins: list[str] = Field(
        default_factory=list, description="other origins whose pages may open the studio's "
        "WebSocket, e.g. [\"https://care.example.org\"] behind a proxy")
    sse_per_address: int = Field(default=10, ge=1, le=10_000,
                                 description="open event streams one address may hold")
    sse_total: int = Field(default=1000, ge=1, le=1_000_000,
                           description="open event streams in all")
    seed: bool = Field(default=True, description="seed sample data into an empty database")
    studio_port: int | None = Field(
        default=None, description="the studio's viser port on loopback, if it runs")
    jobs: Literal["auto", "in-process", "queue"] = Field(
        default="auto", description="where jobs and safety checks run: auto is in this "
        "process on SQLite and on the PostgreSQL queue (`forkful worker`) otherwise")
    studio_upstream: str | None = Field(
        default=None, pattern=r"^wss?://[^\s/?#]+(/[^\s?#]*)?$", description=(
            "the WebSocket address of a `forkful studio` process (e.g. ws://studio:8080); "
            "the API's /studio/ then relays there instead of running a studio itself"))
    queue_stalled_s: float = Field(
        default=60.0, ge=5, le=3600, description="[s] without a heartbeat before a dead "
        "worker's safety checks and jobs are queued again (`forkful worker`)")
    worker_threads: int = Field(default=4, ge=1, le=64,
                                description="threads serving blocking requests")
    lean_routes: bool = Field(default=True, description=(
        "answer plain label and samples requests without FastAPI's dependency solver "
        "(forkful/server/api/lean_route.py); off: every request through it"))
    loop_statements: bool = Field(default=True, description=(
        "PostgreSQL: run a plain label's and samples' statements on the event loop "
        "(forkful/server/services/loop_teaching.py); off: in worker threads"))
    safety_velocity_scale: float = Field(
        default=1.0, gt=0, le=1, description="share of each joint's velocity limit allowed")
    safety_acceleration_scale: float = Field(
        default=1.0, gt=0, le=1, description="share of each joint's acceleration limit allowed")

    def safety_config(self) -> SafetyConfig:
        """The simulation check's limits, scaled as configured."""
        from forkful.robots.simulation.safety_rules import SafetyConfig

        return SafetyConfig(velocity_scale=self.safety_velocity_scale,
                            acceleration_scale=self.safety_acceleration_scale)

    def resolved_database_url(self) -> str:
        """The database URL, defaulting to a SQLite file in the data dir."""
        if self.database_url:
            if self.database_password_file is not None and self.database_password_file.is_file():
                from sqlalchemy.engine import make_url

                password = self.database_password_file.read_text().strip()
                return make_url(self.database_url).set(password=password).render_as_string(
                    hide_password=False)
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'forkful.db').resolve()}"

    def base_url(self) -> str:
        """Where people reach this server, for share links."""
        if self.public_url:
            return self.public_url.rstrip("/")
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        return f"http://{host}:{self.port}"

    def studio_url(self) -> str | None:
        """Where the 3D studio is, when ``forkful serve`` started it: the API's ``/studio/``
        (its viser server listens on loopback only, behind that route)."""
        return (f"{self.base_url()}/studio/" if self.studio_port or self.studio_upstream
                else None)

    def initial_admin_token(self) -> str | None:
        """The admin token given by the deployment (a compose secret), if any."""
        if self.admin_token_file is not None and self.admin_token_file.is_file():
            return self.admin_token_file.read_text().strip() or None
        return self.admin_token
