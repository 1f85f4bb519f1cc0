"""A pinhole camera (OpenCV intrinsics and distortion), where it sits, and the table plane
(thesis section 2.2).

Camera axes follow OpenCV: x right, y down, z forward out of the lens. A pixel
becomes a ray in the world, and the ray meets the table plane raised by the object's
height. Intersecting the raised plane, not the table itself, corrects x and y as well
as z: a tennis ball's centre 3 cm up would otherwise land on the table *behind* the
ball. A region of interest drawn on the table is projected into the image and filled
into a mask.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from forkful.perception.segmentation import PerceptionError
from forkful.robots.models.robot_model import RobotModel


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics K (3x3) [px], distortion (OpenCV order k1 k2 p1 p2 [k3]), size [px]."""

    K: np.ndarray
    width: int
    height: int
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))

    @classmethod
    def from_fov(cls, width: int, height: int, vertical_fov: float) -> PinholeCamera:
        """A distortion-free camera with its principal point at the image centre.

        ``vertical_fov`` [rad]. The centre of an image ``width`` pixels wide lies at
        x = (width - 1) / 2 in OpenCV's pixel coordinates (pixel centres are integers).
        """
        f = height / 2 / np.tan(vertical_fov / 2)
        K = np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])
        return cls(K, width, height)

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit ray directions in the camera frame (n, 3) for pixels uv (n, 2) [px]."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2)
        xy = cv2.undistortPoints(uv, self.K, self.dist).reshape(-1, 2)
        d = np.column_stack([xy, np.ones(len(xy))])
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def project(self, points_camera: np.ndarray) -> np.ndarray:
        """Pixels (n, 2) of points (n, 3) in the camera frame (z > 0)."""
        pts = np.asarray(points_camera, dtype=np.float64).reshape(-1, 3)
        uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self.dist)
        return uv.reshape(-1, 2)


@dataclass(frozen=True)
class FixedMount:
    """A camera fixed in the world at ``T_world_camera`` (4x4)."""

    T_world_camera: np.ndarray

    def pose(self, q: np.ndarray | None = None) -> np.ndarray:
        return np.asarray(self.T_world_camera, dtype=float)


@dataclass(frozen=True)
class WristMount:
    """A camera on a robot link: ``T_world_camera = T_world_base · fk_link(q) · T_link_camera``."""

    robot: RobotModel
    link: str
    T_link_camera: np.ndarray
    T_world_base: np.ndarray = field(default_factory=lambda: np.eye(4))

    def pose(self, q: np.ndarray | None = None) -> np.ndarray:
        if q is None:
            raise PerceptionError("a wrist camera's pose needs the robot's joint angles q")
        return self.T_world_base @ self.robot.frame_pose(q, self.link) @ self.T_link_camera


def locate_on_table(camera: PinholeCamera, T_world_camera: np.ndarray, uv: np.ndarray,
                    table_z: float = 0.0, height: float = 0.0) -> np.ndarray:
    """World points (n, 3) [m] where the rays of pixels uv (n, 2) meet z = table_z + height.

    ``height`` [m] is how far the object's centre is above the table (3 cm for a tennis
    ball): the ray meets that raised plane, which moves x and y as well as z.
    """
    T = np.asarray(T_world_camera, dtype=float)
    d = camera.rays(uv) @ T[:3, :3].T  # world directions
    origin = T[:3, 3]
    plane = table_z + height
    with np.errstate(divide="ignore"):
        s = (plane - origin[2]) / d[:, 2]
    if np.any(~np.isfinite(s)) or np.any(s <= 0):
        raise PerceptionError("a pixel's ray never meets the table (it points at or above "
                              "the horizon)")
    return origin + s[:, None] * d


def table_roi_mask(camera: PinholeCamera, T_world_camera: np.ndarray, polygon: np.ndarray,
                   table_z: float = 0.0) -> np.ndarray:
    """The image mask (255 inside) of a convex polygon (m, 2) [m] drawn on the table."""
    poly = np.asarray(polygon, dtype=np.float64)
    world = np.column_stack([poly[:, :2], np.full(len(poly), table_z)])
    T_camera_world = np.linalg.inv(np.asarray(T_world_camera, dtype=float))
    pts = world @ T_camera_world[:3, :3].T + T_camera_world[:3, 3]
    if np.any(pts[:, 2] <= 0):
        raise PerceptionError("part of the region of interest is behind the camera")
    uv = camera.project(pts)
    mask = np.zeros((camera.height, camera.width), np.uint8)
    cv2.fillConvexPoly(mask, np.round(uv).astype(np.int32), 255)
    return mask


__all__ = ["FixedMount", "PinholeCamera", "WristMount", "locate_on_table", "table_roi_mask"]
