"""Recording a demonstration through the gizmo path, exactly as the studio callback does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.errors import ForkfulError
from forkful.robots.robot import make_robot
from forkful.robots.simulation.sim_robot import SimRobotConfig
from forkful.server.bootstrap import open_database
from forkful.server.config import Settings
from forkful.server.services.teaching_service import TeachingService
from forkful.web.studio.recorder import Recorder


def test_gizmo_recording_becomes_a_stored_demonstration(tmp_path: Path) -> None:
    with make_robot(SimRobotConfig(model="niryo_one")) as robot:
        recorder = Recorder(robot, rate_hz=20.0)
        model = robot.model
        start = model.fk(model.home)
        recorder.start()
        for k in range(40):  # the caretaker drags the tool 8 cm sideways and 4 cm down
            target = start.copy()
            target[1, 3] += 0.002 * k
            target[2, 3] -= 0.001 * k
            q = recorder.drag_to(target)
            assert model.within_limits(q)
            recorder.sample()
        recorder.stop()
        reached = model.fk(robot.read_state().q)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-3
        demo = recorder.trajectory("sideways scoop")
    assert demo.n == 41 and demo.robot == "niryo_one" and demo.source.value == "kinesthetic"
    np.testing.assert_allclose(np.diff(demo.times), 0.05)
    service = TeachingService(open_database(Settings(data_dir=tmp_path)))
    stored = service.add_demonstration(demo)
    back = service.get_demonstration(stored.id)
    assert back.n == 41 and back.source == "kinesthetic" and back.joint_names == list(demo.names)


def test_sliders_and_errors() -> None:
    with make_robot(SimRobotConfig(model="kinova_mico")) as robot:
        recorder = Recorder(robot)
        q = recorder.set_joints(robot.model.upper + 1.0)
        np.testing.assert_allclose(q, robot.model.upper)  # clipped to the limits
        with pytest.raises(ForkfulError, match="at least 4 samples"):
            recorder.trajectory()
    with pytest.raises(ForkfulError, match="rate_hz"):
        Recorder(make_robot(SimRobotConfig(model="ur5")), rate_hz=0)
