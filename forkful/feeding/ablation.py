"""The food-acquisition ablation of thesis §3.2.2, in simulation.

Four conditions, 2 × 2: re-scoop feedback on or off, and scooping at a fixed place or
at a uniformly random one in a 6 cm × 3 cm rectangle. Each runs ``trials`` trials of
``bites`` bites on a fresh plate of simulated food (:mod:`forkful.robots.simulation.food`).

One bite goes like this. Scoop at the location, which costs 32 cm of spoon-tip
travel. With feedback, look at the spoon (the simulated camera and the real spoon
check). If there is not enough food, scoop again, at most ``max_rescoops`` times, at
a new random place or at the fixed one. Then deliver to the mouth and come back,
49 cm each way, as the thesis counted. The results are grams per bite, grams per
metre of tip travel, and a paired t-test of feedback against none (randomised
location, bites paired by trial and number, as in the thesis).

Nothing in here knows which condition should win. The findings come from the plate
physics: rice keeps its holes and nuts settle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from forkful.feeding.spoon_camera import SpoonCamera, tuned_checker
from forkful.perception.spoon_check import SpoonChecker
from forkful.robots.simulation.food import FoodParams, Plate, Spoon, food, scoop_stroke

SCOOP_M = 0.32  # [m] spoon-tip travel of one scooping motion (thesis)
TO_MOUTH_M = 0.49  # [m] from the plate to the mouth, each way (thesis)
RECTANGLE = (0.06, 0.03)  # [m] random scoop locations: x × y, centred on the plate
CONDITIONS = ("random+feedback", "random", "fixed+feedback", "fixed")


@dataclass(frozen=True)
class AblationConfig:
    bites: int = 20
    trials: int = 3
    required_grams: float = 3.5  # [g] "enough food" for one bite
    max_rescoops: int = 2
    seed: int = 0
    position_jitter: float = 0.002  # [m] spoon placement spread (robot and food)
    depth_jitter: float = 0.0015  # [m] spread of the spoon's depth
    thickness: float = 0.05  # [m] depth of the food on the plate at the start
    spoon: Spoon = field(default_factory=Spoon)


@dataclass
class Trial:
    """Per bite: grams delivered, and cumulative tip travel [m] after it."""

    grams: list[float] = field(default_factory=list)
    distance: list[float] = field(default_factory=list)
    scoops: int = 0


def run_trial(params: FoodParams, random_location: bool, feedback: bool, trial: int,
              config: AblationConfig, checker: SpoonChecker) -> Trial:
    """One trial: a fresh plate, ``config.bites`` bites."""
    seed = config.seed * 1000 + trial
    plate = Plate(params, thickness=config.thickness, rng=np.random.default_rng(seed))
    locations = np.random.default_rng(seed + 1)  # the same places with and without feedback
    jitter = np.random.default_rng(seed + 2)
    camera = SpoonCamera(params.name if params.name in ("rice", "nuts") else "rice",
                         np.random.default_rng(seed + 3))
    stroke = scoop_stroke(top=config.thickness + 0.01)
    out, travelled = Trial(), 0.0

    def scoop(on_spoon: float) -> float:
        nonlocal travelled
        centre = (locations.uniform(-0.5, 0.5, 2) * RECTANGLE if random_location
                  else np.zeros(2))
        path = stroke + np.r_[centre + jitter.normal(0, config.position_jitter, 2),
                              jitter.normal(0, config.depth_jitter)]
        travelled += SCOOP_M
        out.scoops += 1
        return plate.scoop(path, config.spoon, on_spoon)

    for _ in range(config.bites):
        held = scoop(0.0)
        if feedback:
            for _ in range(config.max_rescoops):
                if checker.has_enough(camera.image(held)):
                    break
                held += scoop(held)
        travelled += 2 * TO_MOUTH_M
        out.grams.append(held)
        out.distance.append(travelled)
    return out


def run_food(name: str, config: AblationConfig, progress: Callable[[str], None] | None = None,
             **food_changes: float) -> dict:
    """Every condition and trial for one food; figures and the trials themselves."""
    params = food(name, **food_changes)
    checker = tuned_checker(name, config.required_grams, seed=config.seed)
    trials: dict[str, list[Trial]] = {}
    for condition in CONDITIONS:
        random_location, feedback = condition.startswith("random"), "feedback" in condition
        trials[condition] = []
        for k in range(config.trials):
            trials[condition].append(run_trial(params, random_location, feedback, k, config,
                                               checker))
            if progress:
                progress(f"{name} {condition} trial {k + 1}")
    result: dict = {}
    for condition, runs in trials.items():
        grams = np.concatenate([r.grams for r in runs])
        metres = sum(r.distance[-1] for r in runs)
        result[condition] = {"grams_per_bite": float(grams.mean()),
                             "grams_per_meter": float(grams.sum() / metres),
                             "scoops_per_bite": float(sum(r.scoops for r in runs) / grams.size)}
    with_fb = np.concatenate([r.grams for r in trials["random+feedback"]])
    without = np.concatenate([r.grams for r in trials["random"]])
    result["p_feedback"] = float(stats.ttest_rel(with_fb, without).pvalue)
    result["randomization_gain"] = float(
        (result["random+feedback"]["grams_per_meter"] + result["random"]["grams_per_meter"])
        / (result["fixed+feedback"]["grams_per_meter"] + result["fixed"]["grams_per_meter"]))
    result["_trials"] = trials
    return result


def run_ablation(foods: list[str], config: AblationConfig,
                 progress: Callable[[str], None] | None = None) -> dict:
    """``{food: {condition: {grams_per_bite, grams_per_meter}, "p_feedback": p}}``."""
    return {name: run_food(name, config, progress) for name in foods}


def public(results: dict) -> dict:
    """The results without the per-trial data (what ``--json`` prints)."""
    return {name: {k: v for k, v in r.items() if not k.startswith("_")}
            for name, r in results.items()}


def plot(results: dict, path: str) -> None:
    """Grams fed against spoon-tip distance, like thesis Fig. 3.4."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 4.5), squeeze=False)
    for ax, (name, r) in zip(axes[0], results.items(), strict=True):
        for condition in CONDITIONS:
            color = "tab:green" if "feedback" in condition else "tab:red"
            style = "-" if condition.startswith("random") else ":"
            for k, trial in enumerate(r["_trials"][condition]):
                ax.plot(np.r_[0, trial.distance], np.r_[0, np.cumsum(trial.grams)], style,
                        color=color, lw=1.6, alpha=0.85,
                        label=condition if k == 0 else None)
        ax.set_title(f"{name}: p(feedback vs none, random) = {r['p_feedback']:.1e}")
        ax.set_xlabel("spoon-tip distance [m]")
        ax.set_ylabel("food fed [g]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
