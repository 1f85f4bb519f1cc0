"""Teaching: trajectories, their costs, the exact PSPS smoothing step and the δ search.

Plain functions and small classes over numpy arrays: no I/O beyond the explicit file
loaders in :mod:`forkful.teaching.formats.trajectory_io`, no database.
"""

from forkful.teaching.costs import path_length, roughness, weighted_rms_distance
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.psps import PSPS, DeltaSearch, Proposal, propose
from forkful.teaching.smoothing import smooth_to_distance, smoothing_spline
from forkful.teaching.trajectory import Source, Trajectory

__all__ = [
    "PSPS",
    "DeltaSearch",
    "PoseTrajectory",
    "Proposal",
    "Source",
    "Trajectory",
    "path_length",
    "propose",
    "roughness",
    "smooth_to_distance",
    "smoothing_spline",
    "weighted_rms_distance",
]
