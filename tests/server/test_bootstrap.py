from __future__ import annotations

from pathlib import Path

import numpy as np
from sqlalchemy import func, select

from forkful.robots.models.registry import skill_robot
from forkful.robots.simulation.layouts import layout_for
from forkful.robots.simulation.safety import SafetyChecker
from forkful.server.auth.tokens import Authenticator
from forkful.server.bootstrap import bootstrap, open_database
from forkful.server.config import Settings
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.models import DemonstrationRow, SessionRow, TokenRow


def test_first_start_seeds_once(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    first = bootstrap(db, settings)
    assert first.admin_token and first.admin_token.startswith("fk_")
    assert first.sample_session_id is not None
    token = Authenticator(db, 10).authenticate(f"Bearer {first.admin_token}", "test")
    assert token.role == "admin"
    again = bootstrap(db, settings)
    assert again.admin_token is None and again.sample_session_id is None
    with db.read() as s:
        assert s.scalar(select(func.count()).select_from(DemonstrationRow)) == 1
        assert s.scalar(select(func.count()).select_from(SessionRow)) == 1
        assert s.scalar(select(func.count()).select_from(TokenRow)) == 1
    assert (tmp_path / "forkful.db").is_file()


def test_sample_data_is_a_kinesthetic_pepper_session(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    bootstrap(db, settings)
    service = TeachingService(db)
    assert [r.name for r in service.list_robots()] == ["kinova_mico", "niryo_one",
                                                      "niryo_one_v2", "pepper_left_arm", "ur5"]
    (demo,) = service.list_demonstrations()
    assert demo.robot == "pepper_left_arm" and demo.source == "generated"  # not an arm's
    full = service.get_demonstration(demo.id)
    q = np.array(full.positions)
    moving = (np.abs(np.diff(q, axis=0)) > 1e-3).sum(axis=1)
    # Joints move a few at a time while friction holds the rest (thesis Fig. 4.6); only
    # the drag through the rice moves three at once, for about 2 s.
    assert moving.max() == 3 and (moving == 3).sum() / 20.0 < 2.5
    assert (moving == 0).mean() > 0.1  # and the hand pauses
    assert 1.0 < demo.roughness < 100.0  # thesis's Pepper demonstration: 9.78
    # It serves: down into the rice container and out over the target bowl, in reach.
    model = skill_robot("pepper_left_arm")  # where its spoon's tip goes
    tips = np.array([model.fk(row)[:3, 3] for row in q])
    container, target = (o for o in layout_for("pepper_left_arm").objects)
    low = tips[np.argmin(tips[:, 2])]
    assert np.linalg.norm(low[:2] - container.xy) < container.radius
    assert np.linalg.norm(tips[-1, :2] - target.xy) < target.radius
    assert SafetyChecker("pepper_left_arm").check(np.array(full.times), q).ok
    (session,) = service.list_sessions()
    assert session.delta0 == 0.1 and session.current_proposal.delta == 0.1


def test_admin_token_from_a_secret_file(tmp_path: Path) -> None:
    (tmp_path / "secret").write_text("fk_from_the_secret\n")
    settings = Settings(data_dir=tmp_path, admin_token_file=tmp_path / "secret", seed=False)
    db = open_database(settings)
    first = bootstrap(db, settings)
    assert first.admin_token == "fk_from_the_secret" and first.admin_token_from_settings
    assert first.sample_session_id is None
    assert Authenticator(db, 10).authenticate("Bearer fk_from_the_secret", "x").role == "admin"
