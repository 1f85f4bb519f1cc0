"""The UR5 (RTDE) and Pepper (NAOqi) drivers: their mapping and safety handling against
stand-ins for the vendor interfaces; the real robots only when a host is given."""

from __future__ import annotations

import builtins
import os
import warnings

import numpy as np
import pytest

from forkful.robots.drivers.extras import MissingExtraError
from forkful.robots.drivers.pepper_naoqi import TEACH_WARNING, PepperConfig, PepperRobot
from forkful.robots.drivers.ur_rtde_driver import RobotSafetyStop, URRTDEConfig, URRTDERobot
from forkful.robots.robot import make_robot


class FakeRTDE:
    """Both RTDE interfaces at once; records every call."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []
        self.q = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
        self.safety_mode, self.protective = 1, False

    def __getattr__(self, name: str):
        def call(*args):
            self.calls.append((name, *args))
            return {"initPeriod": 0.0}.get(name)
        return call

    def getActualQ(self):
        return list(self.q)

    def getActualQd(self):
        return [0.0] * 6

    def getTimestamp(self):
        return 12.5

    def getSafetyMode(self):
        return self.safety_mode

    def isProtectiveStopped(self):
        return self.protective

    def isEmergencyStopped(self):
        return False


def _ur(**config) -> tuple[URRTDERobot, FakeRTDE]:
    fake = FakeRTDE()
    robot = URRTDERobot(URRTDEConfig(velocity_scale=1.0, **config), interfaces=(fake, fake))
    robot.connect()
    return robot, fake


def test_ur_servoj_streams_at_125_hz_with_the_mapping() -> None:
    robot, fake = _ur(signs=[1, -1, 1, 1, 1, 1], offsets=[0.1, 0, 0, 0, 0, 0])
    state = robot.read_state()
    np.testing.assert_allclose(state.q, [-0.1, 1.57, 1.57, -1.57, -1.57, 0.0])
    assert state.time == 12.5
    target = state.q + 0.001
    robot.send(target)
    _name, q, _speed, _accel, dt, lookahead, gain = next(c for c in fake.calls if c[0] == "servoJ")
    np.testing.assert_allclose(q, [target[0] + 0.1, -target[1], *target[2:]])
    assert dt == pytest.approx(1 / 125) and lookahead == 0.1 and gain == 300.0
    names = [c[0] for c in fake.calls]
    assert names.index("initPeriod") < names.index("servoJ") < names.index("waitPeriod")
    np.testing.assert_allclose(robot.from_robot(robot.to_robot(target)), target)


def test_ur_teach_mode_is_free_drive() -> None:
    robot, fake = _ur()
    robot.set_teach_mode(True)
    robot.set_teach_mode(False)
    assert [c[0] for c in fake.calls if "each" in c[0]] == ["teachMode", "endTeachMode"]


def test_a_protective_stop_stops_our_side_and_refuses_commands() -> None:
    robot, fake = _ur()
    fake.safety_mode, fake.protective = 3, True
    with pytest.raises(RobotSafetyStop, match="protective stop"):
        robot.send(robot.read_state().q)
    assert ("servoStop", 2.0) in fake.calls and not any(c[0] == "servoJ" for c in fake.calls)
    assert robot.fault.startswith("the UR5 reports protective stop")
    fake.safety_mode, fake.protective = 1, False
    robot.send(robot.read_state().q)  # cleared on the pendant: commands flow again
    assert robot.fault == "" and any(c[0] == "servoJ" for c in fake.calls)


def test_missing_extras_name_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    real_import = builtins.__import__

    def no_vendor(name, *args, **kwargs):
        if name in ("rtde_control", "rtde_receive", "qi"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_vendor)
    with pytest.raises(MissingExtraError, match=r"pip install 'forkful\[ur\]'"):
        make_robot(URRTDEConfig(host="10.0.0.5")).connect()
    with pytest.raises(MissingExtraError, match=r"pip install 'forkful\[pepper\]'"):
        make_robot(PepperConfig()).connect()


class FakeMotion:
    def __init__(self) -> None:
        self.calls: list[tuple] = []
        self.angles = [1.2, 0.3, -1.2, -0.6, 0.0]

    def setStiffnesses(self, chain, value):
        self.calls.append(("stiffness", chain, value))

    def setAngles(self, names, angles, fraction):
        self.calls.append(("setAngles", list(names), list(angles), fraction))

    def getAngles(self, names, use_sensors):
        assert use_sensors is True
        return list(self.angles)


class FakeSpeech:
    def __init__(self, log: list) -> None:
        self.log = log

    def say(self, text):
        self.log.append(("say", text))


def _pepper(**config) -> tuple[PepperRobot, FakeMotion, list[str]]:
    motion, heard = FakeMotion(), []
    robot = PepperRobot(PepperConfig(warning_s=0.0, velocity_scale=1.0, **config),
                        motion=motion, speech=FakeSpeech(motion.calls),
                        on_warning=heard.append)
    robot.connect()
    return robot, motion, heard


def test_pepper_set_angles_at_the_speed_fraction() -> None:
    robot, motion, _ = _pepper(speed_fraction=0.15)
    assert motion.calls[0] == ("stiffness", "LArm", 1.0)
    target = np.array(motion.angles) + 0.01
    robot.send(target)
    _name, names, angles, fraction = motion.calls[-1]
    assert names == robot.model.joint_names and fraction == 0.15
    np.testing.assert_allclose(angles, target)


def test_pepper_warns_before_the_arm_goes_limp() -> None:
    robot, motion, heard = _pepper()
    with pytest.warns(UserWarning, match="goes limp"):
        robot.set_teach_mode(True)
    assert heard == [TEACH_WARNING]
    kinds = [c[0] for c in motion.calls]
    assert kinds.index("say") < len(kinds) - 1 and motion.calls[-1] == ("stiffness", "LArm", 0.0)
    count = len(motion.calls)
    robot.send(np.array(motion.angles) + 0.05)  # limp: nothing is commanded
    assert len(motion.calls) == count
    robot.stop()  # stop wins: stiff again, holding the sensed angles
    assert ("stiffness", "LArm", 1.0) in motion.calls[count:]
    assert motion.calls[-1][0] == "setAngles" and motion.calls[-1][2] == motion.angles


@pytest.mark.skipif(not os.environ.get("FORKFUL_UR_HOST"),
                    reason="FORKFUL_UR_HOST is not set: no UR5 or URSim to talk to")
def test_ur5_integration_reads_and_holds() -> None:  # pragma: no cover - needs a robot
    with make_robot(URRTDEConfig(host=os.environ["FORKFUL_UR_HOST"])) as robot:
        q = robot.read_state().q
        robot.send(q)
        robot.stop()


@pytest.mark.skipif(not os.environ.get("FORKFUL_PEPPER_HOST"),
                    reason="FORKFUL_PEPPER_HOST is not set: no Pepper to talk to")
def test_pepper_integration_reads_and_holds() -> None:  # pragma: no cover - needs a robot
    with warnings.catch_warnings(), make_robot(
            PepperConfig(host=os.environ["FORKFUL_PEPPER_HOST"])) as robot:
        robot.send(robot.read_state().q)
