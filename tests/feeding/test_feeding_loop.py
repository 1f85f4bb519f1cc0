"""The feeding state machine on a simulated UR5 (real PyBullet, real pose tracker)."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np
import pytest

from forkful.errors import ForkfulError
from forkful.feeding.feeding_loop import FeedingConfig, FeedingLoop
from forkful.robots.robot import make_robot
from forkful.robots.simulation.sim_robot import SimRobot, SimRobotConfig


@pytest.fixture
def robot() -> Iterator[SimRobot]:
    sim = make_robot(SimRobotConfig(model="ur5", control_period=1 / 120, velocity_scale=1.0))
    assert isinstance(sim, SimRobot)
    with sim:
        yield sim


def _states(loop: FeedingLoop) -> list[str]:
    return [e.state for e in loop.status.log]


def test_a_run_scoops_checks_feeds_and_returns(robot: SimRobot) -> None:
    events: list[tuple[str, dict]] = []
    loop = FeedingLoop(robot, FeedingConfig(bites=2), on_event=lambda k, d: events.append((k, d)))
    before = loop.plate.grams
    status = loop.run()
    assert status.state == "done"
    bite = ["move_to_plate", "scoop", "check_spoon", "move_to_mouth", "wait_for_bite", "return"]
    assert _states(loop) == ["move_to_ready", *bite, *bite, "done"]
    assert status.grams_fed > 2 * 3.0  # two good spoonfuls
    assert status.grams_fed == pytest.approx(before - loop.plate.grams)  # from this plate
    assert [d["state"] for k, d in events if k == "state"] == _states(loop)
    assert sum(k == "tick" for k, _ in events) > 100  # 10 Hz over a minute of robot time
    mouth = loop.model.fk(robot.read_state().q)[:3, 3]
    assert np.linalg.norm(mouth - (loop.plate_origin + np.array([0, 0, 0.12]))) < 0.01  # back above


def test_feedback_re_scoops_until_enough_or_the_limit(robot: SimRobot) -> None:
    greedy = FeedingLoop(robot, FeedingConfig(bites=1, required_grams=9.0, max_rescoops=2))
    greedy.run()  # 9 g never fits in the 6 g spoon: every re-scoop is used
    assert greedy.status.scoops == 3
    assert _states(greedy).count("check_spoon") == 3
    assert any("re-scoop" in e.note for e in greedy.status.log)
    blind = FeedingLoop(robot, FeedingConfig(bites=1, required_grams=9.0, feedback=False))
    blind.run()
    assert blind.status.scoops == 1


def test_the_mouth_is_tracked_where_it_moves(robot: SimRobot) -> None:
    loop = FeedingLoop(robot, FeedingConfig(bites=1, bite_delay=0.5))
    moved = np.array([0.25, -0.40, 0.45])
    at_mouth: list[np.ndarray] = []

    def watch(kind: str, data: dict) -> None:
        if kind == "state" and data["state"] == "move_to_mouth":  # moves while on the way
            threading.Thread(target=loop.set_mouth, args=(moved,)).start()
        if kind == "state" and data["state"] == "wait_for_bite":
            at_mouth.append(loop.model.fk(loop.q)[:3, 3])

    loop.on_event = watch
    assert loop.run().state == "done"
    assert loop.status.mouth == moved.tolist()
    assert np.linalg.norm(at_mouth[0] - moved) < 0.002  # the spoon went to the new place


def test_stop_and_estop_end_the_run_and_hold_the_arm(robot: SimRobot) -> None:
    for emergency in (False, True):
        scooping, stopped = threading.Event(), threading.Event()

        def on_event(kind: str, data: dict, scooping=scooping, stopped=stopped) -> None:
            if kind == "state" and data["state"] == "scoop":
                scooping.set()
                stopped.wait(60)  # the run waits in its scoop until this thread stops it

        # On the simulated clock: the stop comes from another thread, in the scoop.
        loop = FeedingLoop(robot, FeedingConfig(bites=3), on_event=on_event)
        thread = threading.Thread(target=loop.run)
        thread.start()
        assert scooping.wait(60)
        loop.estop() if emergency else loop.stop()
        stopped.set()
        thread.join(30)
        assert not thread.is_alive()
        assert loop.status.state == ("estopped" if emergency else "stopped")
        held = robot.read_state().q
        robot.advance(0.5)
        assert np.abs(robot.read_state().q - held).max() < 2e-3  # it holds still
        robot.send(robot.model.home)  # make room for the next round
        for _ in range(400):
            robot.send(robot.model.home)
            robot.advance(1 / 120)


def test_an_unreachable_mouth_fails_with_the_reason(robot: SimRobot) -> None:
    # Beyond the reach and its margin: refused before the run, as every mouth update is.
    with pytest.raises(ForkfulError, match="beyond ur5's reach"):
        FeedingLoop(robot, FeedingConfig(bites=1, mouth=(2.0, 0.0, 0.4)))
    # Within the margin but not where the spoon can go: the run says so when it gets there.
    loop = FeedingLoop(robot, FeedingConfig(bites=1, mouth=(1.34, 0.0, 0.4)))
    status = loop.run()
    assert status.state == "failed"
    assert "cannot get there" in status.log[-1].note


def test_no_bite_times_out_and_the_spoon_comes_back(robot: SimRobot) -> None:
    loop = FeedingLoop(robot, FeedingConfig(bites=1, bite_delay=60.0, bite_timeout=1.0))
    status = loop.run()
    assert status.state == "done" and status.grams_fed == 0.0
    assert any("no bite within 1 s" in e.note for e in status.log)


@pytest.mark.parametrize("model", ["niryo_one", "kinova_mico"])
def test_the_other_arms_feed_from_a_ready_pose(model: str) -> None:
    """Their homes are singular candles: the run first moves to a ready pose."""
    sim = make_robot(SimRobotConfig(model=model, control_period=1 / 120, velocity_scale=1.0))
    with sim:
        loop = FeedingLoop(sim, FeedingConfig(bites=1, bite_delay=0.5))
        status = loop.run()
    assert status.state == "done", status.log[-1]
    assert _states(loop)[0] == "move_to_ready" and status.grams_fed > 3.0


def test_every_command_goes_through_the_safety_layer(robot: SimRobot) -> None:
    """Near the mouth the spoon moves at most 6 cm/s, elsewhere at most 15 cm/s."""

    trace: list[np.ndarray] = []

    class Traced(FeedingLoop):
        def _send(self, q: np.ndarray) -> None:
            super()._send(q)
            trace.append(self.q.copy())

    loop = Traced(robot, FeedingConfig(bites=1, bite_delay=0.5, speed=0.12))
    assert loop.run().state == "done"
    tips = np.array([loop.model.fk(q)[:3, 3] for q in trace])
    speed = np.linalg.norm(np.diff(tips, axis=0), axis=1) * loop.rate  # [m/s]
    near = np.linalg.norm(tips[1:] - loop.mouth, axis=1) < loop.layer.limits.mouth_radius
    assert near.any() and speed[near].max() <= 0.06 * 1.01
    assert speed.max() <= 0.15 * 1.01 and speed[~near].max() > 0.07  # fast elsewhere
    assert loop.layer.motion is None  # every motion ended
