"""A person's instrumented-fork CSV is read as fork poses: detected from its header,
cut to a part, and read the same by the upload's parser and the replay's loader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from forkful.errors import TrajectoryFormatError
from forkful.robots.control.trajectory_player import load_human_fork
from forkful.robots.transforms import wxyz_to_xyzw
from forkful.teaching.formats import human_fork
from forkful.teaching.formats.trajectory_io import load_trajectory, parse_trajectory
from forkful.teaching.pose_trajectory import PoseTrajectory


def _file(shared_data: Path) -> Path:
    return shared_data / "demonstrations" / "human_fork" / "subject11_potato_salad_1.csv"


def test_a_csv_with_the_forks_header_is_read_as_its_poses(shared_data: Path) -> None:
    detected = load_trajectory(_file(shared_data))  # format csv, from the extension
    named = load_trajectory(_file(shared_data), "human_fork")
    assert isinstance(detected, PoseTrajectory) and detected.frame == human_fork.FRAME
    assert isinstance(named, PoseTrajectory)
    assert np.array_equal(detected.positions, named.positions)
    assert detected.n == 836 and detected.times[-1] == pytest.approx(6.959, abs=1e-3)


def test_the_upload_parser_and_the_replay_loader_agree(shared_data: Path) -> None:
    poses = human_fork.window(load_trajectory(_file(shared_data)), 1.0, 3.2)
    recording = load_human_fork(_file(shared_data), start=1.0, end=3.2)
    assert np.allclose(poses.times, recording.times)
    assert np.allclose(poses.positions, recording.positions)
    rotations = Rotation.from_quat(wxyz_to_xyzw(np.asarray(poses.quaternions)))
    assert np.allclose((rotations * recording.rotations.inv()).magnitude(), 0.0, atol=1e-9)


def test_a_cut_keeps_its_part_and_says_when_nothing_is_left(shared_data: Path) -> None:
    poses = load_trajectory(_file(shared_data))
    assert isinstance(poses, PoseTrajectory)
    part = human_fork.window(poses, 1.0, 3.2)
    assert part.times[0] == 0.0 and part.times[-1] == pytest.approx(2.2, abs=0.01)
    with pytest.raises(TrajectoryFormatError, match=r"lasts 6\.96 s"):
        human_fork.window(poses, 8.0, 9.0)


def test_format_human_fork_names_the_columns_a_file_lacks() -> None:
    with pytest.raises(TrajectoryFormatError, match="instrumented fork's columns"):
        parse_trajectory(b"t,a,b\n0,1,2\n0.1,1,2\n", "human_fork")
    with pytest.raises(TrajectoryFormatError, match="finite"):
        parse_trajectory(b"Time(s),P_x(m),P_y(m),P_z(m),O_x(rad),O_y(rad),O_z(rad)\n"
                         b"0,0,0,0,0,0,0\n0.1,nan,0,0,0,0,0\n", "csv")
