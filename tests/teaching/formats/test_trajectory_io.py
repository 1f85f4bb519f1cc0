from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.errors import TrajectoryError, TrajectoryFormatError
from forkful.robots import load_robot
from forkful.teaching.formats.trajectory_io import (
    dump_trajectory,
    load_trajectory,
    parse_trajectory,
    save_trajectory,
)
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import Source, Trajectory
from forkful.teaching.worlds.synthetic import kinesthetic_demo


@pytest.mark.parametrize("ext", [".json", ".csv", ".txt"])
def test_joint_roundtrip(tmp_path: Path, ext: str) -> None:
    demo = kinesthetic_demo(n=50, robot="pepper_left_arm", seed=1)
    path = save_trajectory(demo, tmp_path / f"demo{ext}")
    kwargs = {"robot": "pepper_left_arm"} if ext == ".txt" else {}
    back = load_trajectory(path, **kwargs)
    assert isinstance(back, Trajectory)
    np.testing.assert_array_equal(back.times, demo.times)
    np.testing.assert_array_equal(back.positions, demo.positions)  # repr() is lossless
    assert back.names == demo.names


@pytest.mark.parametrize("fmt", ["json", "csv", "text"])
def test_pose_roundtrip(fmt: str) -> None:
    quats = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0.5, 0.5, 0.5, 0.5], [0, 0, 0, 1.0]])
    pose = PoseTrajectory(np.arange(4.0), np.arange(12.0).reshape(4, 3), quats)
    text = dump_trajectory(pose, fmt)
    back = parse_trajectory(text, fmt, kind="pose")
    assert isinstance(back, PoseTrajectory)
    np.testing.assert_allclose(back.quaternions, quats)
    np.testing.assert_allclose(back.positions, pose.positions)


def test_text_pose_is_xyzw_in_the_file() -> None:
    text = "\n".join(f"{i}, 0, 0, 0, 0, 0, 0, 1" for i in range(4))  # identity, xyzw
    pose = parse_trajectory(text, "text", kind="pose")
    np.testing.assert_allclose(pose.quaternions, np.tile([1, 0, 0, 0], (4, 1)))


@pytest.mark.parametrize(
    ("text", "fmt", "message"),
    [
        ("0,1,2\n1,2\n2,3,4\n3,4,5\n", "text", "line 2: 2 columns where the first row has 3"),
        ("0,1\n1,x\n2,3\n3,4\n", "text", "line 2: not a number"),
        ("", "text", "no samples"),
        ("t,a\n0,1\n1,2\n2,nan\n3,4\n", "csv", r"positions\[2\]\[0\] is nan"),
        ("time,a,b\n0,1\n1,2\n2,3\n3,4\n", "csv", "line 2: 2 columns where the header has 3"),
        ("a,b\n0,1\n", "csv", "first header cell must be the time column"),
        ("{not json", "json", "invalid JSON"),
        ("[1, 2]", "json", "must be a JSON object"),
        ('{"times": [0, 1, 2, 3]}', "json", "missing positions"),
        ("0,1\n1,2\n2,3\n", "text", "at least 4 samples"),
        ("0,1\n1,2\n1,3\n2,4\n", "text", "strictly increasing"),
        ("0,1\n", "yaml", "choose one of: json, csv, text"),
    ],
)
def test_bad_files_raise_clear_errors(text: str, fmt: str, message: str) -> None:
    with pytest.raises(TrajectoryError, match=message):
        parse_trajectory(text, fmt)


def test_bad_pose_rows_and_arms() -> None:
    six = "\n".join(f"{i},0,0,0,0,0,1" for i in range(4))
    with pytest.raises(TrajectoryFormatError, match="8 numbers"):
        parse_trajectory(six, "text", kind="pose")
    two_arm = "\n".join(f"{i}" + ",0,0,0,0,0,0,1" * 2 for i in range(4))
    with pytest.raises(TrajectoryFormatError, match="pass arm=0 or arm=1"):
        parse_trajectory(two_arm, "text", kind="pose")
    with pytest.raises(TrajectoryFormatError, match=r"choose arm in 0\.\.1"):
        parse_trajectory(two_arm, "text", kind="pose", arm=2)
    assert parse_trajectory(two_arm, "text", kind="pose", arm=1).n == 4


def test_non_utf8_and_unknown_extension(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryFormatError, match="not UTF-8"):
        parse_trajectory(b"\xff\xfe\x00", "text")
    with pytest.raises(TrajectoryFormatError, match=r"\.json, \.csv, \.txt"):
        load_trajectory(tmp_path / "demo.xlsx")
    with pytest.raises(TrajectoryFormatError, match="cannot read"):
        load_trajectory(tmp_path / "missing.csv")


def test_text_accepts_spaces_comments_and_names_from_robot() -> None:
    text = "# t q...\n" + "\n".join(f"{i} 0 0 0 0 0" for i in range(5))
    traj = parse_trajectory(text, "text", robot="pepper_left_arm", source="kinesthetic")
    assert traj.names[0] == "LShoulderPitch" and traj.source is Source.KINESTHETIC


def test_loads_every_shared_recording(shared_data: Path) -> None:
    folder = shared_data / "demonstrations"
    joints = {"scoop_yogurt.txt", "deposit_yogurt.txt", "wash_spoon.txt"}
    for path in sorted((folder / "niryo_one").glob("*.txt")):
        if path.name in joints:
            traj = load_trajectory(path, robot="niryo_one", source="kinesthetic")
            assert traj.dof == 6 and traj.n > 80
            assert load_robot("niryo_one").within_limits(traj.positions[0], tol=1e-6)
        else:
            arm = 0 if "tomato" in path.name else None
            pose = load_trajectory(path, kind="pose", arm=arm)
            assert isinstance(pose, PoseTrajectory) and pose.n > 80
    ur5 = load_trajectory(folder / "ur5" / "ur5_translated_pose_data.txt", kind="pose")
    assert ur5.n == 385
