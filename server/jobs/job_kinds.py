"""What each kind of job does: its body's schema and a function from body to answer.

- ``workspace-map``: both maps of the generated fork pickup for one arm (thesis
  Figs. 5.5-5.6); the answer is the maps' grids and figures
  (:meth:`WorkspaceMaps.to_dict`), which the studio draws.
- ``transfer``: a skill moved to another arm by the rotation search (§5.3); the answer
  names the derived skill, which is in the store like any other.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel

from forkful.server.api.job_schemas import TransferJobCreate, WorkspaceMapCreate
from forkful.server.api.skill_schemas import SkillTransferCreate

if TYPE_CHECKING:
    from forkful.server.jobs.job_runner import JobContext

Answer = tuple[dict[str, Any], str]  # (result, closing message)


@dataclass(frozen=True)
class JobKind:
    schema: type[BaseModel]
    run: Callable[[Any, JobContext], Answer]


def workspace_map(body: WorkspaceMapCreate, context: JobContext) -> Answer:
    from forkful.robots.models.registry import load_robot
    from forkful.server.teaching.retarget import Transfer, TransferConfig
    from forkful.server.teaching.synthetic import fork_pickup
    from forkful.server.teaching.workspace import compute_maps, reachable_extent

    load_robot(body.robot)  # names the valid robots if unknown
    config = TransferConfig(rotations=body.rotations)
    context.progress(0.0, f"finding {body.robot}'s reach")
    extent = body.extent or (1.6 if body.robot == "ur5"
                             else reachable_extent(Transfer(body.robot, config)))
    maps = compute_maps(body.robot, fork_pickup(), extent=extent, resolution=body.resolution,
                        config=config, workers=min(2, os.cpu_count() or 1), progress=False,
                        on_row=lambda done, total: context.progress(
                            done / total, f"row {done} of {total}"))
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


KINDS: dict[str, JobKind] = {
    "workspace-map": JobKind(WorkspaceMapCreate, workspace_map),
    "transfer": JobKind(TransferJobCreate, transfer),
}
