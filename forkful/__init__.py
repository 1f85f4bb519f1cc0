"""Forkful: teach assistive-feeding and food-plating robot arms by demonstration.

The folder is the package: ``forkful/X/Y.py`` is ``forkful.X.Y``. Its rooms, lowest floor
first (docs/architecture.md; each imports only from the floors below it):

- :mod:`forkful.errors`, :mod:`forkful.processes`: the one error hierarchy, worker lifetime;
- :mod:`forkful.robots`: models, kinematics, the simulation, the robot interface, the
  drivers and the safety layer;
- :mod:`forkful.teaching` (chapter 4: trajectories, the PSPS engine, file formats, simulated
  worlds) and :mod:`forkful.perception` (chapter 2);
- :mod:`forkful.transfer` (chapter 5's rotation search and workspace maps);
- :mod:`forkful.skills`, :mod:`forkful.tasks`, then :mod:`forkful.feeding` and
  :mod:`forkful.plating`;
- :mod:`forkful.server`: the REST API, services, storage, events, jobs, auth and settings;
- :mod:`forkful.web`: the viser studio and the tablet page;
- :mod:`forkful.cli`: the ``forkful`` command.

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
    "ForkfulError": "forkful.errors",
    "RobotModel": "forkful.robots.models.robot_model",
    "load_robot": "forkful.robots.models.registry",
    "robot_names": "forkful.robots.models.registry",
    # teaching (thesis chapter 4)
    "Trajectory": "forkful.teaching.trajectory",
    "PoseTrajectory": "forkful.teaching.pose_trajectory",
    "PSPS": "forkful.teaching.psps",
    "DeltaSearch": "forkful.teaching.psps",
    "Proposal": "forkful.teaching.psps",
    "load_trajectory": "forkful.teaching.formats.trajectory_io",
    "parse_trajectory": "forkful.teaching.formats.trajectory_io",
    "save_trajectory": "forkful.teaching.formats.trajectory_io",
    # perception (chapter 2)
    "ColorSegmenter": "forkful.perception.segmentation",
    "read_image": "forkful.perception.segmentation",
    "PinholeCamera": "forkful.perception.camera",
    "locate_on_table": "forkful.perception.camera",
    "SpoonChecker": "forkful.perception.spoon_check",
    "ProxyClassLearner": "forkful.perception.proxy_classes",
    "HeadTracker": "forkful.perception.registration",
    "make_head_model": "forkful.perception.registration",
    # transfer to another arm (chapter 5)
    "Transfer": "forkful.transfer.retarget",
    "TransferConfig": "forkful.transfer.retarget",
    "compute_maps": "forkful.transfer.workspace",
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
    from forkful.errors import ForkfulError
    from forkful.perception.camera import PinholeCamera, locate_on_table
    from forkful.perception.proxy_classes import ProxyClassLearner
    from forkful.perception.registration import HeadTracker, make_head_model
    from forkful.perception.segmentation import ColorSegmenter, read_image
    from forkful.perception.spoon_check import SpoonChecker
    from forkful.robots.models.registry import load_robot, robot_names
    from forkful.robots.models.robot_model import RobotModel
    from forkful.teaching.formats.trajectory_io import (
        load_trajectory,
        parse_trajectory,
        save_trajectory,
    )
    from forkful.teaching.pose_trajectory import PoseTrajectory
    from forkful.teaching.psps import PSPS, DeltaSearch, Proposal
    from forkful.teaching.trajectory import Trajectory
    from forkful.transfer.retarget import Transfer, TransferConfig
    from forkful.transfer.workspace import compute_maps
