"""Replay a joint trajectory on the simulated arm under position control.

The physics runs at the robot's time step (240 Hz); ``speed`` scales time, and the
thesis replays at 1/5 speed, the default here. ``frame_rate`` [Hz] is how often a frame
(simulated time, commanded and measured joints) is handed on, e.g. to the studio.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the interpolation below needs no PyBullet
    from forkful.robots.simulation.sim_robot import SimRobot


@dataclass(frozen=True)
class Frame:
    """Trajectory time [s], simulated time [s], commanded and measured joints [rad]."""

    t: float
    sim_time: float
    commanded: np.ndarray
    measured: np.ndarray


def sample(times: np.ndarray, positions: np.ndarray, t: float) -> np.ndarray:
    """Joint positions at time ``t`` [s] by linear interpolation (held at the ends)."""
    return np.array([np.interp(t, times, positions[:, k]) for k in range(positions.shape[1])])


class Replay:
    """Plays ``positions`` (n, dof) at ``times`` [s] on a connected :class:`SimRobot`."""

    def __init__(self, robot: SimRobot, times: np.ndarray, positions: np.ndarray,
                 speed: float = 0.2, frame_rate: float = 30.0) -> None:
        if speed <= 0 or frame_rate <= 0:
            raise ValueError("speed and frame_rate must be positive")
        self.robot = robot
        self.times = np.asarray(times, dtype=float) - float(times[0])
        self.positions = np.asarray(positions, dtype=float)
        self.speed = speed
        self.frame_rate = frame_rate
        self.t = 0.0  # [s] position on the trajectory's own clock
        self.playing = False

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def done(self) -> bool:
        return self.t >= self.duration

    def seek(self, t: float) -> None:
        """Jump to trajectory time ``t`` [s]: the arm is placed there, not driven."""
        self.t = float(np.clip(t, 0.0, self.duration))
        q = sample(self.times, self.positions, self.t)
        assert self.robot.arm is not None
        self.robot.arm.reset(q)
        self.robot._last_sent = q
        self.robot.send(q)

    def advance(self, sim_seconds: float, on_frame: Callable[[Frame], None] | None = None,
                ) -> int:
        """Run the physics for ``sim_seconds`` [s], commanding every step; returns steps."""
        dt = self.robot.config.time_step
        steps = max(1, round(sim_seconds / dt))
        frame_every = max(1, round(1.0 / (self.frame_rate * dt)))
        for k in range(steps):
            self.t = min(self.duration, self.t + dt * self.speed)
            commanded = self.robot.send(sample(self.times, self.positions, self.t))
            self.robot.step()
            if on_frame is not None and (k + 1) % frame_every == 0:
                on_frame(Frame(self.t, self.robot.time, commanded, self.robot.read_state().q))
            if self.done:
                return k + 1
        return steps

    def run(self, on_frame: Callable[[Frame], None] | None = None) -> list[Frame]:
        """Play from the current time to the end as fast as the CPU allows."""
        frames: list[Frame] = []

        def keep(frame: Frame) -> None:
            frames.append(frame)
            if on_frame is not None:
                on_frame(frame)

        while not self.done:
            self.advance(1.0, keep)
        return frames
