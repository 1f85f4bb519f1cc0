"""A stand-in for ur_rtde's control and receive interfaces: a UR5 controller that follows
``servoJ`` exactly, its timestamp advancing one period per command."""

from __future__ import annotations


class RTDEStandIn:
    def __init__(self, q: list[float] | None = None) -> None:
        self.q = list(q or [0.0, -1.5707963, 1.5707963, -1.5707963, -1.5707963, 0.0])
        self.time = 0.0  # [s] controller time
        self.servo_calls = 0
        self.stops = 0
        self.safety_mode, self.protective = 1, False

    # control
    def initPeriod(self) -> float:
        return self.time

    def servoJ(self, q, _speed, _accel, dt, _lookahead, _gain) -> None:
        self.q = list(q)
        self.time += dt
        self.servo_calls += 1

    def waitPeriod(self, _start) -> None:
        pass

    def servoStop(self, _decel) -> None:
        self.stops += 1

    def teachMode(self) -> None:
        pass

    def endTeachMode(self) -> None:
        pass

    def disconnect(self) -> None:
        pass

    # receive
    def getActualQ(self) -> list[float]:
        return list(self.q)

    def getActualQd(self) -> list[float]:
        return [0.0] * 6

    def getTimestamp(self) -> float:
        return self.time

    def getSafetyMode(self) -> int:
        return self.safety_mode

    def isProtectiveStopped(self) -> bool:
        return self.protective

    def isEmergencyStopped(self) -> bool:
        return False
