"""Forkful: teach assistive-feeding and food-plating robot arms by demonstration.

One import package with three parts, each a folder of the repository mapped into it:

- :mod:`forkful.robots` (``robots/``): models, kinematics, the PyBullet world, the robot
  interface, the drivers and the safety layer;
- :mod:`forkful.server` (``server/``): trajectories and the PSPS engine
  (:mod:`forkful.server.teaching`), perception, transfer, feeding, the REST API and the CLI;
- :mod:`forkful.web` (``web/``): the viser studio and the tablet page.

The names below are the library's public face. They load on first use (PEP 562), so
``import forkful`` stays cheap for the command line and worker processes; everything else
is importable by its full path.

    >>> from forkful import load_robot, load_trajectory, PSPS
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

try:
    __version__ = version("forkful")
except PackageNotFoundError:  # a bare checkout on sys.path, not installed
    __version__ = "0+unknown"

# public name -> the module that defines it
_EXPORTS: dict[str, str] = {
    # robots
    "ForkfulError": "forkful.robots.errors",
    "RobotModel": "forkful.robots.models.robot_model",
    "load_robot": "forkful.robots.models.registry",
    "robot_names": "forkful.robots.models.registry",
    # teaching (thesis chapter 4)
    "Trajectory": "forkful.server.teaching.trajectory",
    "PoseTrajectory": "forkful.server.teaching.pose_trajectory",
    "PSPS": "forkful.server.teaching.psps",
    "DeltaSearch": "forkful.server.teaching.psps",
    "Proposal": "forkful.server.teaching.psps",
    "load_trajectory": "forkful.server.teaching.trajectory_io",
    "parse_trajectory": "forkful.server.teaching.trajectory_io",
    "save_trajectory": "forkful.server.teaching.trajectory_io",
    # perception (chapter 2)
    "ColorSegmenter": "forkful.server.perception.segmentation",
    "read_image": "forkful.server.perception.segmentation",
    "PinholeCamera": "forkful.server.perception.camera",
    "locate_on_table": "forkful.server.perception.camera",
    "SpoonChecker": "forkful.server.perception.spoon_check",
    "ProxyClassLearner": "forkful.server.perception.proxy_classes",
    "HeadTracker": "forkful.server.perception.registration",
    "make_head_model": "forkful.server.perception.registration",
    # transfer to another arm (chapter 5)
    "Transfer": "forkful.server.teaching.retarget",
    "TransferConfig": "forkful.server.teaching.retarget",
    "compute_maps": "forkful.server.teaching.workspace",
}

__all__ = [  # the public face: exactly the keys of _EXPORTS, and the version
    "PSPS",
    "ColorSegmenter",
    "DeltaSearch",
    "ForkfulError",
    "HeadTracker",
    "PinholeCamera",
    "PoseTrajectory",
    "Proposal",
    "ProxyClassLearner",
    "RobotModel",
    "SpoonChecker",
    "Trajectory",
    "Transfer",
    "TransferConfig",
    "__version__",
    "compute_maps",
    "load_robot",
    "load_trajectory",
    "locate_on_table",
    "make_head_model",
    "parse_trajectory",
    "read_image",
    "robot_names",
    "save_trajectory",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'forkful' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})


if TYPE_CHECKING:  # what type checkers and IDEs see; nothing here runs
    from forkful.robots.errors import ForkfulError
    from forkful.robots.models.registry import load_robot, robot_names
    from forkful.robots.models.robot_model import RobotModel
    from forkful.server.perception.camera import PinholeCamera, locate_on_table
    from forkful.server.perception.proxy_classes import ProxyClassLearner
    from forkful.server.perception.registration import HeadTracker, make_head_model
    from forkful.server.perception.segmentation import ColorSegmenter, read_image
    from forkful.server.perception.spoon_check import SpoonChecker
    from forkful.server.teaching.pose_trajectory import PoseTrajectory
    from forkful.server.teaching.psps import PSPS, DeltaSearch, Proposal
    from forkful.server.teaching.retarget import Transfer, TransferConfig
    from forkful.server.teaching.trajectory import Trajectory
    from forkful.server.teaching.trajectory_io import (
        load_trajectory,
        parse_trajectory,
        save_trajectory,
    )
    from forkful.server.teaching.workspace import compute_maps
