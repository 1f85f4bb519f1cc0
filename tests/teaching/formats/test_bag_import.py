"""Demonstrations from ROS 1 bags, ROS 2 bags (sqlite3 and MCAP) and MCAP files, written
here with rosbags' own writers from the thesis's real recordings."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bag_writer import KINDS, write_bag

from forkful.errors import TrajectoryFormatError
from forkful.teaching.formats.bag_import import (
    bag_topics,
    import_joint_states,
    import_poses,
    parse_joint_map,
)
from forkful.teaching.formats.trajectory_io import load_trajectory

FORKFUL = Path(sys.executable).with_name("forkful")


@pytest.fixture
def scoop(shared_data: Path):
    d = shared_data / "demonstrations/niryo_one"
    return (load_trajectory(d / "scoop_yogurt.txt", robot="niryo_one"),
            load_trajectory(d / "scoop_yogurt_poses.txt", kind="pose"))


@pytest.mark.parametrize("kind", KINDS)
def test_every_bag_kind_gives_back_the_real_recording(kind: str, scoop, tmp_path: Path) -> None:
    joints, poses = scoop
    # The recording's times are Unix times (1.54e9 s), as a real /joint_states has.
    absolute = joints
    assert absolute.times[0] > 1.5e9
    bag = write_bag(kind, tmp_path, joints=absolute, poses=poses)
    topics = {t.name: (t.msgtype, t.count) for t in bag_topics(bag)}
    assert topics["/joint_states"] == ("sensor_msgs/msg/JointState", joints.n)
    got = import_joint_states(bag, "niryo_one")
    assert got.robot == "niryo_one" and got.names == joints.names and got.n == joints.n
    np.testing.assert_allclose(got.positions, joints.positions, atol=1e-9)
    np.testing.assert_allclose(got.times, absolute.times - absolute.times[0], atol=1e-6)
    assert got.meta["time_origin"] == pytest.approx(absolute.times[0], abs=1e-6)
    stamped = import_poses(bag, "/tool_pose")
    np.testing.assert_allclose(stamped.positions, poses.positions, atol=1e-9)
    np.testing.assert_allclose(stamped.quaternions, poses.quaternions, atol=1e-9)
    tf = import_poses(bag, "/tf", frame="fork_tip", parent="base_link")
    np.testing.assert_allclose(tf.positions, poses.positions, atol=1e-9)


def test_names_are_mapped_reordered_windowed_and_decimated(scoop, tmp_path: Path) -> None:
    joints, _ = scoop
    order = [5, 0, 4, 1, 3, 2]  # the bag lists the joints in another order, other names
    renamed = [f"arm_{i + 1}" for i in order]
    shuffled = joints.replace(positions=joints.positions[:, order])
    bag = write_bag("ros2_sqlite3", tmp_path, joints=shuffled, names=renamed)
    mapping = parse_joint_map(",".join(f"arm_{i + 1}=joint_{i + 1}" for i in range(6)))
    got = import_joint_states(bag, "niryo_one", joint_map=mapping, start=1.0, end=3.0,
                              decimate=2)
    keep = np.flatnonzero((joints.times - joints.times[0] >= 1.0 - 1e-9)
                          & (joints.times - joints.times[0] <= 3.0 + 1e-9))[::2]
    np.testing.assert_allclose(got.positions, joints.positions[keep], atol=1e-9)
    with pytest.raises(TrajectoryFormatError, match="joint_1, joint_2"):
        import_joint_states(bag, "niryo_one")  # arm_* are not the robot's names


def test_bad_bags_say_what_is_wrong(scoop, tmp_path: Path) -> None:
    joints, _ = scoop
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all")
    with pytest.raises(TrajectoryFormatError, match="not a ROS bag or MCAP"):
        bag_topics(junk)
    bag = write_bag("ros1", tmp_path, joints=joints, topic="/arm/joint_states")
    with pytest.raises(TrajectoryFormatError, match=r"no topic '/joint_states'.*/arm/joint_st"):
        import_joint_states(bag, "niryo_one")
    with pytest.raises(TrajectoryFormatError, match="reads geometry_msgs/msg/PoseStamped"):
        import_poses(bag, "/arm/joint_states")
    with pytest.raises(TrajectoryFormatError, match="joint_1"):
        import_joint_states(bag, "ur5", topic="/arm/joint_states")  # UR5 names
    with pytest.raises(TrajectoryFormatError, match="needs 4"):
        import_joint_states(bag, "niryo_one", topic="/arm/joint_states", start=1e4)
    with pytest.raises(TrajectoryFormatError, match="BAG_NAME=ROBOT_NAME"):
        parse_joint_map("joint_1")


def test_the_cli_lists_imports_and_stores(scoop, tmp_path: Path) -> None:
    joints, _ = scoop
    bag = write_bag("ros2_mcap", tmp_path, joints=joints)
    listed = subprocess.run([str(FORKFUL), "import", str(bag), "--list", "--json"],
                            capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0, listed.stderr
    assert json.loads(listed.stdout) == [{"topic": "/joint_states",
                                          "type": "sensor_msgs/msg/JointState",
                                          "messages": joints.n}]
    out = tmp_path / "scoop.json"
    wrote = subprocess.run([str(FORKFUL), "import", str(bag), "--robot", "niryo_one",
                            "--out", str(out), "--json"], capture_output=True, text=True,
                           timeout=120)
    assert wrote.returncode == 0, wrote.stderr
    np.testing.assert_allclose(load_trajectory(out).positions, joints.positions, atol=1e-9)
    stored = subprocess.run([str(FORKFUL), "import", str(bag), "--robot", "niryo_one",
                             "--kinesthetic", "--data-dir", str(tmp_path / "data"), "--json"],
                            capture_output=True, text=True, timeout=120)
    assert stored.returncode == 0, stored.stderr
    assert json.loads(stored.stdout)["samples"] == joints.n
    bad = subprocess.run([str(FORKFUL), "import", str(bag), "--robot", "niryo_one",
                          "--topic", "/nope"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "no topic '/nope'" in bad.stderr
