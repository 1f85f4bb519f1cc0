"""Where the teaching scene's table, bowls and plates stand for each robot model (for
Pepper, the rice container and the target bowl of thesis section 4.3.3).

Plain data, so the API, the studio and the simulation share one layout without loading
PyBullet; :mod:`forkful.robots.simulation.scene` builds it in a PyBullet world.
Positions are in the robot's base frame [m], +z up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from forkful.errors import ForkfulError


@dataclass(frozen=True)
class SceneObject:
    """A bowl (radius, height) or a plate (radius, height) standing on the table."""

    name: str
    kind: str  # "bowl" | "plate"
    xy: tuple[float, float]  # [m]
    radius: float  # [m]
    height: float  # [m]
    color: tuple[float, float, float] = (0.9, 0.9, 0.92)


@dataclass(frozen=True)
class SceneLayout:
    """A table whose top is at ``table_z`` [m] in the base frame, and what stands on it."""

    table_z: float
    table_size: tuple[float, float] = (1.6, 1.6)  # [m], centred under the base
    objects: tuple[SceneObject, ...] = field(default_factory=tuple)


_NIRYO_ONE = SceneLayout(0.0, (0.9, 0.9), (
    SceneObject("bowl", "bowl", (0.22, -0.13), 0.05, 0.045, (0.95, 0.95, 0.97)),
    SceneObject("plate", "plate", (0.22, 0.14), 0.08, 0.012)))

LAYOUTS: dict[str, SceneLayout] = {
    "ur5": SceneLayout(0.0, (1.8, 1.8), (
        SceneObject("bowl", "bowl", (0.45, -0.25), 0.08, 0.06, (0.95, 0.95, 0.97)),
        SceneObject("plate", "plate", (0.45, 0.25), 0.12, 0.015))),
    "niryo_one": _NIRYO_ONE,
    "niryo_one_v2": _NIRYO_ONE,  # the same arm's second version, on the same table
    "kinova_mico": SceneLayout(0.0, (1.4, 1.4), (
        SceneObject("bowl", "bowl", (0.40, -0.25), 0.07, 0.055, (0.95, 0.95, 0.97)),
        SceneObject("plate", "plate", (0.40, 0.25), 0.11, 0.015))),
    # Pepper's arm is rooted at its torso; the table stands in front of the robot, 11 cm
    # under the torso frame, and both bowls lie within the left hand's short reach
    # (x < 0.3 m): the blue rice container beside the hip, the target bowl further out.
    "pepper_left_arm": SceneLayout(-0.11, (0.8, 1.2), (
        SceneObject("rice container", "bowl", (0.095, 0.235), 0.085, 0.035,
                    (0.25, 0.45, 0.9)),
        SceneObject("target bowl", "bowl", (0.093, 0.40), 0.06, 0.05, (0.95, 0.95, 0.97)))),
}


def layout_for(model: str) -> SceneLayout:
    """The layout of ``model``'s scene; the error names the models that have one."""
    if model not in LAYOUTS:
        raise ForkfulError(f"no scene for {model!r}; scenes exist for {', '.join(LAYOUTS)}")
    return LAYOUTS[model]
