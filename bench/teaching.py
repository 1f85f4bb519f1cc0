"""Study: Algorithm 1 against the noise-tolerant δ search, with teachers who err.

    python bench/teaching.py [--json] [--seeds 200] [--plot OUT.png]

The 2D rice-serving world (thesis §4.3.1) and its automatic teacher, whose answers are
flipped with probability 0, 5, 10 and 20 % (a caretaker's wrong tap), and a stochastic
teacher whose success probability falls smoothly with δ past the true limit
(p = 1 / (1 + exp((δ − δ*) / (0.05 δ*)))), the stochastic success function of §4.1).
Each runs ``--seeds`` seeded runs, at label budgets 6, 10 and 15, with no failure
intervals (the δ search alone is compared). Per case:

- ``kept_success_rate``: how often the kept trajectory really succeeds (the noiseless
  teacher);
- ``median_roughness_ratio``: the kept trajectory's roughness ÷ the best achievable
  (the proposal at the true limit δ*, found by 40 noiseless bisection steps); the
  demonstration itself when nothing is kept;
- ``median_labels``: labels used (the robust search may stop early on its evidence);
- ``median_final_delta_ratio``: the kept δ ÷ δ*.

Both searches propose with the same exact smoothing step, so only the next δ and the
kept proposal differ.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from forkful.server.teaching.costs import default_weights
from forkful.server.teaching.psps import PSPS, DeltaSearch, propose
from forkful.server.teaching.rice_world import RiceTeacher, demonstration
from forkful.server.teaching.robust_search import RobustDeltaSearch

DELTA0 = 5.0  # [px]
BUDGETS = (6, 10, 15)
FLIPS = (0.0, 0.05, 0.1, 0.2)


def true_limit(demo, teacher: RiceTeacher) -> tuple[float, float]:
    """δ* and the roughness there, by noiseless bisection (works below, fails above)."""
    weights = default_weights(demo.n)
    lo, hi = 0.0, DELTA0
    while teacher.judge(propose(demo, hi, weights).trajectory).success:
        lo, hi = hi, 2 * hi
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if teacher.judge(propose(demo, mid, weights).trajectory).success \
            else (lo, mid)
    return lo, propose(demo, lo, weights).cost


def run_one(demo, truth: RiceTeacher, kind: str, budget: int, answer) -> dict[str, float]:
    search = (RobustDeltaSearch(DELTA0, label_error=0.1) if kind == "robust"
              else DeltaSearch(DELTA0))
    run = PSPS(demo, DELTA0, search=search)
    for _ in range(budget):
        p = run.current()
        run.label(answer(p))
        if search.converged:
            break
    kept = run.best
    return {"labels": search.iteration,
            "cost": kept.cost if kept else run.demo_cost,
            "success": bool(truth.judge(kept.trajectory).success) if kept else True,
            "delta": kept.delta if kept else 0.0}


def study(seeds: int) -> dict[str, object]:
    demo, truth = demonstration(), RiceTeacher()
    d_star, best_cost = true_limit(demo, truth)
    out: dict[str, object] = {"true_limit_px": d_star, "best_roughness": best_cost}
    cases = {f"{f:g}": ("flip", f) for f in FLIPS} | {"stochastic": ("stochastic", 0.0)}
    results: dict[str, dict] = {}
    for name, (kind, rate) in cases.items():
        results[name] = {}
        for budget in BUDGETS:
            for algo in ("algorithm1", "robust"):
                rows = []
                for seed in range(seeds):
                    rng = np.random.default_rng(seed)

                    def answer(p, rng=rng, kind=kind, rate=rate) -> bool:
                        if kind == "flip":
                            ok = truth.judge(p.trajectory).success
                            return (not ok) if rng.random() < rate else ok
                        prob = 1.0 / (1.0 + np.exp((p.delta - d_star) / (0.05 * d_star)))
                        return bool(rng.random() < prob)

                    rows.append(run_one(demo, truth, algo, budget, answer))
                results[name].setdefault(str(budget), {})[algo] = {
                    "kept_success_rate": float(np.mean([r["success"] for r in rows])),
                    "median_roughness_ratio": statistics.median(r["cost"] / best_cost
                                                                for r in rows),
                    "median_labels": statistics.median(r["labels"] for r in rows),
                    "median_final_delta_ratio": statistics.median(r["delta"] / d_star
                                                                  for r in rows)}
    out["flip_rates"] = {k: v["10"] for k, v in results.items()}  # the shape
    out["by_budget"] = results
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seeds", type=int, default=200)
    args = parser.parse_args()
    out = study(args.seeds)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"true limit δ* = {out['true_limit_px']:.3f} px; {args.seeds} seeds per row")
    print(f"{'teacher':<11} {'labels':>6}  {'search':<10} {'kept works':>10} "
          f"{'rough/best':>10} {'labels used':>11} {'δ/δ*':>6}")
    for name, budgets in out["by_budget"].items():  # type: ignore[union-attr]
        for budget, algos in budgets.items():
            for algo, r in algos.items():
                print(f"{name:<11} {budget:>6}  {algo:<10} {r['kept_success_rate']:>10.0%} "
                      f"{r['median_roughness_ratio']:>10.3g} {r['median_labels']:>11g} "
                      f"{r['median_final_delta_ratio']:>6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
