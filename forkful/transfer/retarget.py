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

- UR5: start configurations from every branch of the closed form; following with
  the same closed form, compiled (:mod:`forkful.robots.kinematics.ur_ik`).
- Other arms: compiled damped-least-squares IK on the chain read from the model
  (:mod:`forkful.robots.kinematics.chain_ik`), each waypoint seeded with the last.
  Starts: every branch of the closed form where the wrist is spherical (the Niryo
  One, :mod:`forkful.robots.kinematics.spherical_wrist`); elsewhere a neighbouring
  cell's starts (in a workspace map), the sampled configurations nearest the start
  pose, and fixed random seeds.
- Collisions: coal convex hulls through Pinocchio (:mod:`forkful.robots.collision`), checked in
  cost order so that most candidates never need a check. The arm's utensil (its fork
  for a pickup, its spoon for a scoop: :mod:`forkful.robots.models.utensils`) is a box
  on its tool frame (the prongs or the bowl left free to touch the food), checked
  against the arm, the table and the board.

Frames: poses are ``T_base_tip`` in the target robot's base frame, +z up, the table
top at z = 0. The utensil points along the tip frame's +x axis, as in the Niryo
recordings.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from forkful.errors import ForkfulError
from forkful.robots.collision import Board, CollisionChecker
from forkful.robots.kinematics import path_limits, ur_ik
from forkful.robots.kinematics.chain_follow import follow_chain
from forkful.robots.kinematics.chain_ik import Chain, SeedAtlas
from forkful.robots.kinematics.spherical_wrist import SphericalWrist
from forkful.robots.models.registry import load_robot
from forkful.robots.models.utensils import tool_box
from forkful.robots.models.utensils import utensil as utensil_of
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import Source, Trajectory

#: Fixed seeds tried beside a neighbouring cell's starts (all of them without any), and
#: the sampled configurations nearest the start pose tried too.
WARM_RANDOM_SEEDS, ATLAS_SEEDS = 3, 4

#: Why a candidate was kept or dropped, in the order the checks run; "simulation": a
#: caller's check in the full scene (PyBullet, its dishes too) refused the chosen one.
REASONS = ("feasible", "unreachable", "joint_jump", "joint_limits", "velocity",
           "self_collision", "table", "board", "simulation")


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
    table_z: float = 0.0  # [m] the table top in the base frame
    #: [m] the pick point's height in the base frame; default: the board's top plus
    #: ``food_height`` (a scoop's depth in its dish says it instead)
    food_z: float | None = None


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
    pick: int = 0  # the waypoint where the tool meets the food
    free_in: tuple[int, float, float] | None = None  # (checker, board x, y) found free in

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
                 T_flange_tip: np.ndarray | None = None, utensil: str = "fork") -> None:
        """``utensil``: the arm's own utensil the path's tip is (its fork for a pickup,
        its spoon for a scoop), collided as its box; ``T_flange_tip`` instead: a bare
        tip on the tool frame, with no box."""
        self.config = config or TransferConfig()
        if self.config.rotations < 1:
            raise ForkfulError(f"rotations must be at least 1, got {self.config.rotations}")
        self.robot = load_robot(robot)
        self.is_ur5 = robot == "ur5"
        tool = None
        if T_flange_tip is None:  # the arm's own utensil, checked as a box
            T = utensil_of(robot, utensil)
            T_flange_tip = np.eye(4) if T is None else T
            tool = tool_box(robot, utensil)
        self.tool = tool
        self.T_tip_flange = np.linalg.inv(T_flange_tip)
        self.angles = 2 * np.pi * np.arange(self.config.rotations) / self.config.rotations
        self.checker: CollisionChecker | None = None
        self._self_checker: CollisionChecker | None = None
        if self.config.check_collisions:  # with the arm's own allowed-collision matrix
            self.checker = CollisionChecker(self.robot, table_z=self.config.table_z,
                                            board=self.config.board, tool=tool)
        # The chain ends at the utensil's tip: a five-joint arm's free roll is about it.
        self._chain = None if self.is_ur5 else Chain.from_robot(self.robot, T_flange_tip)
        # A spherical wrist (the Niryo One): every start branch in closed form; other
        # chains search from sampled poses near the start.
        self._wrist = None if self._chain is None else SphericalWrist.from_chain(self._chain)
        self._atlas = (None if self._chain is None or self._wrist is not None
                       else SeedAtlas(self._chain))
        rng = np.random.default_rng(0)  # the same seeds in every process
        self._seeds = np.array([self.robot.home] + [
            self.robot.random_configuration(rng) for _ in range(self.config.dls_seeds - 1)])

    # -- candidates ---------------------------------------------------------------
    def food_point(self, xy: np.ndarray) -> np.ndarray:
        """Where the pick point goes for food at table position ``xy`` [m]."""
        c = self.config
        z = c.table_z + c.board.size[2] + c.food_height if c.food_z is None else c.food_z
        return np.array([float(xy[0]), float(xy[1]), z])

    def candidates(self, times: np.ndarray, T_tip: np.ndarray, food_xy: np.ndarray,
                   rotations: np.ndarray | None = None,
                   warm: dict[int, np.ndarray] | None = None) -> list[Candidate]:
        """Every (angle, branch) candidate at ``food_xy``, checked except for collisions.

        ``warm`` (arms without a closed form): the IK starts found at a neighbouring
        cell, by rotation index; they seed this cell first, and are replaced by this
        cell's (continuation across a workspace map)."""
        rot_idx = np.arange(len(self.angles)) if rotations is None else np.asarray(rotations)
        targets = place(T_tip, self.food_point(food_xy), self.angles[rot_idx])
        return self._candidates(times, targets, rot_idx, warm)

    def _candidates(self, times: np.ndarray, targets: np.ndarray, rot_idx: np.ndarray,
                    warm: dict[int, np.ndarray] | None = None) -> list[Candidate]:
        """Candidates for tool paths ``targets`` (R, n, 4, 4), one per rotation index."""
        if self.is_ur5:
            paths, status, where, starts_of = self._follow_ur5(targets @ self.T_tip_flange)
        else:
            paths, status, where, starts_of = self._follow_dls(targets, rot_idx, warm)
        ok = status == ur_ik.FOLLOW_OK
        judged = self.judge(paths[ok], times) if ok.any() else ([], [], paths[ok], [])
        verdicts = iter(zip(*judged, strict=True))
        pick = pick_index(targets[0])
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
                out.append(Candidate(angle, rot, k, reason, detail, q, cost, pick))
        started = {r for r, _ in starts_of}
        for r in range(len(rot_idx)):  # angles where not even the start was reachable
            if r not in started:
                out.append(Candidate(float(self.angles[rot_idx[r]]), int(rot_idx[r]), -1,
                                     "unreachable", "no IK solution at the start"))
        return out

    def _follow_ur5(self, flange: np.ndarray) -> tuple:
        T_ur = ur_ik.FLIP @ flange  # Pinocchio's base_link -> UR's base
        # Every branch of the closed form at the first waypoint starts a path.
        paths, status, where, start_path, branch = ur_ik.follow_all(
            T_ur, self.config.max_joint_step)
        starts_of = list(zip(start_path.tolist(), branch.tolist(), strict=True))
        return paths, status, where, starts_of

    def _follow_dls(self, tips: np.ndarray, rot_idx: np.ndarray,
                    warm: dict[int, np.ndarray] | None) -> tuple:
        """Compiled DLS from the fixed seeds, and first from ``warm`` starts (rotation
        index -> starts (k, dof) found at a neighbouring cell), which are updated."""
        assert self._chain is not None
        R, dof = tips.shape[0], self.robot.dof
        if self._wrist is not None:  # the closed form's branches are the starts
            seeds = self._wrist.solve(tips[:, 0])  # (R, 8, dof)
            finite = np.all(np.isfinite(seeds), axis=2)
            n_seeds = finite.sum(axis=1)
            seeds = np.array([np.vstack([s[f], s[~f]]) for s, f in zip(seeds, finite,
                                                                         strict=True)])
            return self._followed(tips, seeds, n_seeds, rot_idx, None)
        assert self._atlas is not None
        near = self._atlas.near(tips[:, 0], ATLAS_SEEDS)  # (R, k, dof)
        extra = 0 if warm is None else max((len(v) for v in warm.values()), default=0)
        seeds = np.zeros((R, extra + ATLAS_SEEDS + len(self._seeds), dof))
        n_seeds = np.zeros(R, dtype=np.int64)
        for r in range(R):
            carried = np.empty((0, dof)) if warm is None else warm.get(int(rot_idx[r]),
                                                                       np.empty((0, dof)))
            # A neighbour's starts first, then the sampled poses nearest this start,
            # then the fixed seeds (all of them where the neighbour had none).
            fixed = self._seeds[:WARM_RANDOM_SEEDS] if len(carried) else self._seeds
            mine = np.vstack([carried, near[r], fixed])
            seeds[r, :len(mine)] = mine
            n_seeds[r] = len(mine)
        return self._followed(tips, seeds, n_seeds, rot_idx, warm)

    def _followed(self, tips: np.ndarray, seeds: np.ndarray, n_seeds: np.ndarray,
                  rot_idx: np.ndarray, warm: dict[int, np.ndarray] | None) -> tuple:
        """:func:`follow_chain` from the seeds, its starts kept in ``warm``."""
        assert self._chain is not None
        R = tips.shape[0]
        paths, status, where, start_path, starts, n_starts = follow_chain(
            self._chain, tips, np.nan_to_num(seeds), n_seeds, self.config.max_joint_step)
        if warm is not None:
            for r in range(R):
                warm[int(rot_idx[r])] = starts[r, :n_starts[r]].copy()
        counter: Counter[int] = Counter()
        starts_of = []
        for r in start_path.tolist():
            starts_of.append((r, counter[r]))
            counter[r] += 1
        return paths, status, where, starts_of

    def judge(self, q: np.ndarray, times: np.ndarray,
              ) -> tuple[list[str], list[str], np.ndarray, list[float]]:
        """Joint limits, velocity and cost of followed paths q (S, n, dof), all at once.

        A joint whose range spans a full turn may be shifted by 2πk as a whole (the
        closed form returns angles in [-π, π)); the k nearest to centring it is used.
        """
        robot = self.robot
        dt = np.diff(times) * self.config.duration_scale
        limit = robot.velocity_limits * self.config.velocity_scale
        v = path_limits.judge_paths(q, dt, robot.lower, robot.upper, limit)
        reasons, details, cost_out = [], [], []
        for s, code in enumerate(v["code"]):
            j = int(v["joint"][s])
            if code == path_limits.OUT_OF_LIMITS:
                reasons.append("joint_limits")
                details.append(f"{robot.joint_names[j]} needs [{v['lo'][s, j]:.2f}, "
                               f"{v['hi'][s, j]:.2f}] rad")
            elif code == path_limits.TOO_FAST:
                i = int(v["index"][s])
                reasons.append("velocity")
                details.append(f"{robot.joint_names[j]} at {v['speed'][s]:.2f} rad/s (limit "
                               f"{limit[j]:.2f}) at t = {times[i + 1] - times[0]:.2f} s")
            else:
                reasons.append("feasible")
                details.append("")
            cost_out.append(float(v["cost"][s]))
        q = v["q"]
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
        board = np.asarray(food_xy if board_xy is None else board_xy, dtype=float)
        scene = (id(checker), float(board[0]), float(board[1]))
        if checker is not None and pool:
            checker.place_board(board)
        for c in sorted(pool, key=lambda c: c.cost):
            if checker is None or c.free_in == scene:  # already checked in this scene
                return c
            assert c.q is not None
            hit = checker.any_collision(c.q, hot=(c.pick,))
            if hit is None:
                c.free_in = scene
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
