"""Benchmark: one exact PSPS δ-step against make_smoothing_spline + brentq on log λ.

    python bench/smoothing.py [--json] [--repeats N]

Cases (the issue's): a 5-joint, 2000-sample kinesthetic-style trajectory, and the 2D
544-point rice-serving demonstration. For each, both methods solve the same problem
(least roughness with weighted RMS distance = δ, endpoints weighted ×100) in the same
run; the table shows median times, their ratio, and the largest difference between
the two curves. Goal: ratio ≥ 30 with the curves within 1e-6.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.interpolate import make_smoothing_spline
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from forkful.teaching.costs import default_weights, weighted_rms_distance
from forkful.teaching.smoothing import smooth_to_distance
from forkful.teaching.worlds.rice_world import demonstration as rice_demonstration
from forkful.teaching.worlds.synthetic import kinesthetic_demo

GOAL_RATIO = 30.0
GOAL_CURVE = 1e-6


def baseline_step(t: np.ndarray, y: np.ndarray, w: np.ndarray, delta: float) -> np.ndarray:
    """The reference: brentq on log λ, each evaluation a full make_smoothing_spline fit."""
    n = t.size

    def gap(log_lam: float) -> float:
        fit = make_smoothing_spline(t, y, w=w, lam=float(np.exp(log_lam)), axis=0)
        return weighted_rms_distance(fit(t), y, w) - delta

    log_lam = brentq(gap, np.log(1e-14), np.log(1e8), xtol=1e-12, rtol=1e-14)
    assert n == y.shape[0]
    return make_smoothing_spline(t, y, w=w, lam=float(np.exp(log_lam)), axis=0)(t)


def median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cases() -> list[tuple[str, np.ndarray, np.ndarray, float]]:
    joint = kinesthetic_demo(n=2000, dof=5, rate_hz=100.0, seed=0)
    rice = rice_demonstration()
    return [
        ("5 joints x 2000 samples", joint.times, np.array(joint.positions), 0.05),
        ("2D rice path, 544 points", rice.times, np.array(rice.positions), 10.0),
    ]


def run(repeats: int) -> list[dict[str, float | str | int]]:
    rows = []
    for label, t, y, delta in cases():
        w = default_weights(t.size)
        ours = smooth_to_distance(t, y, w, delta)
        ref = baseline_step(t, y, w, delta)
        t_ours = median_time(lambda t=t, y=y, w=w, d=delta: smooth_to_distance(t, y, w, d),
                             repeats)
        t_ref = median_time(lambda t=t, y=y, w=w, d=delta: baseline_step(t, y, w, d),
                            max(3, repeats // 10))
        rows.append({
            "case": label,
            "n": int(t.size),
            "dof": int(y.shape[1]),
            "delta": delta,
            "exact_ms": t_ours * 1e3,
            "baseline_ms": t_ref * 1e3,
            "ratio": t_ref / t_ours,
            "newton_iterations": ours.iterations,
            "distance_rel_error": abs(ours.distance - delta) / delta,
            "max_curve_difference": float(np.max(np.abs(ours.values - ref))),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--repeats", type=int, default=50, help="timed runs of the exact step")
    args = parser.parse_args(argv)
    rows = run(args.repeats)
    ok = all(r["ratio"] >= GOAL_RATIO and r["max_curve_difference"] <= GOAL_CURVE for r in rows)
    if args.json:
        print(json.dumps({"benchmark": "smoothing", "goal_ratio": GOAL_RATIO,
                          "goal_curve": GOAL_CURVE, "met": ok, "cases": rows}, indent=2))
        return 0
    head = (f"{'case':<26} {'exact ms':>9} {'baseline ms':>12} {'ratio':>7} {'iters':>6} "
            f"{'|d-δ|/δ':>9} {'max |Δcurve|':>13}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['case']:<26} {r['exact_ms']:>9.3f} {r['baseline_ms']:>12.2f} "
              f"{r['ratio']:>6.1f}x {r['newton_iterations']:>6} {r['distance_rel_error']:>9.1e} "
              f"{r['max_curve_difference']:>13.1e}")
    print(f"goal: ratio >= {GOAL_RATIO:g}x with curves within {GOAL_CURVE:g}: "
          f"{'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
