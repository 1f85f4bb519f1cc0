"""Bag and MCAP uploads through the REST API: list the topics, import, clear refusals."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
from bag_writer import write_bag, write_mcap_bomb
from server_process import family_peak_rss_mb

from forkful.teaching.formats.trajectory_io import load_trajectory


def _zip(folder: Path) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for f in folder.iterdir():
            z.write(f, f"{folder.name}/{f.name}")
    return buf.getvalue()


def test_upload_bags_of_every_kind(server, shared_data: Path, tmp_path: Path) -> None:
    admin = server.admin()
    joints = load_trajectory(shared_data / "demonstrations/niryo_one/scoop_yogurt.txt",
                             robot="niryo_one")
    before = len(admin.get("/api/demonstrations").json())
    ros2 = write_bag("ros2_sqlite3", tmp_path / "a", joints=joints)
    uploads = {"scoop.bag": write_bag("ros1", tmp_path / "b", joints=joints).read_bytes(),
               "scoop.mcap": write_bag("mcap_file", tmp_path / "c", joints=joints).read_bytes(),
               "scoop.zip": _zip(ros2)}
    for filename, data in uploads.items():
        topics = admin.post("/api/demonstrations/topics", files={"file": (filename, data)})
        assert topics.status_code == 200, topics.text
        assert topics.json() == [{"topic": "/joint_states",
                                  "type": "sensor_msgs/msg/JointState", "messages": joints.n}]
        made = admin.post("/api/demonstrations", files={"file": (filename, data)},
                          data={"format": "bag", "robot": "niryo_one", "source": "kinesthetic",
                                "decimate": "2"})
        assert made.status_code == 201, made.text
        demo = admin.get(f"/api/demonstrations/{made.json()['id']}").json()
        np.testing.assert_allclose(demo["positions"], joints.positions[::2], atol=1e-9)
        assert abs(demo["time_origin"] - joints.times[0]) < 1e-3  # the Unix time kept
    assert len(admin.get("/api/demonstrations").json()) == before + 3


def test_bad_bag_uploads_store_nothing(server, shared_data: Path, tmp_path: Path) -> None:
    admin = server.admin()
    joints = load_trajectory(shared_data / "demonstrations/niryo_one/scoop_yogurt.txt",
                             robot="niryo_one")
    bag = write_bag("ros1", tmp_path, joints=joints).read_bytes()
    before = len(admin.get("/api/demonstrations").json())
    cases = [({"format": "bag", "robot": "niryo_one"}, ("junk.bag", b"nope"),
              "not a ROS bag or MCAP"),
             ({"format": "bag", "robot": "niryo_one", "topic": "/nope"}, ("d.bag", bag),
              "no topic '/nope' in d.bag"),  # the file that was sent, by its name
             ({"format": "bag", "robot": "niryo_one", "topic": "/nope"},
              ("../up/kitchen run 2.bag", bag), "in kitchen_run_2.bag;"),
             ({"format": "bag", "robot": "ur5"}, ("d.bag", bag), "shoulder_pan_joint"),
             ({"format": "bag", "robot": "niryo_one", "joint_map": "x"}, ("d.bag", bag),
              "BAG_NAME=ROBOT_NAME"),
             ({"format": "bag", "robot": "niryo_one", "start": "-1"}, ("d.bag", bag),
              "'start'"),
             ({"format": "bag", "robot": "niryo_one"}, ("d.txt", bag), "a .bag, an .mcap"),
             ({"format": "bag", "robot": "niryo_one"}, ("d.zip", b"PK nope"),
              "not a zip file"),
             ({"format": "bag", "kind": "pose"}, ("d.bag", bag), "no topic '/tool_pose'"),
             ({"format": "bag", "kind": "pose", "topic": "/joint_states"}, ("d.bag", bag),
              "reads geometry_msgs/msg/PoseStamped")]
    for form, file, message in cases:
        r = admin.post("/api/demonstrations", files={"file": file}, data=form)
        assert r.status_code == 422 and message in r.json()["detail"], (form, r.text)
    assert len(admin.get("/api/demonstrations").json()) == before
    assert server.client().post("/api/demonstrations/topics",
                                files={"file": ("d.bag", bag)}).status_code == 401


def test_a_decompression_bomb_is_a_413_and_costs_no_memory(server, tmp_path: Path) -> None:
    """The issue's bomb: a 33 KB MCAP whose chunk declares 1 KiB and inflates to 1 GiB
    took the server from 740 to 1847 MB. Both routes refuse it; nothing grows."""
    admin = server.admin()
    bomb = write_mcap_bomb(tmp_path / "bomb.mcap").read_bytes()
    assert len(bomb) < 50_000
    before = len(admin.get("/api/demonstrations").json())
    listed = admin.post("/api/demonstrations/topics", files={"file": ("meal.mcap", bomb)})
    made = admin.post("/api/demonstrations", files={"file": ("meal.mcap", bomb)},
                      data={"format": "bag", "robot": "niryo_one"})
    for reply in (listed, made):
        assert reply.status_code == 413, reply.text
        assert "inflates past 1024 bytes" in reply.json()["detail"]
    assert len(admin.get("/api/demonstrations").json()) == before
    peak = family_peak_rss_mb(server.proc.pid)
    print(f"peak resident memory of the server and its workers: {peak:.0f} MB")
    assert peak < 900  # inflated, a worker would pass 1100
