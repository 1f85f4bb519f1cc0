"""The UR5's wrist camera and fork (thesis Fig. 5.3), and the pose it looks from.

The camera sits on the flange (``tool0``) beside the fork, looking the way the fork
points, as the thesis's RealSense does: 7 cm off the fork's axis, 3 cm out. The fork
is a straight 16 cm tool out of the flange; its tip frame's +x runs along the prongs
(:func:`forkful.robots.models.utensils.fork_on_flange`).

The look pose puts the camera straight above the middle of the board and plate, high
enough to see both; the arm's joints there come from damped-least-squares IK.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from forkful.errors import ForkfulError
from forkful.perception.camera import PinholeCamera
from forkful.plating.layout import PlatingLayout
from forkful.robots.kinematics.dls import DLSIK
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.models.utensils import fork_on_flange

FORK_LENGTH = 0.16  # [m] flange to tip
#: Seeds for the look pose's IK [rad]: elbow up, wrist down, over the table's right.
LOOK_SEEDS = ((-0.3, -1.7, 1.6, -1.5, -1.57, 0.0), (0.3, -1.5, 1.3, -1.4, -1.57, 0.0))


def camera_on_flange(offset: float = 0.07, out: float = 0.03) -> np.ndarray:
    """``T_tool0_camera``: optical axis along the flange's z (the fork), image x along
    the flange's y, ``offset`` [m] off the axis and ``out`` [m] along it."""
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    T[:3, 3] = [-offset, 0.0, out]
    return T


@dataclass(frozen=True)
class WristCamera:
    """The camera's intrinsics and where it sits on the flange."""

    camera: PinholeCamera = field(
        default_factory=lambda: PinholeCamera.from_fov(320, 240, np.radians(45.0)))
    T_tool0_camera: np.ndarray = field(default_factory=camera_on_flange)
    T_tool0_tip: np.ndarray = field(default_factory=lambda: fork_on_flange(FORK_LENGTH))

    def pose(self, model: RobotModel, q: np.ndarray) -> np.ndarray:
        """``T_base_camera`` at joints ``q`` [rad] (FK of the mount)."""
        return model.fk(q) @ self.T_tool0_camera

    def tip(self, model: RobotModel, q: np.ndarray) -> np.ndarray:
        """``T_base_tip`` of the fork at joints ``q`` [rad]."""
        return model.fk(q) @ self.T_tool0_tip

    def look_from(self, layout: PlatingLayout, height: float = 0.66) -> np.ndarray:
        """``T_base_camera`` straight above the middle of board and plate, ``height`` [m]
        over the table, image right along +y and image down along +x."""
        board, plate = np.asarray(layout.board_center), np.asarray(layout.plate_center)
        middle = (board + plate) / 2
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2] = [0, 1, 0], [1, 0, 0], [0, 0, -1]
        T[:3, 3] = [middle[0], middle[1], height]
        return T

    def look_pose(self, model: RobotModel, layout: PlatingLayout) -> np.ndarray:
        """The arm's joints [rad] putting the camera at :meth:`look_from`."""
        target = self.look_from(layout) @ np.linalg.inv(self.T_tool0_camera)
        ik = DLSIK(model, tolerance=1e-7)
        for seed in LOOK_SEEDS:
            result = ik.solve(target, np.asarray(seed, dtype=float))
            if result.converged and model.within_limits(result.q):
                return result.q
        raise ForkfulError(f"{model.name} cannot hold its camera above the board and plate; "
                           "move them nearer the arm")
