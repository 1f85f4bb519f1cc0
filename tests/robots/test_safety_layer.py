"""The safety layer: each fault injected, on the PyBullet arm and on the Niryo emulator."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from manual_clock import ManualClock, until

from forkful.errors import MotionAbortedError, MotionConflictError
from forkful.robots.drivers.niryo_emulator import NiryoFirmwareEmulator
from forkful.robots.drivers.niryo_serial import NiryoSerialConfig, NiryoSerialRobot
from forkful.robots.robot import make_robot
from forkful.robots.safety_layer import SafetyLayer, SafetyLimits
from forkful.robots.simulation.sim_robot import SimRobot, SimRobotConfig


class StopRecorder(SimRobot):
    """The simulated arm, noting when, on the test's clock, it was told to stop."""

    def __init__(self, config: SimRobotConfig, test_clock: ManualClock) -> None:
        super().__init__(config)
        self.test_clock = test_clock
        self.stopped_at: list[float] = []

    def stop(self) -> None:
        self.stopped_at.append(self.test_clock())
        super().stop()


@pytest.fixture
def arm() -> Iterator[tuple[StopRecorder, SafetyLayer]]:
    clock = ManualClock()
    robot = StopRecorder(SimRobotConfig(model="ur5", control_period=0.02, velocity_scale=1.0),
                         clock)
    robot.connect()
    # The simulated arm stands in for a real one here, its layer on a clock of the test's
    # own (a real arm's goes by the wall clock, a simulation's own layer by its simulated
    # clock): no time passes between the test's steps, however busy the machine is.
    layer = SafetyLayer(robot, clock=clock)
    yield robot, layer
    layer.close()
    robot.disconnect()


def watched(layer: SafetyLayer) -> None:
    """Wait for a whole pass of the watchdog from now: it has seen the clock as it is."""
    seen = layer.watch_passes
    until(lambda: layer.watch_passes >= seen + 2, "a pass of the watchdog")


def beating(layer: SafetyLayer, clock: ManualClock, until_t: float, q: np.ndarray) -> None:
    """Move the clock on to ``until_t`` [s], the controller sending ``q`` every 0.1 s."""
    while clock() < until_t:
        clock.advance(min(0.1, until_t - clock()))
        layer.send(q)


def test_joint_position_velocity_and_acceleration_are_capped(arm) -> None:
    robot, layer = arm
    m, c, dt = robot.model, layer.limits, layer.dt
    with layer.begin(5.0):
        q0 = robot.read_state().q
        sent = layer.send(q0 + 1.0)  # a 1 rad jump on every joint
        step = sent - q0
        assert np.all(np.abs(step) <= m.acceleration_limits * c.acceleration_scale * dt * dt
                      + 1e-12)  # from rest, acceleration binds first
        far = m.upper + 1.0
        for _ in range(400):
            sent = layer.send(far)
        assert np.all(sent <= m.upper - c.position_margin + 1e-12)
        speeds = []
        prev = sent
        for _ in range(50):
            now = layer.send(m.lower)
            speeds.append(np.abs(now - prev) / dt)
            prev = now
        assert np.max(speeds) <= np.max(m.velocity_limits * c.velocity_scale) + 1e-9


def test_the_tool_slows_near_the_mouth(arm) -> None:
    robot, layer = arm
    m, dt = robot.model, layer.dt
    q0 = robot.read_state().q
    p0 = m.fk(q0)[:3, 3]
    goal = q0 + np.array([0.6, 0, 0, 0, 0, 0])
    for mouth, limit in ((None, 0.15), (p0, 0.06)):
        layer.mouth = mouth
        with layer.begin(10.0):
            prev = m.fk(robot.read_state().q)[:3, 3]
            fastest = 0.0
            for _ in range(60):
                sent = layer.send(goal)
                p = m.fk(sent)[:3, 3]
                fastest = max(fastest, float(np.linalg.norm(p - prev)) / dt)
                prev = p
        assert limit * 0.5 < fastest <= limit * 1.002
        for _ in range(120):  # back home for the next round
            robot.send(q0)
            robot.advance(0.02)


def test_one_motion_at_a_time_and_stop_wins(arm) -> None:
    robot, layer = arm
    with layer.begin(1.0, name="replay") as motion:
        with pytest.raises(MotionConflictError, match="'replay' is running"):
            layer.begin(1.0)
        layer.send(robot.read_state().q)
        layer.stop()
        assert motion.state == "stopped" and robot.stopped_at
        with pytest.raises(MotionAbortedError, match="stopped by request"):
            layer.send(robot.read_state().q)
    with layer.begin(1.0):  # a new motion may start after a stop
        layer.send(robot.read_state().q)
    layer.estop()
    with pytest.raises(MotionAbortedError, match="e-stop is latched"):
        layer.begin(1.0)
    layer.reset_estop()
    with layer.begin(1.0):
        layer.send(robot.read_state().q)


def test_a_stalled_controller_is_stopped_by_the_watchdog_within_a_period(arm) -> None:
    robot, layer = arm
    clock, limit = robot.test_clock, layer.limits.heartbeat_s
    with layer.begin(10.0) as motion:
        layer.send(robot.read_state().q)
        last = clock()
        clock.advance(limit - layer.dt / 2)  # the controller is quiet, not yet too long
        watched(layer)
        assert motion.state == "running" and not robot.stopped_at
        clock.advance(layer.dt)  # ... and then it has hung
        until(lambda: motion.state != "running", "the watchdog's stop")
        assert motion.state == "aborted" and "watchdog" in motion.reason
        assert len(robot.stopped_at) == 1
        assert 0 < robot.stopped_at[0] - (last + limit) <= layer.dt


def test_an_overrun_is_aborted_within_a_period(arm) -> None:
    robot, layer = arm
    clock = robot.test_clock
    with layer.begin(0.2) as motion:
        q = robot.read_state().q
        # The heartbeat kept alive: only the overrun can end it.
        beating(layer, clock, motion.deadline - layer.dt / 2, q)
        watched(layer)
        assert motion.state == "running"
        clock.advance(layer.dt)
        until(lambda: motion.state != "running", "the overrun's stop")
        assert motion.state == "aborted" and "overrun" in motion.reason
        assert 0 < robot.stopped_at[0] - motion.deadline <= layer.dt


def test_the_watchdog_stops_the_niryo_emulator_within_a_period(tmp_path: Path) -> None:
    emulator = NiryoFirmwareEmulator(link=str(tmp_path / "tty")).start()
    robot = make_robot(NiryoSerialConfig(port=emulator.tty_path, velocity_scale=1.0))
    assert isinstance(robot, NiryoSerialRobot)
    robot.connect()
    clock = ManualClock()  # the layer's; the firmware and the driver run in real time
    layer = SafetyLayer(robot, SafetyLimits(velocity_scale=1.0, acceleration_scale=1.0,
                                            tool_speed=1.0), clock=clock)
    try:
        with layer.begin(10.0) as motion:
            goal = np.full(6, 0.5)
            for _ in range(10):
                layer.send(goal)
                time.sleep(robot.config.control_period)  # the firmware's pace, not asserted
            until(lambda: bool(emulator.moves), "a move reaching the firmware")
            last = clock()
            clock.advance(layer.limits.heartbeat_s + layer.dt / 2)  # the controller hung
            # (The layer notes why once the STOP is sent.)
            until(lambda: emulator.stops > 0 and motion.state != "running",
                  "the firmware's STOP")
            assert "watchdog" in motion.reason and emulator.stops == 1
            assert 0 < layer.events[-1][0] - (last + layer.limits.heartbeat_s) <= layer.dt
        held = emulator.state()[0]
        time.sleep(0.1)
        np.testing.assert_allclose(emulator.state()[0], held, atol=1e-9)
    finally:
        layer.close()
        robot.disconnect()
        emulator.close()


def test_a_quiet_client_stops_a_hold_to_run_motion_within_a_period(arm) -> None:
    robot, layer = arm
    clock, limit = robot.test_clock, layer.limits.heartbeat_s
    assert not layer.client_beat()  # no motion waits for one
    with layer.begin(10.0, client_heartbeat=True) as motion:
        q = robot.read_state().q
        assert layer.client_beat()
        last = clock()
        # The controller runs on; only the client went away.
        beating(layer, clock, last + limit - layer.dt / 2, q)
        watched(layer)
        assert motion.state == "running"
        clock.advance(layer.dt)
        until(lambda: motion.state != "running", "the hold-to-run stop")
        assert motion.state == "aborted" and "client sent no heartbeat" in motion.reason
        assert 0 < robot.stopped_at[0] - (last + limit) <= layer.dt


def test_a_simulation_goes_by_its_own_clock() -> None:
    """A busy machine that slows a simulation down is no stalled controller: the watchdog
    of a simulated arm counts simulated seconds, which pass only as the physics steps."""
    robot = SimRobot(SimRobotConfig(model="ur5", control_period=0.02))
    robot.connect()
    layer = SafetyLayer(robot)
    try:
        assert layer.clock() == robot.clock() == robot.time
        with layer.begin(10.0) as motion:
            layer.send(robot.read_state().q)
            start = robot.time
            robot.advance(layer.limits.heartbeat_s / 2)  # the simulation moves on ...
            watched(layer)
            assert motion.state == "running"
            robot.advance(layer.limits.heartbeat_s)  # ... past the heartbeat, unfed
            until(lambda: motion.state != "running", "the watchdog's stop")
            assert motion.state == "aborted" and "watchdog" in motion.reason
            assert robot.time - start >= layer.limits.heartbeat_s
    finally:
        layer.close()
        robot.disconnect()
