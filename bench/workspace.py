"""Benchmark: both workspace maps (Figs. 5.5-5.6) for the UR5, against a naive method.

    python bench/workspace.py [--json] [--resolution 0.02] [--baseline-cells 24]

Ours: ``forkful.server.teaching.workspace.compute_maps``: 1.6 m x 1.6 m around the base at
2 cm (6400 cells), 16 rotations, a 100-waypoint fork pickup, 2 worker processes;
closed-form IK for every branch, collision checks (coal) only in cost order.

Baseline, in the same run: PyBullet's numerical IK (``calculateInverseKinematics``,
seeded from the last waypoint) and a PyBullet collision check (self, table, board) at
every waypoint of every rotation, on an even subsample of cells. Its time per cell is
scaled to the whole grid for the ratio. Goal: ours <= 60 s.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pybullet as pb

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from forkful.robots.models.registry import load_robot
from forkful.robots.transforms import matrix_to_pose, wxyz_to_xyzw
from forkful.server.teaching.retarget import TransferConfig, fork_on_flange, place
from forkful.server.teaching.synthetic import fork_pickup
from forkful.server.teaching.workspace import compute_maps

GOAL_S = 60.0


class NaivePyBullet:
    """PyBullet IK plus a PyBullet collision check at every waypoint, every rotation."""

    def __init__(self, config: TransferConfig) -> None:
        self.robot = load_robot("ur5")
        self.config = config
        self.cid = pb.connect(pb.DIRECT)
        for p in self.robot.spec.mesh_search_paths:
            pb.setAdditionalSearchPath(str(p), physicsClientId=self.cid)
        flags = pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
        self.body = pb.loadURDF(str(self.robot.urdf_path), useFixedBase=True, flags=flags,
                                physicsClientId=self.cid)
        names = {pb.getJointInfo(self.body, i, physicsClientId=self.cid)[1].decode(): i
                 for i in range(pb.getNumJoints(self.body, physicsClientId=self.cid))}
        links = {pb.getJointInfo(self.body, i, physicsClientId=self.cid)[12].decode(): i
                 for i in range(pb.getNumJoints(self.body, physicsClientId=self.cid))}
        self.joints = [names[n] for n in self.robot.joint_names]
        self.tool = links["tool0"]
        self.mounted = {-1, links["base_link"], links["shoulder_link"], links["base"]}
        table = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[2, 2, 0.05],
                                        physicsClientId=self.cid)
        self.table = pb.createMultiBody(0, table, basePosition=[0, 0, -0.05],
                                        physicsClientId=self.cid)
        size = np.array(config.board.size) / 2
        board = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=size.tolist(),
                                        physicsClientId=self.cid)
        self.board = pb.createMultiBody(0, board, basePosition=[9, 9, 0],
                                        physicsClientId=self.cid)
        self.T_tip_flange = np.linalg.inv(fork_on_flange())

    def _set(self, q: np.ndarray) -> None:
        for j, v in zip(self.joints, q, strict=True):
            pb.resetJointState(self.body, j, float(v), physicsClientId=self.cid)

    def _collides(self) -> bool:
        pb.performCollisionDetection(physicsClientId=self.cid)
        for c in pb.getContactPoints(bodyA=self.body, physicsClientId=self.cid):
            if c[8] >= 0:  # near miss inside the contact margin
                continue
            if c[2] == self.table and c[3] in self.mounted:
                continue  # the base stands on the table
            return True
        return False

    def cell(self, times: np.ndarray, T_tip: np.ndarray, xy: np.ndarray) -> float:
        """Minimal cost over the rotations at one cell (inf when none works)."""
        food = np.array([xy[0], xy[1], self.config.board.size[2] + self.config.food_height])
        pb.resetBasePositionAndOrientation(self.board, [xy[0], xy[1],
                                                        self.config.board.size[2] / 2],
                                           [0, 0, 0, 1], physicsClientId=self.cid)
        angles = 2 * np.pi * np.arange(self.config.rotations) / self.config.rotations
        best = np.inf
        for path in place(T_tip, food, angles) @ self.T_tip_flange:
            q_prev, qs, ok = self.robot.home.copy(), [], True
            for T in path:
                pos, quat = matrix_to_pose(T)
                self._set(q_prev)
                q = np.array(pb.calculateInverseKinematics(
                    self.body, self.tool, pos.tolist(), wxyz_to_xyzw(quat).tolist(),
                    maxNumIterations=100, residualThreshold=1e-6,
                    physicsClientId=self.cid)[:6])
                self._set(q)
                got = pb.getLinkState(self.body, self.tool, computeForwardKinematics=True,
                                      physicsClientId=self.cid)[4]
                if (np.linalg.norm(np.array(got) - pos) > 1e-3 or not self.robot.within_limits(q)
                        or (np.max(np.abs(q - q_prev)) > self.config.max_joint_step and qs)):
                    ok = False
                    break
                if self._collides():
                    ok = False
                    break
                qs.append(q)
                q_prev = q
            if ok:
                best = min(best, float(np.sum(np.linalg.norm(np.diff(qs, axis=0), axis=1))))
        return best


def run(resolution: float, baseline_cells: int, workers: int) -> dict:
    poses = fork_pickup(n=100)
    config = TransferConfig(rotations=16)
    t0 = time.perf_counter()
    maps = compute_maps("ur5", poses, extent=1.6, resolution=resolution, config=config,
                        workers=workers, progress=False)
    ours_s = time.perf_counter() - t0
    cells = maps.xs.size * maps.ys.size
    naive = NaivePyBullet(config)
    X, Y = np.meshgrid(maps.xs, maps.ys)
    pick = np.linspace(0, cells - 1, baseline_cells).astype(int)
    T_tip = poses.matrices()
    t0 = time.perf_counter()
    naive_costs = [naive.cell(poses.times, T_tip, np.array([X.flat[k], Y.flat[k]]))
                   for k in pick]
    naive_per_cell = (time.perf_counter() - t0) / baseline_cells
    ours_per_cell = ours_s / cells
    stats = maps.stats()
    ours_costs = maps.cost_with.flat[pick]
    return {
        "benchmark": "workspace", "cells": cells, "rotations": config.rotations,
        "waypoints": poses.n, "resolution": resolution, "workers": workers,
        "ours_s": ours_s, "ours_ms_per_cell": ours_per_cell * 1e3,
        "baseline_cells": baseline_cells, "baseline_ms_per_cell": naive_per_cell * 1e3,
        "baseline_full_grid_s_estimate": naive_per_cell * cells,
        "ratio": naive_per_cell / ours_per_cell, "goal_s": GOAL_S, "met": ours_s <= GOAL_S,
        "feasible_cells_ours_on_sample": int(np.isfinite(ours_costs).sum()),
        "feasible_cells_baseline_on_sample": int(np.isfinite(naive_costs).sum()),
        "maps": stats,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--resolution", type=float, default=0.02)
    parser.add_argument("--baseline-cells", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    r = run(args.resolution, args.baseline_cells, args.workers)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"UR5 workspace maps: {r['cells']} cells, {r['rotations']} rotations, "
          f"{r['waypoints']} waypoints, {r['workers']} workers")
    print(f"{'method':<34} {'ms/cell':>9} {'full grid s':>12}")
    print(f"{'ours (closed form + coal, sorted)':<34} {r['ours_ms_per_cell']:>9.2f} "
          f"{r['ours_s']:>12.1f}")
    print(f"{'naive (PyBullet IK + collisions)':<34} {r['baseline_ms_per_cell']:>9.1f} "
          f"{r['baseline_full_grid_s_estimate']:>12.0f}  (estimated from "
          f"{r['baseline_cells']} cells)")
    print(f"ratio {r['ratio']:.0f}x; feasible on the sample: ours "
          f"{r['feasible_cells_ours_on_sample']}, naive {r['feasible_cells_baseline_on_sample']}")
    print(f"goal: both maps <= {GOAL_S:g} s: {'met' if r['met'] else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
