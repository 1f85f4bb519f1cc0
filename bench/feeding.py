"""Benchmark: the pose tracker's step rate, and the whole food-acquisition ablation.

    python bench/feeding.py [--json] [--cycles 5000]

- Tracker: cycles per second while the tool chases a moving target (a mouth swaying
  at 0.2 Hz), per robot. Each cycle is one Pinocchio Jacobian and pose, the damped
  least-squares solve, the joint-limit handling and the FK check of the step.
  Goal ≥ 1000 cycles/s. The baseline, in the same run, is a straightforward step:
  ``RobotModel.fk`` plus ``RobotModel.jacobian`` (two kinematics passes) and
  ``numpy.linalg.pinv`` (an SVD), no limit handling. The ratio is ours / baseline.
- Ablation: the wall time of ``forkful ablation``'s default run (rice and nuts, 2 × 2
  conditions, 3 trials, 20 bites), and the time per simulated scoop.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from forkful.feeding.ablation import AblationConfig, run_ablation
from forkful.feeding.feeding_loop import READY_POSES
from forkful.robots.control.pose_tracker import PoseTracker, TrackerConfig
from forkful.robots.models.registry import load_robot
from forkful.robots.models.robot_model import RobotModel

GOAL_HZ = 1000.0
ROBOTS = ("ur5", "niryo_one", "kinova_mico")
READY = {name: np.array(q) for name, q in READY_POSES.items()}  # not the singular candles


def _targets(model: RobotModel, q0: np.ndarray, cycles: int) -> list[np.ndarray]:
    T0 = model.fk(q0)
    out = []
    for k in range(cycles):
        T = T0.copy()
        T[1, 3] += 0.04 * np.sin(2 * np.pi * 0.2 * k / 500.0)
        T[2, 3] += 0.02 * np.cos(2 * np.pi * 0.2 * k / 500.0)
        out.append(T)
    return out


def _naive_step(model: RobotModel, q: np.ndarray, T_target: np.ndarray, step: float
                ) -> np.ndarray:
    T = model.fk(q)
    J = model.jacobian(q)
    dp = T_target[:3, 3] - T[:3, 3]
    n = np.linalg.norm(dp)
    if n > step:
        dp *= step / n
    dr = pin.log3(T_target[:3, :3] @ T[:3, :3].T)
    return q + np.linalg.pinv(J) @ np.concatenate([dp, dr])


def tracker_rates(name: str, cycles: int) -> dict:
    model = load_robot(name)
    q0 = READY.get(name, model.home)
    targets = _targets(model, q0, cycles)
    # Tolerances of zero: every cycle solves (a "reached" cycle would skip the work).
    tracker = PoseTracker(model, TrackerConfig(translation_step=0.003, position_tolerance=0.0,
                                               rotation_tolerance=0.0))
    q, start, errors, statuses = q0.copy(), time.perf_counter(), [], []
    for T in targets:
        result = tracker.step(q, T)
        q = result.q
        errors.append(result.position_error)
        statuses.append(result.status)
    ours = cycles / (time.perf_counter() - start)
    q, start, outside = q0.copy(), time.perf_counter(), 0
    for T in targets:
        q = _naive_step(model, q, T, 0.003)
        outside += not model.within_limits(q)
    baseline = cycles / (time.perf_counter() - start)
    return {"robot": name, "cycles": cycles, "cycles_per_s": ours,
            "baseline_cycles_per_s": baseline, "ratio": ours / baseline,
            "ratio_to_goal": ours / GOAL_HZ, "baseline_cycles_outside_limits": outside,
            "tracking_error_mm_p95": float(np.percentile(errors[cycles // 5:], 95) * 1000),
            "cycles_solved": statuses.count("moving"),
            "goal_hz": GOAL_HZ, "met": ours >= GOAL_HZ}


def ablation_time() -> dict:
    config = AblationConfig()
    start = time.perf_counter()
    results = run_ablation(["rice", "nuts"], config)
    seconds = time.perf_counter() - start
    scoops = sum(trial.scoops for r in results.values() for runs in r["_trials"].values()
                 for trial in runs)
    return {"seconds": seconds, "scoops": scoops, "ms_per_scoop": 1000 * seconds / scoops,
            "bites": 2 * 4 * config.trials * config.bites}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--cycles", type=int, default=5000, help="tracker cycles per robot")
    args = parser.parse_args(argv)
    rates = [tracker_rates(name, args.cycles) for name in ROBOTS]
    ablation = ablation_time()
    met = all(r["met"] for r in rates)
    if args.json:
        print(json.dumps({"benchmark": "feeding", "goal_hz": GOAL_HZ, "met": met,
                          "tracker": rates, "ablation": ablation}, indent=2))
        return 0
    print(f"pose tracker, moving target, {args.cycles} cycles per robot")
    print(f"{'robot':<12} {'cycles/s':>10} {'x goal':>7} {'baseline/s':>11} {'ratio':>7} "
          f"{'err p95 mm':>11}")
    for r in rates:
        print(f"{r['robot']:<12} {r['cycles_per_s']:>10.0f} {r['ratio_to_goal']:>7.1f} "
              f"{r['baseline_cycles_per_s']:>11.0f} {r['ratio']:>7.2f} "
              f"{r['tracking_error_mm_p95']:>11.2f}")
    print(f"ablation (rice + nuts, 4 conditions x 3 trials x 20 bites = {ablation['bites']} "
          f"bites, {ablation['scoops']} scoops): {ablation['seconds']:.1f} s, "
          f"{ablation['ms_per_scoop']:.1f} ms a scoop")
    print(f"goal (tracker >= 1 kHz): {'met' if met else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
