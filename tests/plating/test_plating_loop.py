"""The plating loop on a simulated UR5 (real PyBullet, real segmentation, the fork rule),
and on the ur_rtde driver against a stand-in controller."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from rtde_stand_in import RTDEStandIn

from forkful.errors import ForkfulError
from forkful.plating.evaluation import CONTROL_HZ, PHYSICS_HZ
from forkful.plating.pickup import pickup_from_poses
from forkful.plating.plating_config import PlatingConfig
from forkful.plating.plating_loop import PlatingLoop
from forkful.robots.drivers.ur_rtde_driver import URRTDEConfig, URRTDERobot
from forkful.robots.robot import make_robot
from forkful.robots.simulation.sim_robot import SimRobot, SimRobotConfig
from forkful.teaching.formats.trajectory_io import load_trajectory

PHASES = ["approach", "turn", "lift", "carry", "release"]


@pytest.fixture
def sim() -> Iterator[SimRobot]:
    robot = make_robot(SimRobotConfig(model="ur5", control_period=1 / CONTROL_HZ,
                                      time_step=1 / PHYSICS_HZ, with_scene=False))
    assert isinstance(robot, SimRobot)
    with robot:
        yield robot


def _states(loop: PlatingLoop) -> list[str]:
    return [e.state for e in loop.status.log]


def test_a_run_serves_every_slice_alternating_in_the_three_phases(sim: SimRobot) -> None:
    events: list[tuple[str, dict]] = []
    loop = PlatingLoop(sim, PlatingConfig(slices=4, seed=1),
                       on_event=lambda k, d: events.append((k, d)))
    sent: list[np.ndarray] = []
    send = loop.layer.send
    loop.layer.send = lambda q: sent.append(send(q)) or sent[-1]  # type: ignore[method-assign]
    status = loop.run()
    assert status.state == "done" and status.placed == 4, status.log[-1]
    assert [s["kind"] for s in status.served] == ["tomato", "mozzarella"] * 2
    for k, served in enumerate(status.served):
        assert served["place"] == k + 1 and served["error_mm"] < 15
    states = _states(loop)
    one = states[states.index("approach"):states.index("check") + 1]
    assert [s for s in one if s in PHASES] == PHASES  # Fig. 5.1, then the place
    assert states.count("check") == 4 and states[-1] == "done"
    assert {s.where for s in loop.slices.slices} == {"plate"}
    assert [d["state"] for k, d in events if k == "state"] == states
    assert sum(k == "frame" for k, _ in events) >= 5  # a look per slice and a check each
    # every command went through the safety layer: the arm ends where the layer last sent
    assert np.allclose(sent[-1], sim.last_command)
    assert len(sent) >= loop.clock * CONTROL_HZ * 0.99


def test_as_recorded_a_slice_out_of_reach_is_skipped_with_its_reasons(sim: SimRobot) -> None:
    loop = PlatingLoop(sim, PlatingConfig(slices=6, seed=1, rotation=False))
    status = loop.run()
    assert status.state == "done" and status.skipped
    for skip in status.skipped:
        assert set(skip["reasons"]) <= {"unreachable", "joint_jump", "joint_limits",
                                        "velocity", "self_collision", "table", "board"}
        assert "recorded heading" in skip["note"]
    assert all(s["angle"] == 0.0 for s in status.served)
    assert status.placed + len(status.skipped) == 6
    assert [e.state for e in status.log].count("skip") == len(status.skipped)


def test_a_slice_dropped_in_transit_is_seen_missing_and_picked_again(sim: SimRobot) -> None:
    dropped: list[int] = []

    def on_event(kind: str, data: dict) -> None:  # the slice slips off as the carry starts
        if kind == "state" and data["state"] == "carry" and not dropped:
            held = loop.slices.held
            assert held is not None
            dropped.append(held.index)
            loop.slices.drop("slipped")

    loop = PlatingLoop(sim, PlatingConfig(slices=2, seed=3), on_event=on_event)
    status = loop.run()
    assert status.state == "done" and status.placed == 2
    notes = [e.note for e in status.log if e.state == "check"]
    assert "dropped on the way" in notes[0] and "on the plate" in notes[1]
    assert loop.slices.slices[dropped[0]].where == "plate"  # the same slice, picked again
    assert loop.slices.slices[dropped[0]].history.count("pierced") == 2


@pytest.mark.parametrize("emergency", [False, True])
def test_stop_and_estop_end_the_run_and_hold_the_arm(sim: SimRobot, emergency: bool) -> None:
    loop: PlatingLoop

    def on_event(kind: str, data: dict) -> None:
        if kind == "state" and data["state"] == "turn":
            loop.estop() if emergency else loop.stop()

    loop = PlatingLoop(sim, PlatingConfig(slices=2), on_event=on_event)
    status = loop.run()
    assert status.state == ("estopped" if emergency else "stopped")
    q = sim.read_state().q
    sim.advance(0.5)
    assert np.abs(sim.read_state().q - q).max() < 0.01  # held
    assert loop.layer.events and loop.layer.events[-1][1] in ("stopped", "emergency stop")


def test_only_the_ur5_plates() -> None:
    robot = make_robot(SimRobotConfig(model="niryo_one", with_scene=False))
    with robot, pytest.raises(ForkfulError, match="UR5"):
        PlatingLoop(robot)


def test_the_same_loop_runs_on_the_ur_rtde_driver() -> None:
    controller = RTDEStandIn()
    robot = URRTDERobot(URRTDEConfig(velocity_scale=1.0), interfaces=(controller, controller))
    with robot:
        loop = PlatingLoop(robot, PlatingConfig(slices=2, seed=1),
                           clock=lambda: controller.time)
        status = loop.run()
    assert status.state == "done" and status.placed == 2, status.log[-1]
    assert controller.servo_calls >= loop.clock * 125 * 0.99  # servoJ at 125 Hz throughout
    assert controller.time == pytest.approx(loop.clock, rel=0.01)


def test_the_real_niryo_fork_recording_plates(sim: SimRobot, shared_data: Path) -> None:
    """``acquire_tomato.txt`` arm 1, taught on the Niryo One, as the pickup skill."""
    poses = load_trajectory(shared_data / "demonstrations/niryo_one/acquire_tomato.txt",
                            kind="pose", arm=1)
    loop = PlatingLoop(sim, PlatingConfig(slices=2, seed=2), pickup=pickup_from_poses(poses))
    status = loop.run()
    assert status.state == "done" and status.placed == 2, status.log
