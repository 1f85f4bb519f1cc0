"""The robots Forkful knows, by name: ``load_robot("ur5")``.

| name | model | source |
|---|---|---|
| ``ur5`` | Universal Robots UR5 (CB3) | example-robot-data's ``ur5_robot.urdf`` (meshes) |
| ``niryo_one`` | the thesis's custom Niryo One (v1) with its spoon | written here |
| ``niryo_one_v2`` | Niryo One, v2 description | written here |
| ``kinova_mico`` | Kinova MICO m1n6s200 (not the Jaco2 example-robot-data ships) | written here |
| ``pepper_left_arm`` | Pepper's left arm from the torso | qibullet's ``pepper.urdf`` |
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from importlib.metadata import PackageNotFoundError, distribution
from math import pi
from pathlib import Path
from typing import Any

import pinocchio as pin

from forkful.errors import RobotModelError, UnknownRobotError
from forkful.robots.models import niryo_one
from forkful.robots.models.robot_model import RobotModel, RobotSpec
from forkful.robots.models.utensils import SKILL_UTENSIL
from forkful.robots.models.utensils import utensil as utensil_of

URDF_DIR = Path(__file__).with_name("urdf")


def example_robot_data_share() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots/...``."""
    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError as exc:  # pragma: no cover - declared dependency
        raise RobotModelError("example-robot-data is not installed; it provides the UR5") from exc
    for f in dist.files or []:
        if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
            return Path(dist.locate_file(f)).parents[4]
    raise RobotModelError("example-robot-data is installed without ur5_robot.urdf")


def _specs() -> dict[str, RobotSpec]:
    share_lazy = None

    def ur5_path() -> Path:
        nonlocal share_lazy
        share_lazy = share_lazy or example_robot_data_share()
        return share_lazy / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"

    return {
        "ur5": RobotSpec(
            name="ur5",
            description="Universal Robots UR5 (CB3), example-robot-data's model with meshes",
            urdf_path=ur5_path(),
            tool_frame="tool0",
            home=(0.0, -pi / 2, pi / 2, -pi / 2, -pi / 2, 0.0),
            # UR's default joint acceleration for movej is 1.4 rad/s^2.
            acceleration_limits=(1.4,) * 6,
            mesh_search_paths=(ur5_path().parents[4],),
        ),
        "niryo_one": RobotSpec(
            name="niryo_one",
            description="Niryo One as built for the thesis (v1 geometry), spoon tip as tool",
            urdf_path=URDF_DIR / "niryo_one.urdf",
            tool_frame="spoon_link",
            home=(0.0,) * 6,
            acceleration_limits=niryo_one.ACCELERATION_LIMITS,
        ),
        "niryo_one_v2": RobotSpec(
            name="niryo_one_v2",
            description="Niryo One, v2 description",
            urdf_path=URDF_DIR / "niryo_one_v2.urdf",
            tool_frame="tool_link",
            home=(0.0,) * 6,
            acceleration_limits=niryo_one.ACCELERATION_LIMITS,
        ),
        "kinova_mico": RobotSpec(
            name="kinova_mico",
            description="Kinova MICO m1n6s200 (6 DOF, 60-degree wrist)",
            urdf_path=URDF_DIR / "kinova_mico.urdf",
            tool_frame="end_effector",
            home=(0.0, pi, pi, 0.0, 0.0, 0.0),
            # No vendor figure in the reference; assumed 1 rad/s^2 (slow, near a person).
            acceleration_limits=(1.0,) * 6,
        ),
        "pepper_left_arm": RobotSpec(
            name="pepper_left_arm",
            description="SoftBank Pepper, left arm from the torso, hand frame as tool",
            urdf_path=URDF_DIR / "pepper_left_arm.urdf",
            tool_frame="l_hand",
            home=(1.2, 0.3, -1.2, -0.6, 0.0),
            # No vendor figure in the reference; assumed 2 rad/s^2.
            acceleration_limits=(2.0,) * 5,
        ),
    }


@cache
def robot_specs() -> dict[str, RobotSpec]:
    """Every known robot's spec, by name."""
    return _specs()


def robot_names() -> list[str]:
    """The valid robot names, sorted."""
    return sorted(robot_specs())


def robot_spec(name: str) -> RobotSpec:
    """The spec of ``name``; :class:`UnknownRobotError` names the valid choices."""
    specs = robot_specs()
    if name not in specs:
        raise UnknownRobotError(name, sorted(specs))
    return specs[name]


@cache
def _pin_model(name: str) -> pin.Model:
    path = robot_spec(name).urdf_path
    if not path.is_file():
        raise RobotModelError(f"{name}: URDF not found at {path}")
    return pin.buildModelFromUrdf(str(path))


@cache
def _utensil_model(name: str, utensil: str) -> tuple[Any, str]:
    """A copy of ``name``'s model with a frame ``UTENSIL_tip`` at the tip of its
    ``utensil`` on the tool frame, and that frame's name (the tool frame itself when it
    is the tip already)."""
    spec = robot_spec(name)
    T = utensil_of(name, utensil)
    base = _pin_model(name)
    if T is None:
        return base, spec.tool_frame
    P: Any = pin  # a compiled module without type stubs (see pyproject's pyright note)
    model = P.Model(base)
    tool_id = model.getFrameId(spec.tool_frame)
    tool = model.frames[tool_id]
    frame = f"{utensil}_tip"
    model.addFrame(P.Frame(frame, tool.parentJoint, tool_id,
                           tool.placement * P.SE3(T[:3, :3].copy(), T[:3, 3].copy()),
                           P.FrameType.OP_FRAME))
    return model, frame


def load_robot(name: str, utensil: str | None = None) -> RobotModel:
    """A fresh :class:`RobotModel` of ``name`` (its own Pinocchio data, shared model).

    ``utensil`` (``"spoon"`` or ``"fork"``, :mod:`forkful.robots.models.utensils`): the
    model's tool frame is that utensil's tip, so its ``fk`` is where the spoon is."""
    if utensil is None:
        return RobotModel(robot_spec(name), _pin_model(name))
    model, frame = _utensil_model(name, utensil)
    return RobotModel(replace(robot_spec(name), tool_frame=frame), model, utensil)


def skill_robot(name: str) -> RobotModel:
    """``name``'s model ending at the tip of the utensil its taught motions hold
    (``SKILL_UTENSIL``, the spoon): what a demonstration's, a proposal's and a skill's
    tool path is, and what feeding moves."""
    return load_robot(name, SKILL_UTENSIL)


@cache
def joint_names(name: str) -> tuple[str, ...]:
    """The joint names of ``name`` in model order (cached; for validating trajectories)."""
    return tuple(load_robot(name).joint_names)
