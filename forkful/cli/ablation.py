"""``forkful ablation``: the re-scoop feedback x scoop location study, simulated (Fig. 3.4).

    forkful ablation [--food rice|nuts|both] [--bites 20] [--trials 3] [--json] [--plot OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from forkful.errors import ForkfulError


def _ablation(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from forkful.feeding.ablation import (
        CONDITIONS,
        AblationConfig,
        plot,
        public,
        run_ablation,
    )

    foods = ["rice", "nuts"] if args.food == "both" else [args.food]
    if args.bites < 2 or args.trials < 1:
        raise ForkfulError("--bites must be >= 2 (a t-test needs pairs) and --trials >= 1")
    config = AblationConfig(bites=args.bites, trials=args.trials, seed=args.seed)
    bar = tqdm(total=len(foods) * len(CONDITIONS) * args.trials, desc="ablation",
               unit="trial", file=sys.stderr, leave=False, disable=args.quiet)
    results = run_ablation(foods, config, progress=lambda _what: bar.update())
    bar.close()
    if args.plot:
        plot(results, args.plot)
    figures = public(results)
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print(f"food-acquisition ablation: {args.bites} bites x {args.trials} trials per "
          f"condition (32 cm a scoop, 49 cm each way to the mouth)")
    print(f"{'food':<6} {'condition':<17} {'g/bite':>7} {'g/m':>6} {'scoops/bite':>12}")
    for food_name, r in figures.items():
        for condition in CONDITIONS:
            c = r[condition]
            print(f"{food_name:<6} {condition:<17} {c['grams_per_bite']:>7.2f} "
                  f"{c['grams_per_meter']:>6.2f} {c['scoops_per_bite']:>12.2f}")
        print(f"{food_name:<6} paired t-test, feedback vs none (random): p = "
              f"{r['p_feedback']:.2g}; random / fixed location, g/m: "
              f"{r['randomization_gain']:.2f}x")
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def add_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    ab = sub.add_parser("ablation",
                        help="the re-scoop feedback x scoop location study, simulated (Fig. 3.4)")
    ab.add_argument("--food", default="both", choices=["rice", "nuts", "both"],
                    help="which food to scoop (both)")
    ab.add_argument("--bites", type=int, default=20, help="bites per trial (20)")
    ab.add_argument("--trials", type=int, default=3, help="trials per condition (3)")
    ab.add_argument("--seed", type=int, default=0, help="random seed (0)")
    ab.add_argument("--json", action="store_true", help="print JSON")
    ab.add_argument("--plot", default=None, help="write the grams-against-distance PNG here")
    ab.add_argument("--quiet", action="store_true", help="no progress bar")
    ab.set_defaults(func=_ablation)
