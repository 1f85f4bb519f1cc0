"""The PyBullet simulation behind the shared :class:`forkful.robots.robot.Robot` interface.

Position control at ``time_step`` (240 Hz by default), the arm on its scene's table.
In teach mode the motors go limp and :meth:`SimRobot.guide` moves the joints, standing
in for a person's hands (the studio's gizmo and sliders drive it).
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from forkful.robots.robot import Robot, RobotState, register
from forkful.robots.simulation.layouts import layout_for
from forkful.robots.simulation.pybullet_world import PyBulletWorld, SimulatedArm
from forkful.robots.simulation.scene import add_scene
from forkful.robots.simulation.sim_config import SimRobotConfig


@register
class SimRobot(Robot):
    """A simulated arm: same calls as a real driver, plus ``step`` and ``guide``."""

    config_class = SimRobotConfig
    config: SimRobotConfig

    def __init__(self, config: SimRobotConfig) -> None:
        super().__init__(config)
        self.world: PyBulletWorld | None = None
        self.arm: SimulatedArm | None = None
        self.scene_bodies: dict[str, int] = {}
        self.time = 0.0
        self.teach_mode = False

    @property
    def is_connected(self) -> bool:
        return self.world is not None

    def connect(self) -> None:
        if self.world is not None:
            return
        self.world = PyBulletWorld()
        pb.setTimeStep(self.config.time_step, physicsClientId=self.world.client)
        self.arm = self.world.add_robot(self.model, self_collision=True)
        if self.config.with_scene:
            self.scene_bodies = add_scene(self.world, layout_for(self.model.name))
        self.time = 0.0
        self._last_sent = None
        self._command(self.model.home)

    def disconnect(self) -> None:
        if self.world is not None:
            self.world.close()
        self.world, self.arm = None, None

    def _joint_states(self) -> tuple[np.ndarray, np.ndarray]:
        assert self.arm is not None and self.world is not None
        states = pb.getJointStates(self.arm.body, self.arm.joint_indices,
                                   physicsClientId=self.world.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def clock(self) -> float:
        """Simulated time [s]: it moves only as the physics steps."""
        return self.time

    def read_state(self) -> RobotState:
        self._require_connection()
        q, dq = self._joint_states()
        return RobotState(self.time, q, dq, self.teach_mode)

    def _command(self, q: np.ndarray) -> None:
        assert self.arm is not None and self.world is not None
        if self.teach_mode:
            return  # the motors are limp; a person (guide) moves the arm
        pb.setJointMotorControlArray(
            self.arm.body, self.arm.joint_indices, pb.POSITION_CONTROL,
            targetPositions=[float(v) for v in q], forces=[500.0] * self.model.dof,
            physicsClientId=self.world.client)

    def step(self, steps: int = 1) -> None:
        """Advance the physics by ``steps`` time steps."""
        self._require_connection()
        assert self.world is not None
        for _ in range(steps):
            pb.stepSimulation(physicsClientId=self.world.client)
        self.time += steps * self.config.time_step

    def advance(self, seconds: float) -> None:
        """Advance the physics by ``seconds`` [s] (whole time steps)."""
        self.step(max(1, round(seconds / self.config.time_step)))

    def stop(self) -> None:
        self._require_connection()
        q, _ = self._joint_states()
        self._last_sent = q
        self._command(q)

    def set_teach_mode(self, enabled: bool) -> None:
        self._require_connection()
        assert self.arm is not None and self.world is not None
        self.teach_mode = enabled
        if enabled:  # motors off: velocity control with zero force
            pb.setJointMotorControlArray(
                self.arm.body, self.arm.joint_indices, pb.VELOCITY_CONTROL,
                targetVelocities=[0.0] * self.model.dof, forces=[0.0] * self.model.dof,
                physicsClientId=self.world.client)
        else:
            self.stop()

    def guide(self, q: np.ndarray) -> np.ndarray:
        """Teach mode: the hand moves the arm to ``q`` [rad] (clipped to the limits)."""
        self._require_connection()
        assert self.arm is not None
        if not self.teach_mode:
            raise RuntimeError("guide() moves the arm by hand: call set_teach_mode(True) first")
        q = self.model.clip(q)
        self.arm.reset(q)
        return q
