"""First start: create the tables, the admin token and the sample data a newcomer sees.

Runs from the CLI (``forkful serve`` and ``forkful token``), never from a request.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy import func, select

from forkful.server.auth.tokens import create_token
from forkful.server.config import Settings
from forkful.server.schemas.core import SessionCreate
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.database import Database
from forkful.server.storage.models import DemonstrationRow, TokenRow
from forkful.teaching.worlds.synthetic import kinesthetic_serving

SAMPLE_DEMO_NAME = "Pepper serves rice (generated kinesthetic demonstration)"


@dataclass
class Bootstrap:
    """What the first start did: the admin token (shown once) and the sample session."""

    admin_token: str | None = None
    admin_token_from_settings: bool = False
    sample_session_id: int | None = None


def open_database(settings: Settings) -> Database:
    """The store named by ``settings``, with its tables created."""
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(settings.resolved_database_url())
    db.create_all()
    return db


def sample_demonstration():
    """Pepper's left arm serving rice (thesis §4.3.3), about 28 s at 20 Hz: into the rice
    container, through the rice, over the target bowl, tipped out; joints moved two at a
    time as a hand guides them (thesis Fig. 4.6)."""
    return kinesthetic_serving(rate_hz=20.0, seed=3, joints_at_once=2, name=SAMPLE_DEMO_NAME)


def bootstrap(db: Database, settings: Settings) -> Bootstrap:
    """Seed an empty store: robots, an admin token, a demonstration and one session."""
    result = Bootstrap()
    service = TeachingService(db)
    service.seed_robots()
    with db.read() as s:
        has_admin = s.scalar(select(func.count()).select_from(TokenRow)
                             .where(TokenRow.role == "admin")) > 0
        has_demos = s.scalar(select(func.count()).select_from(DemonstrationRow)) > 0
    if not has_admin:
        given = settings.initial_admin_token()
        token, _ = create_token(db, "admin", note="first start", token=given)
        result.admin_token = token
        result.admin_token_from_settings = given is not None
    if settings.seed and not has_demos:
        demo = service.add_demonstration(sample_demonstration())
        session, _ = service.create_session(SessionCreate(
            demonstration_id=demo.id, delta0=0.1, max_iterations=6,
            name="Pepper rice serving: smooth the demonstration"))
        result.sample_session_id = session.id
    return result
