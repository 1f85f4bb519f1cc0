"""A PyBullet world (DIRECT, no window) that holds robots built from Forkful's models.

This is the layer the simulated robot, the replay and the safety checks stand on. It
owns one physics client; quaternions leave it in wxyz order (see ``robots.transforms``).
"""

from __future__ import annotations

from types import TracebackType

import numpy as np
import pybullet as pb

from forkful.errors import RobotModelError
from forkful.robots.models.collision_matrix import disabled_pairs
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.transforms import pose_to_matrix, xyzw_to_wxyz


class SimulatedArm:
    """One robot body inside a :class:`PyBulletWorld`, addressed by Forkful joint order."""

    def __init__(self, world: PyBulletWorld, model: RobotModel, body: int) -> None:
        self.world = world
        self.model = model
        self.body = body
        cid = world.client
        self.link_index: dict[str, int] = {}
        joint_index: dict[str, int] = {}
        for i in range(pb.getNumJoints(body, physicsClientId=cid)):
            info = pb.getJointInfo(body, i, physicsClientId=cid)
            joint_index[info[1].decode()] = i
            self.link_index[info[12].decode()] = i
        missing = [n for n in model.joint_names if n not in joint_index]
        if missing:
            raise RobotModelError(f"{model.name}: PyBullet body lacks joints {missing}")
        self.joint_indices = [joint_index[n] for n in model.joint_names]
        self._zero_velocities = [[0.0] for _ in self.joint_indices]

    def reset(self, q: np.ndarray) -> None:
        """Teleport the joints to ``q`` [rad] (no dynamics), in the model's joint order."""
        q = np.asarray(q, dtype=float)
        if q.shape != (len(self.joint_indices),):
            raise ValueError(f"{self.model.name} takes {len(self.joint_indices)} joint values, "
                             f"got shape {q.shape}")
        # One call for all joints: 4-5x faster than a resetJointState per joint, which
        # matters when the safety check teleports the arm to every sample.
        pb.resetJointStatesMultiDof(self.body, self.joint_indices, [[v] for v in q.tolist()],
                                    targetVelocities=self._zero_velocities,
                                    physicsClientId=self.world.client)

    def joint_positions(self) -> np.ndarray:
        """Current joint angles [rad] in the model's joint order."""
        states = pb.getJointStates(self.body, self.joint_indices, physicsClientId=self.world.client)
        return np.array([s[0] for s in states])

    def link_pose(self, link: str) -> np.ndarray:
        """``T_world_link`` (4x4) of a URDF link frame (not its inertial frame)."""
        if link not in self.link_index:
            raise RobotModelError(
                f"{self.model.name}: no link {link!r}; links: {', '.join(self.link_index)}"
            )
        state = pb.getLinkState(self.body, self.link_index[link], computeForwardKinematics=True,
                                physicsClientId=self.world.client)
        return pose_to_matrix(np.array(state[4]), xyzw_to_wxyz(np.array(state[5])))

    def tool_pose(self) -> np.ndarray:
        """``T_world_tool`` (4x4) of the model's tool frame."""
        return self.link_pose(self.model.tool_frame)


class PyBulletWorld:
    """A headless PyBullet physics client; use as a context manager or call :meth:`close`."""

    def __init__(self, gravity: float = -9.81) -> None:
        self.client = pb.connect(pb.DIRECT)
        pb.setGravity(0.0, 0.0, gravity, physicsClientId=self.client)
        self.arms: list[SimulatedArm] = []

    def add_robot(self, model: RobotModel, self_collision: bool = False) -> SimulatedArm:
        """Load ``model``'s URDF with a fixed base at the world origin."""
        for path in model.spec.mesh_search_paths:
            pb.setAdditionalSearchPath(str(path), physicsClientId=self.client)
        flags = (pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
                 if self_collision else 0)
        body = pb.loadURDF(str(model.urdf_path), useFixedBase=True, flags=flags,
                           physicsClientId=self.client)
        arm = SimulatedArm(self, model, body)
        arm.reset(model.home)
        if self_collision:
            # The arm's allowed-collision matrix (adjacent links, pairs touching at home or
            # always, pairs that never can): structure, not collisions.
            index = {"base": -1, **arm.link_index}
            base = pb.getBodyInfo(body, physicsClientId=self.client)[0].decode()
            index[base] = -1
            for pair in disabled_pairs(model):
                a, b = sorted(pair)
                if a in index and b in index:
                    pb.setCollisionFilterPair(body, body, index[a], index[b], 0,
                                              physicsClientId=self.client)
        self.arms.append(arm)
        return arm

    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        if self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1

    def __enter__(self) -> PyBulletWorld:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
