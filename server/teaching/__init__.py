"""Teaching: trajectories, their costs, the exact PSPS smoothing step and the δ search.

Plain functions and small classes over numpy arrays: no I/O beyond the explicit file
loaders in :mod:`forkful.server.teaching.trajectory_io`, no database.
"""

from forkful.server.teaching.costs import path_length, roughness, weighted_rms_distance
from forkful.server.teaching.pose_trajectory import PoseTrajectory
from forkful.server.teaching.psps import PSPS, DeltaSearch, Proposal, propose
from forkful.server.teaching.smoothing import smooth_to_distance, smoothing_spline
from forkful.server.teaching.trajectory import Source, Trajectory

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
