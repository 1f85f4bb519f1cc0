"""Find the user's mouth by registering a depth point cloud to a head model (thesis §2.5).

A stored head-model point cloud carries its mouth point. A new RGB-D cloud, already
in the robot's frame through the calibrated camera, is aligned to the model by
point-to-plane ICP. The head pose then puts the mouth point in the robot frame.

Why point-to-plane ICP rather than Discriminative Optimisation: DO learns its update
from training perturbations of one model. That is a training step per user, and
bounded to the perturbations it was trained on. Point-to-plane ICP needs only the
model and a coarse start. From the starts the feeding loop has (the last pose while
tracking, or a rough guess), it converges in a few iterations on this 2-core machine.

- Tracking (:func:`register`): correspondences within a shrinking distance gate, the
  worst share trimmed, the rest weighted by Tukey's biweight; one compiled 6 × 6
  Gauss-Newton step per iteration, BLAS held to one thread.
- A raw guess (:func:`locate`): the guess and eight turns of it, each moved so the
  centroid of the model's camera-facing side meets the cloud's, each refined briefly;
  the one overlapping the cloud most is refined fully.

``bench/perception.py`` compares both with Open3D's point-to-plane ICP.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from forkful.perception import icp_step
from forkful.perception.segmentation import PerceptionError


@dataclass(frozen=True)
class HeadModel:
    """Model points (n, 3) [m] with unit normals, and the mouth point, in the head frame."""

    points: np.ndarray
    normals: np.ndarray
    mouth: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "_tree", cKDTree(self.points))

    @property
    def tree(self) -> cKDTree:
        return self.__dict__["_tree"]


def head_surface(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A head-like surface (head frame: x towards the face, z up) at angles u (azimuth),
    v (elevation) [rad]: an ellipsoid with a nose and a mouth dimple."""
    a, b, c = 0.095, 0.075, 0.115  # [m] half depth, half width, half height
    x = a * np.cos(v) * np.cos(u)
    y = b * np.cos(v) * np.sin(u)
    z = c * np.sin(v)
    front = np.clip(np.cos(u), 0, None) ** 4
    nose = 0.025 * np.exp(-((u / 0.22) ** 2 + ((v - 0.05) / 0.22) ** 2))
    dimple = -0.008 * np.exp(-((u / 0.35) ** 2 + ((v + 0.42) / 0.10) ** 2))
    chin = 0.012 * np.exp(-((u / 0.4) ** 2 + ((v + 0.7) / 0.15) ** 2))
    bump = (nose + dimple + chin) * front
    return np.stack([x + bump * np.cos(v), y, z], axis=-1)


def make_head_model(samples: int = 120) -> HeadModel:
    """The default model: the head surface sampled on a grid, normals from the grid."""
    u = np.linspace(-np.pi, np.pi, 2 * samples, endpoint=False)
    v = np.linspace(-np.pi / 2 + 0.05, np.pi / 2 - 0.05, samples)
    U, V = np.meshgrid(u, v)
    P = head_surface(U, V)
    du = np.gradient(P, axis=1)
    dv = np.gradient(P, axis=0)
    n = np.cross(du, dv)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    outward = np.sign(np.sum(n * P, axis=-1, keepdims=True))
    mouth = head_surface(np.array(0.0), np.array(-0.42))
    return HeadModel(P.reshape(-1, 3), (n * outward).reshape(-1, 3), mouth)


@dataclass(frozen=True)
class Registration:
    """``T_world_head`` (4x4), the mouth in the world [m], fit error [m], inlier share."""

    T_world_head: np.ndarray
    mouth: np.ndarray
    rmse: float
    fitness: float
    iterations: int


def rigid(T: np.ndarray, what: str = "pose") -> np.ndarray:
    """``T`` as a 4x4 float array, checked to be a rigid transform."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise PerceptionError(f"{what} must be a finite 4x4 transform")
    R = T[:3, :3]
    if (not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0
            or not np.allclose(T[3], [0, 0, 0, 1])):
        raise PerceptionError(f"{what} must be a rigid transform (a rotation and a "
                              "translation, last row 0 0 0 1)")
    return T


def _apply(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


def facing_points(model: HeadModel, T_world_head: np.ndarray, viewpoint: np.ndarray,
                  ) -> np.ndarray:
    """The model's points (world frame) whose surface faces ``viewpoint`` [m]: roughly
    what a depth camera there sees of the head."""
    T = rigid(T_world_head, "T_world_head")
    world_n = model.normals @ T[:3, :3].T
    world_p = _apply(T, model.points)
    return world_p[np.sum(world_n * (np.asarray(viewpoint) - world_p), axis=1) > 0]


def coarse_start(model: HeadModel, cloud: np.ndarray, T_guess: np.ndarray,
                 viewpoint: np.ndarray) -> np.ndarray:
    """``T_guess`` moved so the model's side facing ``viewpoint`` [m] meets the cloud."""
    T = rigid(T_guess, "the guess").copy()
    facing = facing_points(model, T, viewpoint)
    if len(facing) < 10:
        return T
    T[:3, 3] += cloud.mean(axis=0) - facing.mean(axis=0)
    return T


@cache
def _threadpools() -> Any:
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _single_threaded() -> Any:
    """BLAS held to one thread: these solves are tiny, and two threads on a busy
    2-core machine only wait for each other."""
    return _threadpools().limit(limits=1, user_api="blas")


def _checked_cloud(cloud: np.ndarray) -> np.ndarray:
    cloud = np.ascontiguousarray(cloud, dtype=float)
    if cloud.ndim != 2 or cloud.shape[1] != 3 or len(cloud) < 50:
        raise PerceptionError(f"need a point cloud of at least 50 points (m, 3), got "
                              f"{cloud.shape}")
    if not np.all(np.isfinite(cloud)):
        raise PerceptionError("the point cloud has NaN or infinite coordinates")
    return cloud

#: Tukey's scale as a multiple of the gate: residuals past it weigh nothing.
KERNEL_SCALE = 1.0


def register(model: HeadModel, cloud: np.ndarray, T_init: np.ndarray,
             iterations: int = 30, gate: tuple[float, float] = (0.05, 0.01),
             trim: float = 1.0, tolerance: float = 1e-5, coarse_stride: int = 8
             ) -> Registration:
    """Point-to-plane ICP of a world cloud (m, 3) [m] to the model, from ``T_init``.

    Each iteration matches cloud points to their nearest model points within the gate
    [m] (shrinking from ``gate[0]`` to ``gate[1]`` over the first half), keeps the
    closest ``trim`` share (all by default), weighs them by Tukey's biweight with the
    gate as its scale, and takes one Gauss-Newton step
    (:mod:`~forkful.perception.icp_step`). While the gate shrinks, every
    ``coarse_stride``-th point is enough to find the basin; from then on every point
    counts, until a step is smaller than ``tolerance``."""
    cloud = _checked_cloud(cloud)
    T_head_world = np.linalg.inv(rigid(T_init, "T_init"))
    sparse = np.ascontiguousarray(cloud[::max(1, coarse_stride)])
    delta, move = np.zeros(6), np.eye(4)
    it = 0
    rmse = fitness = float("nan")
    with _single_threaded():
        for it in range(1, iterations + 1):
            shrink = min(1.0, (it - 1) / max(1, iterations // 2))
            limit = gate[0] + (gate[1] - gate[0]) * shrink
            points = sparse if shrink < 1.0 else cloud  # every point once the gate is set
            src = np.empty_like(points)
            icp_step.transform(T_head_world, points, src)  # the cloud in the head frame
            dist, idx = model.tree.query(src, distance_upper_bound=limit)
            matched = dist[np.isfinite(dist)]
            if matched.size < min(30, len(points)):
                raise PerceptionError("the cloud does not overlap the head model from this "
                                      "start")
            keep_below = limit
            if trim < 1.0:
                kth = max(30, int(trim * matched.size)) - 1
                keep_below = float(np.partition(matched, kth)[kth])
            # Robust while finding the basin; plain least squares within the last gate.
            scale = KERNEL_SCALE * limit if shrink < 1.0 else np.inf
            rmse, _ = icp_step.step(src, dist, idx, model.points, model.normals, keep_below,
                                    scale, delta)
            icp_step.motion(delta, move)
            T_head_world = move @ T_head_world
            fitness = matched.size / len(points)
            if np.linalg.norm(delta) < tolerance and shrink >= 1.0:
                break
    T_world_head = np.linalg.inv(T_head_world)
    return Registration(T_world_head, _apply(T_world_head, model.mouth[None])[0], float(rmse),
                        float(fitness), it)


#: The cold start's hypotheses about the guess: head turns (yaw, pitch) [rad].
HYPOTHESES = tuple((yaw, pitch) for yaw in (0.0, -0.45, 0.45) for pitch in (0.0, -0.35, 0.35))


def overlap(model: HeadModel, cloud: np.ndarray, T_world_head: np.ndarray,
            within: float = 0.005) -> float:
    """The share of the cloud within ``within`` [m] of the model posed at T_world_head."""
    src = _apply(np.linalg.inv(T_world_head), cloud)
    dist, _ = model.tree.query(src, distance_upper_bound=within)
    return float(np.isfinite(dist).mean())


def locate(model: HeadModel, cloud: np.ndarray, T_guess: np.ndarray, viewpoint: np.ndarray,
           ) -> Registration:
    """Registration from a raw guess (a cold start, no tracking yet).

    The guess is tried as it is and turned by each of :data:`HYPOTHESES` about the
    head's own centre, each moved onto the cloud by :func:`coarse_start` and refined
    by a short ICP; the one whose model meets most of the cloud (within 5 mm) is
    refined fully. A guess 30° off converges where one try would settle on a wrong
    fit of the smooth back of the head."""
    cloud = _checked_cloud(cloud)
    T_guess = rigid(T_guess, "the guess")
    best, best_overlap = None, -1.0
    for yaw, pitch in HYPOTHESES:
        turn = np.eye(4)
        turn[:3, :3] = Rotation.from_euler("zy", [yaw, pitch]).as_matrix()
        start = coarse_start(model, cloud, T_guess @ turn, viewpoint)
        try:
            short = register(model, cloud, start, iterations=8, gate=(0.05, 0.02))
        except PerceptionError:
            continue
        score = overlap(model, cloud, short.T_world_head)
        if score > best_overlap:
            best, best_overlap = short, score
    if best is None:
        raise PerceptionError("the cloud does not overlap the head model near this guess")
    return register(model, cloud, best.T_world_head, gate=(0.02, 0.01))


class HeadTracker:
    """Follows a moving head: each frame starts ICP from the last pose."""

    def __init__(self, model: HeadModel, T_start: np.ndarray, viewpoint: np.ndarray,
                 iterations: int = 15) -> None:
        self.model = model
        self.T = np.asarray(T_start, dtype=float)
        self.viewpoint = np.asarray(viewpoint, dtype=float)
        self.iterations = iterations
        self._started = False

    def update(self, cloud: np.ndarray) -> Registration:
        if not self._started:  # the first frame: from the raw guess
            result = locate(self.model, cloud, self.T, self.viewpoint)
        else:
            result = register(self.model, cloud, self.T, iterations=self.iterations,
                              gate=(0.03, 0.01))
        self.T, self._started = result.T_world_head, True
        return result
