"""The seeded sample skill: the built-in scoop stroke, for arms nobody has taught yet.

:func:`sample_scoop` is the stroke of :func:`forkful.robots.simulation.food.scoop_stroke`
with the spoon pitching from -0.35 to +0.35 rad as it drags (over 2 s), a pose skill
whose task frame is the centre of the robot's plate in its teaching scene. It is
seeded as each robot's "scoop" skill, version 1 (origin ``sample``), so feeding works
before anything is taught; teaching a scoop and promoting it replaces it.

:func:`sample_pickup` is the generated caprese pickup of thesis Fig. 5.1
(:func:`forkful.teaching.worlds.synthetic.fork_pickup`), seeded as the Niryo One's
"pickup" skill: the plating task picks every slice with it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from forkful.robots.simulation.food import scoop_stroke
from forkful.robots.simulation.layouts import LAYOUTS, layout_for
from forkful.robots.transforms import pose_to_matrix, xyzw_to_wxyz
from forkful.skills.roles import PICKUP_ROBOT
from forkful.skills.skill_motion import SkillMotion
from forkful.teaching.task_frame import TaskFrame
from forkful.teaching.worlds.synthetic import fork_pickup

SAMPLE_THICKNESS = 0.05  # [m] the stroke starts this far above the food, plus 1 cm


def plate_frame(robot: str) -> TaskFrame:
    """The centre of the plate's top in ``robot``'s teaching scene (its first bowl when it
    has no plate), level."""
    layout = layout_for(robot)
    plate = next((o for o in layout.objects if o.kind == "plate"), layout.objects[0])
    return TaskFrame.at(plate.xy[0], plate.xy[1], layout.table_z + plate.height)


def sample_scoop(robot: str) -> SkillMotion:
    stroke = scoop_stroke(top=SAMPLE_THICKNESS + 0.01)
    times = np.linspace(0.0, 2.0, len(stroke))
    pitch = np.linspace(-0.35, 0.35, len(stroke))
    quats = xyzw_to_wxyz(Rotation.from_rotvec(np.outer(pitch, [0, 1, 0])).as_quat())
    return SkillMotion(robot, plate_frame(robot), times, pose_to_matrix(stroke, quats),
                       None, "scoop stroke (built-in sample)")


def sample_pickup() -> SkillMotion:
    """The generated pickup as a Niryo One pose skill, its task frame the pick point."""
    poses = fork_pickup(name="fork pickup (built-in sample)")
    return SkillMotion(robot=PICKUP_ROBOT, frame=TaskFrame.at(0.25, 0.0, 0.0),
                       times=poses.times, tool=poses.matrices(), name=poses.name)


def sample_robots() -> list[str]:
    """The robots with a teaching scene, which get the sample scoop."""
    return sorted(LAYOUTS)
