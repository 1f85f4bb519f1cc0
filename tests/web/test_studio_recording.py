"""Recording in the studio, through the same callbacks its buttons and gizmo call."""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
import viser
from server_process import free_port

from forkful.server.bootstrap import bootstrap, open_database
from forkful.server.config import Settings
from forkful.server.services.teaching_service import TeachingService
from forkful.web.studio.studio import Studio


def test_record_save_and_start_a_session(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    bootstrap(db, settings)
    service = TeachingService(db)
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    studio = Studio(server, service).open_view(server)
    try:
        studio.recording.start()
        assert studio.sim is not None and studio.sim.teach_mode
        assert studio.recording.gizmo is not None
        assert len(studio.recording.sliders) == 5  # Pepper's arm
        model = studio.robot_view.model
        start = model.fk(studio.sim.read_state().q)
        for k in range(12):  # drag the gizmo 6 cm forwards over about half a second
            target = start.copy()
            target[0, 3] += 0.005 * k
            studio.recording.on_gizmo(target)
            time.sleep(0.05)
        studio.recording.on_sliders(list(studio.sim.read_state().q + 0.01))
        studio.recording.stop()
        samples = studio.recording.recorder.samples
        assert samples >= 6  # 20 Hz for ~0.6 s
        demo_id = studio.recording.save()
        assert demo_id is not None
        demo = service.get_demonstration(demo_id)
        assert demo.source == "kinesthetic" and demo.robot == "pepper_left_arm"
        assert demo.n == samples
        moved = np.array(demo.positions)
        assert np.abs(moved[-1] - moved[0]).max() > 0.01  # the arm really moved
        sessions = service.list_sessions()
        assert sessions[0].demonstration_id == demo_id  # a session started on it
        assert studio.session.demonstration_id == demo_id  # and the studio shows it
        assert studio.recording.gizmo is None and studio.recording.sliders == []
        assert not studio.sim.teach_mode
    finally:
        studio.studio.close()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            server.stop()


def test_demonstration_ghost_follows_the_replay(tmp_path: Path) -> None:
    from forkful.robots.simulation.replay import sample

    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    bootstrap(db, settings)
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    studio = Studio(server, TeachingService(db)).open_view(server)
    try:
        studio.playing.value = False  # else the replay loop moves the ghost on meanwhile
        studio.ghost_box.value = True
        studio._update_ghost(3.0)
        assert studio.ghost is not None
        np.testing.assert_allclose(studio.ghost.q, sample(*studio.demo_samples, 3.0))
        studio.ghost_box.value = False
        studio._update_ghost(3.0)
        assert studio.ghost is None
    finally:
        studio.studio.close()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            server.stop()
