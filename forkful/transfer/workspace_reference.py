"""A slow, independent reference for workspace maps: many random IK seeds per cell.

The fast maps seed each cell's IK from its neighbour's answers and a few fixed seeds
(arms without a closed form), or take every closed-form branch (the UR5). This
reference instead starts Pinocchio's damped least squares
(:class:`~forkful.robots.kinematics.dls.DLSIK`, not the compiled solver) from
``seeds`` random configurations at every rotation, follows each distinct start
waypoint by waypoint, and judges the paths with the same checks. A five-joint arm
(free roll about the utensil) uses the compiled solver from the same random seeds,
as Pinocchio's solver asks for the full pose.

A cell that the reference finds feasible must be feasible in the map. The converse
need not hold: the reference may miss a branch that the map's seeds find.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forkful.robots.kinematics import ur_ik
from forkful.robots.kinematics.chain_follow import same_start
from forkful.robots.kinematics.chain_ik import Chain
from forkful.robots.kinematics.dls import DLSIK
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.transfer.retarget import Candidate, Transfer, place
from forkful.transfer.workspace import WorkspaceMaps


@dataclass(frozen=True)
class ReferenceCell:
    """The reference's verdict at one cell: best costs [rad] (None: infeasible)."""

    xy: tuple[float, float]
    cost_with: float | None
    cost_without: float | None


class ReferenceMap:
    """Judges single cells of a transfer's map from many random seeds."""

    def __init__(self, transfer: Transfer, seeds: int = 64, rng_seed: int = 1) -> None:
        self.transfer = transfer
        robot = transfer.robot
        rng = np.random.default_rng(rng_seed)
        self.seeds = [robot.random_configuration(rng) for _ in range(seeds)]
        self._dls = DLSIK(robot, max_iterations=200)
        self._chain = Chain.from_robot(robot, np.linalg.inv(transfer.T_tip_flange))

    def _solve(self, T_tip: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        if self._chain.free_roll:
            q, ok, _ = self._chain.solve(T_tip, seed, max_iterations=200)
            return q if ok else None
        res = self._dls.solve(T_tip @ self.transfer.T_tip_flange, seed)
        return res.q if res.converged else None

    def _follow(self, tips: np.ndarray, q0: np.ndarray, max_step: float
                ) -> tuple[int, int, np.ndarray]:
        path = np.full((len(tips), len(q0)), np.nan)
        path[0] = q0
        for i in range(1, len(tips)):
            q = self._solve(tips[i], path[i - 1])
            if q is None:
                return ur_ik.FOLLOW_UNREACHABLE, i, path
            if np.max(np.abs(q - path[i - 1])) > max_step:
                return ur_ik.FOLLOW_JUMP, i, path
            path[i] = q
        return ur_ik.FOLLOW_OK, 0, path

    def cell(self, poses: PoseTrajectory, xy: np.ndarray) -> ReferenceCell:
        """The best cost with and without rotation at food ``xy`` [m]."""
        tr = self.transfer
        xy = np.asarray(xy, dtype=float)
        tips = place(poses.matrices(), tr.food_point(xy), tr.angles)
        followed, owners = [], []
        for r in range(len(tr.angles)):
            starts: list[np.ndarray] = []
            for seed in self.seeds:
                q = self._solve(tips[r, 0], seed)
                if q is not None and not any(same_start(q, s) for s in starts):
                    starts.append(q)
            for q0 in starts:
                status, _, path = self._follow(tips[r], q0, tr.config.max_joint_step)
                if status == ur_ik.FOLLOW_OK:
                    followed.append(path)
                    owners.append(r)
        cands = []
        if followed:
            reasons, details, q, costs = tr.judge(np.array(followed), poses.times)
            for k, r in enumerate(owners):
                cands.append(Candidate(float(tr.angles[r]), r, k, reasons[k], details[k], q[k],
                                       costs[k], int(np.argmin(tips[r, :, 2, 3]))))
        best0 = tr.choose(cands, xy, rotations={0})
        best = tr.choose(cands, xy)
        return ReferenceCell((float(xy[0]), float(xy[1])),
                             None if best is None else best.cost,
                             None if best0 is None else best0.cost)


def sample_cells(maps: WorkspaceMaps, count: int, reach: float,
                 rng: np.random.Generator) -> list[int]:
    """Flat indices of cells to check: up to half where the map is feasible, the rest
    within ``reach`` [m] of the base where it is not (where a missed branch shows)."""
    X, Y = np.meshgrid(maps.xs, maps.ys)
    ok = np.isfinite(maps.cost_with).ravel()
    inside = (np.hypot(X, Y).ravel() <= reach) & ~ok
    picks: list[int] = []
    for pool, k in ((np.flatnonzero(ok), count // 2), (np.flatnonzero(inside), count)):
        take = min(len(pool), k, count - len(picks))
        if take:
            picks += rng.choice(pool, size=take, replace=False).tolist()
    return sorted(picks)
