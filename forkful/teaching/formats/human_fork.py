"""Instrumented-fork recordings of people eating (Bhattacharjee et al. 2018, the food
manipulation dataset the thesis's scoop came from, §3.1.3).

A CSV with a header row: ``Time(s)``, forces and torques (``F_x(N)``…, ``T_x(Nm)``…),
the fork's position (``P_x(m)``, ``P_y(m)``, ``P_z(m)``) and orientation (``O_x(rad)``,
``O_y(rad)``, ``O_z(rad)``), and their velocities. Forkful reads the time, position and
orientation: the fork tip's poses in the motion-capture frame, +z up. The orientation
columns are taken as extrinsic x-y-z Euler angles; the dataset does not say which
convention it uses, and only rotations relative to the first sample are used when the
motion is placed on an arm (:mod:`forkful.transfer.pose_demonstration`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from forkful.errors import TrajectoryFormatError
from forkful.robots.transforms import xyzw_to_wxyz
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import Source

FORMAT = "human_fork"
#: The columns read, in this order; the file may hold others (forces, velocities).
COLUMNS = ("Time(s)", "P_x(m)", "P_y(m)", "P_z(m)", "O_x(rad)", "O_y(rad)", "O_z(rad)")
#: The frame its poses are in: not a robot's, so they must be placed on one.
FRAME = "human_fork"


def is_human_fork(header: list[str]) -> bool:
    """Whether a CSV header row is the instrumented fork's."""
    cells = {c.strip() for c in header}
    return all(c in cells for c in COLUMNS)


def from_table(header: list[str], table: np.ndarray, name: str = "",
               source: Source | str = Source.UPLOAD) -> PoseTrajectory:
    """The fork's poses from the CSV's ``header`` and its numeric rows ``table``."""
    head = [c.strip() for c in header]
    missing = [c for c in COLUMNS if c not in head]
    if missing:
        raise TrajectoryFormatError(
            f"a human_fork CSV needs the columns {', '.join(COLUMNS)}; missing "
            f"{', '.join(missing)}")
    data = table[:, [head.index(c) for c in COLUMNS]]
    if not np.all(np.isfinite(data)):
        raise TrajectoryFormatError("a human_fork CSV's time, position and orientation "
                                    "cells must be finite numbers")
    quaternions = xyzw_to_wxyz(Rotation.from_euler("xyz", data[:, 4:7]).as_quat())
    return PoseTrajectory(times=data[:, 0], positions=data[:, 1:4], quaternions=quaternions,
                          frame=FRAME, source=Source(source), name=name)


def window(poses: PoseTrajectory, start: float | None = None, end: float | None = None
           ) -> PoseTrajectory:
    """The part of ``poses`` from ``start`` to ``end`` [s, from its first sample], its
    times from 0 again (the thesis truncated one scoop out of a longer recording)."""
    t = np.asarray(poses.times, dtype=float) - float(poses.times[0])
    lo, hi = start or 0.0, np.inf if end is None else end
    keep = (t >= lo) & (t <= hi)
    if keep.sum() < 2:
        raise TrajectoryFormatError(f"fewer than 2 samples between {lo:g} and {hi:g} s; the "
                                    f"recording lasts {t[-1]:.2f} s")
    return PoseTrajectory(times=t[keep] - t[keep][0], positions=poses.positions[keep],
                          quaternions=poses.quaternions[keep], frame=poses.frame,
                          source=poses.source, name=poses.name)
