"""The studio's skills panel: a version replayed in PyBullet beside the one in use."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import viser
from server_process import free_port

from forkful.server.bootstrap import bootstrap, open_database
from forkful.server.config import Settings
from forkful.server.schemas.core import LabelCreate, SessionCreate
from forkful.server.schemas.skills import PromoteCreate, SkillCreate
from forkful.server.services.skill_service import SkillService
from forkful.server.services.teaching_service import TeachingService
from forkful.web.studio.studio import Studio


def test_a_version_replays_beside_the_one_in_use(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    bootstrap(db, settings)
    service = TeachingService(db)
    skills = SkillService(service)
    skills.seed_samples()
    demo = service.list_demonstrations()[0]
    skill = skills.create(SkillCreate(name="serve rice", demonstration_id=demo.id))
    session, _ = service.create_session(SessionCreate(demonstration_id=demo.id,
                                                      safety_check="off", skill_id=skill.id))
    service.label(session.id, 0, LabelCreate(success=True))
    assert skills.promote(session.id, PromoteCreate()).current_version == 2
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    st = Studio(server, service, skills=skills).open_view(server)
    try:
        panel = st.skills
        assert panel is not None
        st.playing.value = False
        st.robot_picker.value = "pepper_left_arm"
        names = list(panel.skill.options)
        assert f"{skill.id}: serve rice" in names
        panel.skill.value = f"{skill.id}: serve rice"
        assert list(panel.version.options) == ["v2 (in use): proposal", "v1: demonstration"]
        panel.version.value = "v1: demonstration"
        text = panel.start()
        assert "serve rice v1" in text and "green arm" in text
        assert len(panel.tracks) == 2 and panel.current_view is not None
        before = st.robot_view.q.copy()
        with st.lock:
            assert panel.update(2.0)  # two seconds of simulated replay
        demo_q = np.array(service.get_demonstration(demo.id).positions)
        assert not np.allclose(st.robot_view.q, before)  # the arm moved along the version
        assert np.abs(st.robot_view.q - demo_q).min(axis=0).max() < 0.05  # near its samples
        assert not np.allclose(panel.current_view.q, st.robot_view.q)  # the other version
        assert len(panel.paths) == 2 and panel.frame_marker is not None
        assert "uses version 1 now" in panel.use_version()
        assert skills.get(skill.id).current_version == 1
        panel.end()
        assert not panel.tracks and panel.current_view is None and not panel.paths
        assert not panel.update(0.1)  # nothing to compare: the studio's replay runs again
        sample = next(s for s in skills.list_skills("pepper_left_arm") if s.name == "scoop")
        panel.skill.value = f"{sample.id}: scoop"
        assert "a pose version" in panel.start() and not panel.tracks  # its tool path only
    finally:
        st.studio.close()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            server.stop()
