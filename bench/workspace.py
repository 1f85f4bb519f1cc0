"""Benchmark: both workspace maps (Figs. 5.5-5.6) of one arm, against a slow method.

    python bench/workspace.py [--robot ur5] [--json] [--resolution 0.02] [--runs 3]
                              [--baseline-cells 24] [--reference-cells 16]

Ours: ``forkful.transfer.workspace.compute_maps`` over the arm's reachable
square (1.6 m for the UR5, as in the thesis) at 2 cm, 16 rotations, 2 worker
processes; the UR5 with closed-form IK for every branch, the other arms with compiled
damped least squares carried from cell to cell; collision checks (coal) in cost order.

Baseline, in the same run, on an even subsample of cells, scaled to the grid for the
ratio. UR5: PyBullet's numerical IK (``calculateInverseKinematics``, seeded from the
last waypoint) and a PyBullet collision check at every waypoint of every rotation.
Other arms: the per-cell method this replaced, Pinocchio's DLS from 8 random seeds at
every rotation (:class:`~forkful.transfer.workspace_reference.ReferenceMap`).

Reference check: on ``--reference-cells`` cells, Pinocchio's DLS from 64 random seeds;
a cell it finds feasible must be feasible in our map.

Goals (issue 33): the median run <= 15 s on the UR5 and <= 30 s on the MICO; every run
of every arm <= 60 s; and no cell the reference finds feasible missed.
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
from forkful.robots.models.utensils import fork_on_flange
from forkful.robots.transforms import matrix_to_pose, wxyz_to_xyzw
from forkful.teaching.formats.trajectory_io import load_trajectory
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.worlds.synthetic import fork_pickup
from forkful.transfer.retarget import Transfer, TransferConfig, place
from forkful.transfer.workspace import compute_maps, reachable_extent
from forkful.transfer.workspace_reference import ReferenceMap, sample_cells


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


#: Issue 33's goals [s]: the median of the runs for these arms, and every run of every arm.
GOALS_S = {"ur5": 15.0, "kinova_mico": 30.0}
EVERY_ARM_S = 60.0
DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "demonstrations"


def pickup_for(robot: str) -> tuple[PoseTrajectory, str]:
    """The pickup to map: the generated fork pickup, except on the Niryo One, whose
    spoon-tipped wrist cannot hold prongs vertical low over the table (the reference
    finds no cell either): there, its own recorded fork pickup when the data is here."""
    recorded = DATA / "niryo_one" / "acquire_tomato.txt"
    if robot.startswith("niryo") and recorded.is_file():
        poses = load_trajectory(recorded, kind="pose", arm=1)
        return poses, "acquire_tomato.txt, arm 1 (real)"
    return fork_pickup(n=100), "generated fork pickup, 100 waypoints"


def run(robot: str, resolution: float, baseline_cells: int, reference_cells: int,
        workers: int, runs: int) -> dict:
    poses, pickup = pickup_for(robot)
    config = TransferConfig(rotations=16)
    transfer = Transfer(robot, config)
    extent = 1.6 if robot == "ur5" else reachable_extent(transfer)
    # Compiled code is cached on disk (numba): the first map after an install compiles
    # it, in each worker. A one-row map first keeps that out of the timed runs.
    t0 = time.perf_counter()
    compute_maps(robot, poses, extent=2 * resolution, resolution=resolution, config=config,
                 workers=workers, progress=False)
    warmup_s = time.perf_counter() - t0
    seconds, maps = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        maps = compute_maps(robot, poses, extent=extent, resolution=resolution, config=config,
                            workers=workers, progress=False)
        seconds.append(time.perf_counter() - t0)
    assert maps is not None
    ours_s = float(np.median(seconds))
    cells = maps.xs.size * maps.ys.size
    X, Y = np.meshgrid(maps.xs, maps.ys)
    T_tip = poses.matrices()
    if robot == "ur5":
        naive = NaivePyBullet(config)
        pick = np.linspace(0, cells - 1, baseline_cells).astype(int)
        t0 = time.perf_counter()
        naive_costs = [naive.cell(poses.times, T_tip, np.array([X.flat[k], Y.flat[k]]))
                       for k in pick]
        baseline = "PyBullet IK + PyBullet collisions at every waypoint"
    else:
        old = ReferenceMap(transfer, seeds=config.dls_seeds)
        pick = np.array(sample_cells(maps, baseline_cells, extent / 2,
                                      np.random.default_rng(2)))
        t0 = time.perf_counter()
        naive_costs = [old.cell(poses, np.array([X.flat[k], Y.flat[k]])).cost_with
                       for k in pick]
        naive_costs = [np.inf if c is None else c for c in naive_costs]
        baseline = f"Pinocchio DLS, {config.dls_seeds} random seeds a cell (before)"
    naive_per_cell = (time.perf_counter() - t0) / max(1, len(pick))
    reference = ReferenceMap(transfer, seeds=64)
    checked = sample_cells(maps, reference_cells, extent / 2, np.random.default_rng(3))
    missed = []
    for k in checked:
        ref = reference.cell(poses, np.array([X.flat[k], Y.flat[k]]))
        ours_with, ours_without = maps.cost_with.flat[k], maps.cost_without.flat[k]
        if (ref.cost_with is not None and not np.isfinite(ours_with)) or (
                ref.cost_without is not None and not np.isfinite(ours_without)):
            missed.append(list(ref.xy))
    ours_per_cell = ours_s / cells
    stats = maps.stats()
    goal = GOALS_S.get(robot, EVERY_ARM_S)
    ours_costs = maps.cost_with.flat[pick]
    return {
        "benchmark": "workspace", "robot": robot, "pickup": pickup, "extent_m": extent,
        "cells": cells, "rotations": config.rotations, "waypoints": poses.n,
        "resolution": resolution, "workers": workers,
        "ours_s": ours_s, "runs": seconds, "warmup_s": warmup_s,
        "ours_ms_per_cell": ours_per_cell * 1e3,
        "baseline": baseline, "baseline_cells": len(pick),
        "baseline_ms_per_cell": naive_per_cell * 1e3,
        "baseline_full_grid_s_estimate": naive_per_cell * cells,
        "ratio": naive_per_cell / ours_per_cell, "goal_s": goal, "goal_ratio": ours_s / goal,
        "every_run_goal_s": EVERY_ARM_S,
        "met": bool(ours_s <= goal and max(seconds) <= EVERY_ARM_S and not missed),
        "feasible_cells_ours_on_sample": int(np.isfinite(ours_costs).sum()),
        "feasible_cells_baseline_on_sample": int(np.isfinite(naive_costs).sum()),
        "reference": {"cells": len(checked), "seeds": 64, "missed": missed},
        "maps": stats,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="ur5", help="the arm to map (ur5)")
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--resolution", type=float, default=0.02)
    parser.add_argument("--runs", type=int, default=3, help="maps timed (3)")
    parser.add_argument("--baseline-cells", type=int, default=24)
    parser.add_argument("--reference-cells", type=int, default=16)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    r = run(args.robot, args.resolution, args.baseline_cells, args.reference_cells,
            args.workers, max(1, args.runs))
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    runs = ", ".join(f"{s:.1f}" for s in r["runs"])
    print(f"{r['robot']} workspace maps: {r['cells']} cells ({r['extent_m']:g} m square), "
          f"{r['rotations']} rotations, {r['pickup']}, {r['workers']} workers")
    print(f"{'method':<44} {'ms/cell':>9} {'full grid s':>12}")
    print(f"{'ours':<44} {r['ours_ms_per_cell']:>9.2f} {r['ours_s']:>12.1f}  (runs {runs})")
    print(f"{r['baseline'][:44]:<44} {r['baseline_ms_per_cell']:>9.1f} "
          f"{r['baseline_full_grid_s_estimate']:>12.0f}  (estimated from "
          f"{r['baseline_cells']} cells)")
    print(f"ratio {r['ratio']:.0f}x; feasible on the sample: ours "
          f"{r['feasible_cells_ours_on_sample']}, baseline "
          f"{r['feasible_cells_baseline_on_sample']}")
    m = r["maps"]
    print(f"feasible area: {m['with_rotation']['feasible_area_m2']:.3f} m² with rotation, "
          f"{m['without_rotation']['feasible_area_m2']:.3f} m² as recorded")
    ref = r["reference"]
    print(f"reference (64 random seeds) on {ref['cells']} cells: "
          f"{len(ref['missed'])} feasible cells the map missed")
    print(f"goal: both maps <= {r['goal_s']:g} s (median), every run <= "
          f"{r['every_run_goal_s']:g} s, none the reference finds missed: "
          f"{'met' if r['met'] else 'NOT met'} (median / goal {r['goal_ratio']:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
