"""What each kind of job does: its body's schema and a function from body to answer.

- ``workspace-map``: both maps of the generated fork pickup for one arm (thesis
  Figs. 5.5-5.6); the answer is the maps' grids and figures
  (:meth:`WorkspaceMaps.to_dict`), which the studio draws.
- ``transfer``: a skill moved to another arm by the rotation search (§5.3); the answer
  names the derived skill, which is in the store like any other.
- ``ablation``: the food-acquisition ablation (§3.4), the figures ``forkful ablation
  --json`` prints.
- ``plating-evaluation``: the caprese plating task over seeded layouts (§5.5), the
  summary ``forkful plate --json`` prints, with each layout's outcome.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel

from forkful.server.schemas.jobs import (
    AblationCreate,
    PlatingEvaluationCreate,
    TransferJobCreate,
    WorkspaceMapCreate,
)
from forkful.server.schemas.skills import SkillTransferCreate

if TYPE_CHECKING:
    from forkful.server.jobs.job_runner import JobContext

Answer = tuple[dict[str, Any], str]  # (result, closing message)


@dataclass(frozen=True)
class JobKind:
    schema: type[BaseModel]
    run: Callable[[Any, JobContext], Answer]


def workspace_map(body: WorkspaceMapCreate, context: JobContext) -> Answer:
    from forkful.robots.models.registry import load_robot
    from forkful.robots.models.utensils import SKILL_UTENSIL
    from forkful.teaching.worlds.synthetic import fork_pickup
    from forkful.transfer.retarget import Transfer, TransferConfig
    from forkful.transfer.workspace import compute_maps, reachable_extent

    load_robot(body.robot)  # names the valid robots if unknown
    config = TransferConfig(rotations=body.rotations)
    context.progress(0.0, f"finding {body.robot}'s reach")
    extent = body.extent or (1.6 if body.robot == "ur5"
                             else reachable_extent(Transfer(body.robot, config)))
    if body.skill_id is None:  # the generated fork pickup, with each arm's fork
        poses, utensil = fork_pickup(), "fork"
    else:  # a skill's path is its spoon's tip: the mapped arm holds its own spoon
        poses, utensil = context.skills().tool_path(body.skill_id), SKILL_UTENSIL
    maps = compute_maps(body.robot, poses, extent=extent, resolution=body.resolution,
                        config=config, workers=min(2, os.cpu_count() or 1), progress=False,
                        on_row=lambda done, total: context.progress(
                            done / total, f"row {done} of {total}"), utensil=utensil)
    stats = maps.stats()
    return maps.to_dict(), (f"{stats['with_rotation']['feasible_area_m2']:.2f} m² feasible "
                            f"with rotation, {stats['without_rotation']['feasible_area_m2']:.2f}"
                            f" m² as recorded, {stats['seconds']:.0f} s")


def transfer(body: TransferJobCreate, context: JobContext) -> Answer:
    context.progress(0.0, f"moving skill {body.skill_id} to {body.robot}")
    request = SkillTransferCreate.model_validate(
        body.model_dump(include={"robot", "frame", "name"}, exclude_none=True))
    skill = context.skills().transfer(body.skill_id, request, context.token_id)
    return ({"skill_id": skill.id, "robot": skill.robot, "name": skill.name,
             "source_skill_id": skill.source_skill_id, "safety": skill.current.safety,
             "safety_reason": skill.current.safety_reason},
            f"skill {skill.id} made for {skill.robot}")


def ablation(body: AblationCreate, context: JobContext) -> Answer:
    from forkful.feeding.ablation import CONDITIONS, AblationConfig, public, run_ablation

    foods = ["rice", "nuts"] if body.food == "both" else [body.food]
    total, done = len(foods) * len(CONDITIONS) * body.trials, [0]

    def step(what: str) -> None:
        done[0] += 1
        context.progress(done[0] / total, f"trial {done[0]} of {total}: {what}")

    results = public(run_ablation(foods, AblationConfig(bites=body.bites, trials=body.trials,
                                                        seed=body.seed), progress=step))
    gains = ", ".join(f"{food} p = {r['p_feedback']:.2g}" for food, r in results.items())
    return results, f"feedback against none: {gains}"


def plating_evaluation(body: PlatingEvaluationCreate, context: JobContext) -> Answer:
    from forkful.plating.evaluation import evaluate
    from forkful.plating.layout import Pattern, PlatingLayout
    from forkful.plating.plating_config import PlatingConfig

    config = PlatingConfig(slices=body.slices, pattern=Pattern(kind=body.pattern),
                           seed=body.seed, rotation=body.rotation)
    config.pattern.places(PlatingLayout(), body.slices)  # a clear error before any run
    done = [0]

    def step(n: int) -> None:
        done[0] += n
        context.progress(done[0] / body.layouts, f"layout {done[0]} of {body.layouts}")

    result = evaluate(config, body.layouts, None, workers=min(2, os.cpu_count() or 1),
                      progress=step)
    return result, (f"{result['placed']} of {result['slices']} slices placed "
                    f"({result['success_rate']:.0%})")


KINDS: dict[str, JobKind] = {
    "workspace-map": JobKind(WorkspaceMapCreate, workspace_map),
    "transfer": JobKind(TransferJobCreate, transfer),
    "ablation": JobKind(AblationCreate, ablation),
    "plating-evaluation": JobKind(PlatingEvaluationCreate, plating_evaluation),
}
