"""Kinesthetic recording in simulation, through the shared robot interface.

The caretaker drags a gizmo on the tool (or moves joint sliders). Damped-least-squares
IK turns the gizmo pose into joint angles within the limits, and the simulated arm
in teach mode is moved there, as a hand would move a real arm. While recording,
joint states are sampled at a fixed rate (20 Hz by default) from ``read_state()``,
the same call a real driver answers. Save makes a stored demonstration.
"""

from __future__ import annotations

import numpy as np

from forkful.errors import ForkfulError
from forkful.robots.kinematics.dls import DLSIK
from forkful.robots.robot import Robot
from forkful.robots.simulation.sim_robot import SimRobot
from forkful.teaching.trajectory import MIN_SAMPLES, Source, Trajectory


class Recorder:
    """Records joint states of ``robot`` at ``rate_hz`` [Hz] between start() and stop()."""

    def __init__(self, robot: Robot, rate_hz: float = 20.0) -> None:
        if rate_hz <= 0:
            raise ForkfulError(f"rate_hz must be positive, got {rate_hz}")
        self.robot = robot
        self.rate_hz = rate_hz
        self.ik = DLSIK(robot.model)
        self.recording = False
        self._times: list[float] = []
        self._q: list[np.ndarray] = []
        self._clock = 0.0

    # -- moving the arm by hand -------------------------------------------------
    def drag_to(self, T_base_tool: np.ndarray) -> np.ndarray:
        """Gizmo: move the arm (teach mode) so its tool reaches the pose, as near as the
        limits allow; returns the joint angles [rad]."""
        q = self.robot.read_state().q
        result = self.ik.solve(np.asarray(T_base_tool, dtype=float), q)
        return self.set_joints(result.q)

    def set_joints(self, q: np.ndarray) -> np.ndarray:
        """Joint sliders: put the arm at ``q`` [rad] (clipped to the limits)."""
        if not isinstance(self.robot, SimRobot):
            raise ForkfulError("moving the arm from the screen needs the simulated arm; a "
                               "real arm is moved by hand in teach mode")
        if not self.robot.teach_mode:
            self.robot.set_teach_mode(True)
        return self.robot.guide(q)

    # -- recording ----------------------------------------------------------------
    def start(self) -> None:
        self._times, self._q, self._clock = [], [], 0.0
        self.recording = True
        self.sample()

    def sample(self) -> None:
        """Take one joint sample now (the studio calls this every 1/rate_hz seconds)."""
        if self.recording:
            self._times.append(self._clock)
            self._q.append(self.robot.read_state().q.copy())
            self._clock += 1.0 / self.rate_hz

    def stop(self) -> None:
        self.recording = False

    @property
    def samples(self) -> int:
        return len(self._times)

    def trajectory(self, name: str = "studio recording") -> Trajectory:
        """The recording as a kinesthetic demonstration (joint space)."""
        if self.samples < MIN_SAMPLES:
            raise ForkfulError(f"record at least {MIN_SAMPLES} samples (got {self.samples}): "
                               "press Start, move the arm, then Stop")
        return Trajectory(times=np.array(self._times), positions=np.array(self._q),
                          robot=self.robot.model.name, source=Source.KINESTHETIC,
                          space="joint", name=name)
