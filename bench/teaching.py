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

``robust`` assumes a label-error rate of 0.1; ``estimated`` estimates it from the answers.

Both searches propose with the same exact smoothing step, so only the next δ and the
kept proposal differ.

**Several demonstrations** (``multi_demo``): per seed, ``MULTI_COUNT`` demonstrations of
the 2D task by different "people" (free-space waypoints moved by 25 px, waypoint
times shifted, their own wobble), against each one alone. ``success_rate`` is over the
δ grid ``MULTI_DELTAS`` (the share of proposals at equal δ that succeed, and per δ in
``by_delta``); ``median_roughness`` is the kept trajectory's after Algorithm 1 with the
noiseless teacher and 10 labels; ``kept_success_rate`` how often that really succeeds.
``combined_unweighted`` is the combined reference with plain weights: what the
averaging alone does, without the spread.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from forkful.teaching.costs import default_weights
from forkful.teaching.multi_demo import combine
from forkful.teaching.psps import PSPS, DeltaSearch, propose
from forkful.teaching.robust_search import RobustDeltaSearch
from forkful.teaching.worlds.rice_world import RiceTeacher, demonstration

DELTA0 = 5.0  # [px]
BUDGETS = (6, 10, 15)
FLIPS = (0.0, 0.05, 0.1, 0.2)
MULTI_COUNT = 4  # demonstrations per seed
MULTI_DELTAS = (10.0, 15.0, 20.0, 25.0, 30.0)  # [px]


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
              else RobustDeltaSearch(DELTA0, label_error=None) if kind == "estimated"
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
            for algo in ("algorithm1", "robust", "estimated"):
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


def multi_demo(seeds: int, count: int = MULTI_COUNT) -> dict[str, dict[str, float]]:
    """Each of ``count`` demonstrations alone against their combination (see the module)."""
    truth = RiceTeacher()
    kinds = ("single", "combined", "combined_unweighted")
    rows: dict[str, dict[str, list]] = {k: {"ok": [], "cost": [], "kept": []} for k in kinds}
    for seed in range(seeds):
        demos = [demonstration(seed=1000 * seed + j, wander=25.0, warp=0.6)
                 for j in range(count)]
        combined = combine(demos).reference
        plain = replace(combined, meta={})
        for kind, refs in zip(kinds, (demos, [combined], [plain]), strict=True):
            for ref in refs:
                weights = PSPS(ref, DELTA0).weights()
                rows[kind]["ok"].append([truth.judge(propose(ref, d, weights).trajectory)
                                         .success for d in MULTI_DELTAS])
                run = PSPS(ref, DELTA0)
                for _ in range(10):
                    p = run.current()
                    run.label(truth.judge(p.trajectory).success)
                kept = run.best
                rows[kind]["cost"].append(kept.cost if kept else run.demo_cost)
                rows[kind]["kept"].append(truth.judge(kept.trajectory).success if kept
                                          else truth.judge(ref).success)
    return {k: {"success_rate": float(np.mean(r["ok"])),
                "by_delta": {f"{d:g}": float(v) for d, v in
                             zip(MULTI_DELTAS, np.mean(r["ok"], axis=0), strict=True)},
                "median_roughness": float(statistics.median(r["cost"])),
                "kept_success_rate": float(np.mean(r["kept"]))} for k, r in rows.items()}


def plot(out: dict, path: str) -> None:
    """Kept-works rate by teacher (10 labels), and success at equal δ by reference."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), dpi=110, constrained_layout=True)
    names = list(out["flip_rates"])
    x = np.arange(len(names))
    for k, (algo, colour) in enumerate((("algorithm1", "#b35806"), ("robust", "#1b7837"),
                                        ("estimated", "#4575b4"))):
        a.bar(x + (k - 1) * 0.28, [100 * out["flip_rates"][n][algo]["kept_success_rate"]
                                    for n in names], 0.28, label=algo, color=colour)
    a.set_xticks(x, [f"{float(n):.0%} flips" if n != "stochastic" else n for n in names])
    a.set_ylabel("kept trajectory really works [%]")
    a.set_title("δ search, 10 labels")
    a.set_ylim(0, 105)
    a.legend(loc="lower left")
    for kind, style in (("single", "o--"), ("combined", "s-"), ("combined_unweighted", "^:")):
        by = out["multi_demo"][kind]["by_delta"]
        b.plot([float(d) for d in by], [100 * v for v in by.values()], style, label=kind)
    b.set_xlabel("δ [px]")
    b.set_ylabel("proposals that work [%]")
    b.set_title(f"{MULTI_COUNT} demonstrations: alone or combined")
    b.legend()
    fig.savefig(path)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--plot", default=None, help="write the study's PNG here")
    args = parser.parse_args()
    out = study(args.seeds)
    out["multi_demo"] = multi_demo(args.seeds)
    if args.plot:
        plot(out, args.plot)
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
    multi = out["multi_demo"]
    print(f"\nseveral demonstrations ({MULTI_COUNT} per seed), at δ = "
          f"{', '.join(f'{d:g}' for d in MULTI_DELTAS)} px:")
    print(f"{'reference':<20} {'works at equal δ':>16} {'kept roughness':>15} {'kept works':>10}")
    for name, r in multi.items():  # type: ignore[union-attr]
        print(f"{name:<20} {r['success_rate']:>16.0%} {r['median_roughness']:>15.4g} "
              f"{r['kept_success_rate']:>10.0%}")
    single, both = multi["single"], multi["combined"]  # type: ignore[index]
    print(f"ratio combined/single: success {both['success_rate'] / single['success_rate']:.2f}, "
          f"roughness {both['median_roughness'] / single['median_roughness']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
