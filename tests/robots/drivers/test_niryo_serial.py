"""The Niryo One driver against the firmware emulator, through a real pseudo-terminal."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from manual_clock import near, until

from forkful.robots.drivers import niryo_protocol as proto
from forkful.robots.drivers.niryo_emulator import ARRIVE_S, EmulatorLimits, NiryoFirmwareEmulator
from forkful.robots.drivers.niryo_serial import NiryoSerialConfig, NiryoSerialRobot
from forkful.robots.robot import RobotConnectionError, make_robot


@pytest.fixture
def line(tmp_path: Path) -> Iterator[tuple[NiryoFirmwareEmulator, NiryoSerialRobot]]:
    emulator = NiryoFirmwareEmulator(link=str(tmp_path / "ttyNiryo")).start()
    robot = make_robot(NiryoSerialConfig(port=emulator.tty_path, velocity_scale=1.0))
    assert isinstance(robot, NiryoSerialRobot)
    robot.connect()
    yield emulator, robot
    robot.disconnect()
    emulator.close()


def _settle(emulator: NiryoFirmwareEmulator, target: np.ndarray) -> None:
    until(lambda: np.abs(emulator.state()[0] - target).max() <= 1e-3,
          f"the firmware's arrival at {target}")


def test_angles_round_trip_within_four_counts_and_high_byte_first() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-2 * np.pi, 2 * np.pi, (2000, 6))
    back = np.array([proto.decode_angles(proto.encode_angles(row), 6) for row in q])
    assert np.abs(back - q).max() <= 2 * np.pi * 4 / 65535
    assert proto.encode_angles(np.array([-2 * np.pi, 2 * np.pi])) == b"\x00\x00\xff\xff"
    assert proto.move_command(np.zeros(1))[0] == proto.MOVE
    with pytest.raises(proto.ProtocolError, match="finite"):
        proto.encode_angles(np.array([np.nan]))
    with pytest.raises(proto.ProtocolError, match="unknown command id 0x7f"):
        proto.message_length(0x7F, 6)


def test_the_firmware_arrives_after_150_ms_within_its_speed_and_acceleration_caps() -> None:
    emulator = NiryoFirmwareEmulator(dof=2, limits=EmulatorLimits(np.array([0.5, 0.5]),
                                                                  np.array([20.0, 20.0])))
    try:
        dt = 0.001
        emulator._move(np.array([0.02, 0.3]), 0.0)  # small joint 0, big joint 1
        q, v, arrived = [], [], [None, None]
        for k in range(2000):
            emulator._step(dt)
            q.append(emulator.q.copy())
            v.append(emulator.v.copy())
            for j in range(2):
                if arrived[j] is None and abs(emulator.q[j] - emulator.target[j]) < 1e-6:
                    arrived[j] = (k + 1) * dt
        v = np.array(v)
        assert np.abs(v).max() <= 0.5 + 1e-9  # speed cap
        assert np.abs(np.diff(v, axis=0)).max() <= 20.0 * dt + 1e-9  # acceleration cap
        assert ARRIVE_S <= arrived[0] <= ARRIVE_S + 0.03  # small moves: after 150 ms
        assert arrived[1] >= 0.3 / 0.5  # capped: the big move arrives later
    finally:
        emulator.close()


def test_moves_decode_the_state_reports_and_sends_keep_10_ms_apart(line) -> None:
    emulator, robot = line
    target = np.array([0.3, -0.2, 0.1, 0.0, 0.2, -0.1])
    start = time.monotonic()
    for _ in range(200):  # 1 kHz of sends: far faster than the firmware takes them
        robot.send(target)
        time.sleep(0.001)
    sending_s = time.monotonic() - start
    _settle(emulator, target)
    sent = list(robot.move_times)
    assert np.diff(sent).min() >= 0.0099  # coalesced, 10 ms apart: one move a slot ...
    assert len(sent) <= min(200, sending_s / 0.0099 + 2)  # ... the last command's
    applied = [t for t, _ in emulator.moves]
    assert np.diff(applied).min() >= 0.0099  # and the firmware served each in its slot
    np.testing.assert_allclose(emulator.moves[-1][1], target, atol=proto.STEP)
    # The last joints brake to a stop, and the driver reads where they stand.
    until(lambda: near(robot.read_state().q, emulator.state()[0], proto.STEP),
          "the read state at the firmware's")
    assert robot.capabilities.streaming_hz == pytest.approx(100.0)


def test_a_dropped_port_reconnects_without_sending_the_stale_command(line) -> None:
    emulator, robot = line
    robot.send(np.zeros(6))
    until(lambda: bool(emulator.moves), "the first move at the firmware")
    emulator.unplug()
    stale = np.full(6, 0.25)
    for _ in range(10):  # the control loop goes on; the writer finds the line down
        robot.send(stale)
        time.sleep(robot.config.control_period)
    emulator.replug()
    until(lambda: robot.reconnects > 0, "the reconnection")
    assert robot.reconnects == 1
    time.sleep(0.1)  # (a busy machine only makes this check weaker)
    assert not any(np.allclose(m, stale, atol=1e-3) for _, m in emulator.moves)
    fresh = np.full(6, -0.1)
    for _ in range(40):  # a control loop: send caps each period's travel
        robot.send(fresh)
        time.sleep(robot.config.control_period)
    _settle(emulator, fresh)
    until(lambda: near(robot.read_state().q, fresh, 1e-3), "the fresh joints read")


def test_stop_holds_within_one_control_period(line) -> None:
    emulator, robot = line
    robot.send(np.full(6, 0.6))  # 0.6 rad at 2 rad/s: about 0.3 s of motion
    until(lambda: emulator.state()[0][0] > 0.01, "the move under way")
    robot.stop()
    until(lambda: emulator.stops > 0, "the firmware's STOP")
    held = emulator.state()[0]
    assert emulator.stops == 1 and 0.01 < held[0] < 0.59  # stopped part-way
    time.sleep(0.2)  # and it holds (a busy machine only makes this check weaker)
    np.testing.assert_allclose(emulator.state()[0], held, atol=1e-9)


def test_teach_mode_and_a_missing_port_say_why(tmp_path: Path) -> None:
    robot = NiryoSerialRobot(NiryoSerialConfig(port=str(tmp_path / "nothing")))
    with pytest.raises(RobotConnectionError, match="cannot open the Niryo One's port"):
        robot.connect()
    emulator = NiryoFirmwareEmulator().start()
    try:
        with (NiryoSerialRobot(NiryoSerialConfig(port=emulator.tty_path)) as live,
              pytest.raises(RobotConnectionError, match="disable button")):
            live.set_teach_mode(True)
    finally:
        emulator.close()
