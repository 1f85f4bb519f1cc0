from __future__ import annotations

import numpy as np
import pytest

from forkful.robots.robot import make_robot
from forkful.robots.simulation.replay import Replay, sample
from forkful.robots.simulation.sim_robot import SimRobotConfig
from forkful.teaching.worlds.synthetic import kinesthetic_demo


@pytest.mark.parametrize("model", ["ur5", "pepper_left_arm"])
def test_replay_tracks_the_trajectory_at_240_hz(model: str) -> None:
    demo = kinesthetic_demo(n=200, robot=model, rate_hz=20, seed=2, amplitude=0.3, tremor=0.0)
    with make_robot(SimRobotConfig(model=model)) as robot:
        replay = Replay(robot, demo.times, demo.positions, speed=1.0, frame_rate=30)
        frames = replay.run()
        assert replay.done
        assert robot.read_state().time == pytest.approx(demo.duration, abs=2 / 240)
        assert len(frames) == pytest.approx(demo.duration * 30, abs=2)  # 30 frames/s
        err = np.array([np.abs(f.measured - sample(demo.times, demo.positions, f.t)).max()
                        for f in frames])
        assert np.median(err) < 0.01 and err.max() < 0.06  # [rad]


def test_default_speed_is_a_fifth_and_seek_places_the_arm() -> None:
    demo = kinesthetic_demo(n=60, robot="niryo_one", rate_hz=20, seed=4, tremor=0.0)
    with make_robot(SimRobotConfig(model="niryo_one")) as robot:
        replay = Replay(robot, demo.times, demo.positions)
        assert replay.speed == 0.2
        replay.advance(1.0)
        assert replay.t == pytest.approx(0.2, abs=1e-9)
        replay.seek(2.0)
        np.testing.assert_allclose(robot.read_state().q, sample(demo.times, demo.positions, 2.0),
                                   atol=1e-9)
        with pytest.raises(ValueError):
            Replay(robot, demo.times, demo.positions, speed=0)
