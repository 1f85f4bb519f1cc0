"""Cross-robot transfer (thesis chapter 5): replay a tool trajectory on another arm.

A pickup taught on a small arm (the Niryo One) is a path of utensil-tip poses. To
replay it on a bigger arm at a food item, the path is moved so that its pick point
(the lowest tip position) lands on the food. Because picking up a slice is
rotationally symmetric, the path may also be turned about the vertical through the
food: N evenly spaced angles in [0, 2π). For every angle and every IK branch, the
arm follows the path with continuous IK. A candidate survives the checks in this
order: reachable at every waypoint, no joint jump, within the joint limits, within the
velocity limits at the replay speed, and free of collision. The cheapest survivor
wins; cost is the joint-space path length Σ‖Δq‖ [rad].

- UR5: start configurations from ``ur_analytic_ik`` (every branch); following with
  the same closed form, compiled (:mod:`forkful.robots.kinematics.ur_ik`).
- Other arms: damped-least-squares IK in Pinocchio from several seeds, each waypoint
  seeded with the last.
- Collisions: coal convex hulls through Pinocchio (:mod:`forkful.robots.collision`), checked in
  cost order so that most candidates never need a check. The UR5's fork is a box on
  its flange (its prongs left free to touch the food), checked against the arm, the
  table and the board.

Frames: poses are ``T_base_tip`` in the target robot's base frame, +z up, the table
top at z = 0. The utensil points along the tip frame's +x axis, as in the Niryo
recordings.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import ur_analytic_ik

from forkful.robots.collision import Board, CollisionChecker, ToolBox
from forkful.robots.kinematics import ur_ik
from forkful.robots.kinematics.dls import DLSIK
from forkful.robots.models.registry import load_robot
from forkful.server.errors import ForkfulError
from forkful.server.teaching.pose_trajectory import PoseTrajectory
from forkful.server.teaching.trajectory import Source, Trajectory

#: Why a candidate was kept or dropped, in the order the checks run.
REASONS = ("feasible", "unreachable", "joint_jump", "joint_limits", "velocity",
           "self_collision", "table", "board")


def fork_on_flange(length: float = 0.16) -> np.ndarray:
    """``T_tool0_tip`` of a fork ``length`` [m] straight out of a UR flange (tip x = flange z)."""
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    T[2, 3] = length
    return T


@dataclass(frozen=True)
class TransferConfig:
    """How candidates are made and judged."""

    rotations: int = 16  # N angles in [0, 2π)
    max_joint_step: float = 0.5  # [rad] largest change of any joint between waypoints
    duration_scale: float = 1.0  # replay duration / recorded duration
    velocity_scale: float = 1.0  # fraction of each joint's velocity limit allowed
    check_collisions: bool = True
    food_height: float = 0.005  # [m] the pick point sits this far above the board
    dls_seeds: int = 8  # start seeds for the DLS arms
    board: Board = field(default_factory=Board)


@dataclass
class Candidate:
    """One (angle, IK branch) attempt: its path q (n, dof) [rad] when it got that far."""

    angle: float  # [rad]
    rotation: int
    start: int
    reason: str
    detail: str = ""
    q: np.ndarray | None = None
    cost: float = float("inf")  # [rad] joint-space path length

    @property
    def feasible(self) -> bool:
        return self.reason == "feasible"


@dataclass
class TransferResult:
    """The best candidate (None if nothing worked), every candidate, and the output path."""

    best: Candidate | None
    candidates: list[Candidate]
    trajectory: Trajectory | None
    food: np.ndarray

    def reason_counts(self) -> dict[str, int]:
        counts = Counter(c.reason for c in self.candidates)
        return {r: counts[r] for r in REASONS if counts[r]}

    def summary(self) -> dict[str, Any]:
        b = self.best
        return {"feasible": b is not None, "food": self.food.tolist(),
                "angle": None if b is None else b.angle, "cost": None if b is None else b.cost,
                "reasons": self.reason_counts()}


def pick_index(T_tip: np.ndarray) -> int:
    """The waypoint where the utensil is lowest: where it meets the food."""
    return int(np.argmin(np.asarray(T_tip)[:, 2, 3]))


def place(T_tip: np.ndarray, food: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Copies of the path (n, 4, 4) with its pick point on ``food`` [m], each turned by an
    angle [rad] about the vertical through the food: (len(angles), n, 4, 4)."""
    T_tip = np.asarray(T_tip, dtype=float)
    pick = T_tip[pick_index(T_tip), :3, 3]
    c, s = np.cos(angles), np.sin(angles)
    R = np.zeros((len(angles), 4, 4))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
    R[:, 2, 2] = R[:, 3, 3] = 1.0
    R[:, :3, 3] = np.asarray(food, dtype=float)  # Trans(food) · Rz(angle)
    shift = np.eye(4)
    shift[:3, 3] = -pick
    return R[:, None] @ (shift @ T_tip)[None]


class Transfer:
    """Transfers tool paths onto one target robot in one scene (table and board)."""

    def __init__(self, robot: str, config: TransferConfig | None = None,
                 T_flange_tip: np.ndarray | None = None) -> None:
        self.config = config or TransferConfig()
        if self.config.rotations < 1:
            raise ForkfulError(f"rotations must be at least 1, got {self.config.rotations}")
        self.robot = load_robot(robot)
        self.is_ur5 = robot == "ur5"
        tool = None
        if T_flange_tip is None:
            T_flange_tip = fork_on_flange() if self.is_ur5 else np.eye(4)
            tool = ToolBox(T_flange_tip) if self.is_ur5 else None
        self.tool = tool
        self.T_tip_flange = np.linalg.inv(T_flange_tip)
        self.angles = 2 * np.pi * np.arange(self.config.rotations) / self.config.rotations
        self.checker: CollisionChecker | None = None
        self._self_checker: CollisionChecker | None = None
        if self.config.check_collisions:  # with the arm's own allowed-collision matrix
            self.checker = CollisionChecker(self.robot, board=self.config.board, tool=tool)
        self._dls = None if self.is_ur5 else DLSIK(self.robot)

    # -- candidates ---------------------------------------------------------------
    def food_point(self, xy: np.ndarray) -> np.ndarray:
        """Where the pick point goes for food at table position ``xy`` [m]."""
        z = self.config.board.size[2] + self.config.food_height
        return np.array([float(xy[0]), float(xy[1]), z])

    def candidates(self, times: np.ndarray, T_tip: np.ndarray, food_xy: np.ndarray,
                   rotations: np.ndarray | None = None) -> list[Candidate]:
        """Every (angle, branch) candidate at ``food_xy``, checked except for collisions."""
        rot_idx = np.arange(len(self.angles)) if rotations is None else np.asarray(rotations)
        targets = place(T_tip, self.food_point(food_xy), self.angles[rot_idx])
        return self._candidates(times, targets, rot_idx)

    def _candidates(self, times: np.ndarray, targets: np.ndarray, rot_idx: np.ndarray
                    ) -> list[Candidate]:
        """Candidates for tool paths ``targets`` (R, n, 4, 4), one per rotation index."""
        flange = targets @ self.T_tip_flange
        if self.is_ur5:
            paths, status, where, starts_of = self._follow_ur5(flange)
        else:
            paths, status, where, starts_of = self._follow_dls(flange)
        ok = status == ur_ik.FOLLOW_OK
        judged = self._judge_all(paths[ok], times) if ok.any() else ([], [], paths[ok], [])
        verdicts = iter(zip(*judged, strict=True))
        out: list[Candidate] = []
        for s, (r, k) in enumerate(starts_of):
            angle, rot = float(self.angles[rot_idx[r]]), int(rot_idx[r])
            if status[s] == ur_ik.FOLLOW_UNREACHABLE:
                out.append(Candidate(angle, rot, k, "unreachable",
                                     f"no IK solution at waypoint {where[s]}"))
            elif status[s] == ur_ik.FOLLOW_JUMP:
                out.append(Candidate(angle, rot, k, "joint_jump",
                                     f"a joint jumps more than {self.config.max_joint_step} rad "
                                     f"at waypoint {where[s]}"))
            else:
                reason, detail, q, cost = next(verdicts)
                out.append(Candidate(angle, rot, k, reason, detail, q, cost))
        for r in range(len(rot_idx)):  # angles where not even the start was reachable
            if not any(rr == r for rr, _ in starts_of):
                out.append(Candidate(float(self.angles[rot_idx[r]]), int(rot_idx[r]), -1,
                                     "unreachable", "no IK solution at the start"))
        return out

    def _follow_ur5(self, flange: np.ndarray) -> tuple:
        T_ur = ur_ik.FLIP @ flange  # Pinocchio's base_link -> UR's base
        solutions = ur_ik.inverse_fast(T_ur)
        starts, start_path, starts_of = [], [], []
        for r in range(T_ur.shape[0]):
            if not np.any(np.isfinite(solutions[r, 0, :, 0])):
                continue
            for k, q0 in enumerate(ur_analytic_ik.ur5.inverse_kinematics(T_ur[r, 0])):
                starts.append(np.asarray(q0, dtype=float).ravel())
                start_path.append(r)
                starts_of.append((r, k))
        if not starts:
            return np.empty((0, flange.shape[1], 6)), np.empty(0), np.empty(0), []
        paths, status, where = ur_ik.follow(solutions, np.array(starts), np.array(start_path),
                                            self.config.max_joint_step)
        return paths, status, where, starts_of

    def _follow_dls(self, flange: np.ndarray) -> tuple:
        assert self._dls is not None
        rng = np.random.default_rng(0)
        robot, n = self.robot, flange.shape[1]
        seeds = [robot.home] + [robot.random_configuration(rng)
                                for _ in range(self.config.dls_seeds - 1)]
        paths, status, where, starts_of = [], [], [], []
        for r in range(flange.shape[0]):
            found: list[np.ndarray] = []
            for seed in seeds:
                res = self._dls.solve(flange[r, 0], seed)
                if res.converged and not any(np.allclose(res.q, f, atol=1e-3) for f in found):
                    found.append(res.q)
            for k, q0 in enumerate(found):
                path = np.full((n, robot.dof), np.nan)
                path[0] = q0
                code, at = ur_ik.FOLLOW_OK, 0
                for i in range(1, n):
                    res = self._dls.solve(flange[r, i], path[i - 1])
                    if not res.converged:
                        code, at = ur_ik.FOLLOW_UNREACHABLE, i
                        break
                    if np.max(np.abs(res.q - path[i - 1])) > self.config.max_joint_step:
                        code, at = ur_ik.FOLLOW_JUMP, i
                        break
                    path[i] = res.q
                paths.append(path)
                status.append(code)
                where.append(at)
                starts_of.append((r, k))
        return np.array(paths), np.array(status), np.array(where), starts_of

    def _judge_all(self, q: np.ndarray, times: np.ndarray,
                   ) -> tuple[list[str], list[str], np.ndarray, list[float]]:
        """Joint limits, velocity and cost of followed paths q (S, n, dof), all at once.

        A joint whose range spans a full turn may be shifted by 2πk as a whole (the
        closed form returns angles in [-π, π)); the k nearest to centring it is used.
        """
        robot = self.robot
        lo, hi = q.min(axis=1), q.max(axis=1)  # (S, dof)
        k_min = np.ceil((robot.lower - lo) / (2 * np.pi) - 1e-12)
        k_max = np.floor((robot.upper - hi) / (2 * np.pi) + 1e-12)
        limits_ok = k_min <= k_max
        k = np.clip(np.round(-(lo + hi) / 2 / (2 * np.pi)), k_min, k_max)
        q = q + 2 * np.pi * np.where(limits_ok, k, 0.0)[:, None, :]
        step = np.diff(q, axis=1)
        dt = np.diff(times) * self.config.duration_scale
        speed = np.abs(step) / dt[None, :, None]
        limit = robot.velocity_limits * self.config.velocity_scale
        too_fast = speed > limit
        costs = np.sum(np.linalg.norm(step, axis=2), axis=1)
        reasons, details, cost_out = [], [], []
        for s in range(q.shape[0]):
            if not limits_ok[s].all():
                j = int(np.argmin(limits_ok[s]))
                reasons.append("joint_limits")
                details.append(f"{robot.joint_names[j]} needs [{lo[s, j]:.2f}, {hi[s, j]:.2f}] rad")
                cost_out.append(float("inf"))
            elif too_fast[s].any():
                i, j = np.argwhere(too_fast[s])[0]
                reasons.append("velocity")
                details.append(f"{robot.joint_names[j]} at {speed[s, i, j]:.2f} rad/s (limit "
                               f"{limit[j]:.2f}) at t = {times[i + 1] - times[0]:.2f} s")
                cost_out.append(float("inf"))
            else:
                reasons.append("feasible")
                details.append("")
                cost_out.append(float(costs[s]))
        return reasons, details, q, cost_out

    # -- choosing -----------------------------------------------------------------
    def choose(self, candidates: list[Candidate], food_xy: np.ndarray,
               rotations: set[int] | None = None, checker: CollisionChecker | None = None,
               board_xy: np.ndarray | None = None) -> Candidate | None:
        """The cheapest collision-free feasible candidate (collision-checked in cost order;
        a candidate found colliding keeps that reason). The board lies centred under
        the food unless ``board_xy`` [m] says where it is."""
        checker = checker or self.checker
        pool = [c for c in candidates if c.feasible and (rotations is None or
                                                          c.rotation in rotations)]
        if checker is not None and pool:
            checker.place_board(food_xy if board_xy is None else board_xy)
        for c in sorted(pool, key=lambda c: c.cost):
            if checker is None:
                return c
            assert c.q is not None
            hit = checker.first_collision(c.q)
            if hit is None:
                return c
            where, what = hit
            c.reason = what.split(":", 1)[0]
            c.detail = f"{what.split(':', 1)[1]} at waypoint {where}"
        return None

    def identity(self, poses: PoseTrajectory) -> TransferResult:
        """``poses`` replayed where and as they were recorded (no move, no turn).

        For a recording of this very robot this must be feasible, because the arm did
        it: the check a model cannot dodge (its kinematics, limits and geometry)."""
        T_tip = poses.matrices()
        pick = T_tip[pick_index(T_tip), :3, 3]
        cands = self._candidates(poses.times, T_tip[None], np.array([0]))
        if self.config.check_collisions and self._self_checker is None:
            # Only the arm itself: the table of the recording is not known (the UR5 file's
            # fork goes 4 cm below the base's plane), and is not this model's to answer for.
            self._self_checker = CollisionChecker(self.robot, scene=False, tool=self.tool)
        return self._result(poses, cands, pick[:2], pick, self._self_checker)

    def transfer(self, poses: PoseTrajectory, food_xy: np.ndarray,
                 rotate: bool = True, board_xy: np.ndarray | None = None) -> TransferResult:
        """The best replay of ``poses`` on this robot for food at ``food_xy`` [m] (on a
        board centred there, or at ``board_xy``)."""
        T_tip = poses.matrices()
        cands = self.candidates(poses.times, T_tip, np.asarray(food_xy, dtype=float),
                                None if rotate else np.array([0]))
        return self._result(poses, cands, np.asarray(food_xy, dtype=float),
                            self.food_point(food_xy), board_xy=board_xy)

    def _result(self, poses: PoseTrajectory, cands: list[Candidate], food_xy: np.ndarray,
                food: np.ndarray, checker: CollisionChecker | None = None,
                board_xy: np.ndarray | None = None) -> TransferResult:
        best = self.choose(cands, food_xy, checker=checker, board_xy=board_xy)
        traj = None
        if best is not None:
            assert best.q is not None
            traj = Trajectory(times=poses.times - poses.times[0], positions=best.q,
                              robot=self.robot.name, source=Source.RETARGETED,
                              name=f"{poses.name or 'trajectory'} on {self.robot.name}",
                              meta={"angle": best.angle, "cost": best.cost,
                                    "food": list(map(float, food_xy)),
                                    "time_origin": float(poses.times[0])})
        return TransferResult(best, cands, traj, np.asarray(food, dtype=float))
