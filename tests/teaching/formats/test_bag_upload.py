"""Uploaded bags: unpacked safely, read as plain data (what the server's workers run)."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
from bag_writer import write_bag

from forkful.errors import TrajectoryFormatError
from forkful.teaching.formats.bag_upload import read_upload, unpack_upload, upload_topics
from forkful.teaching.formats.trajectory_io import load_trajectory
from forkful.teaching.trajectory import Source


def test_an_uploaded_mcap_is_listed_and_read_as_plain_data(shared_data: Path,
                                                           tmp_path: Path) -> None:
    """What crosses to a worker process and back pickles, and is the recording."""
    joints = load_trajectory(shared_data / "demonstrations/niryo_one/scoop_yogurt.txt",
                             robot="niryo_one")
    bag = write_bag("mcap_file", tmp_path, joints=joints)
    data = bag.read_bytes()
    assert upload_topics(data, "run.mcap") == [
        {"topic": "/joint_states", "type": "sensor_msgs/msg/JointState",
         "messages": joints.n}]
    got = pickle.loads(pickle.dumps(read_upload(
        data, "run.mcap", "joint", "niryo_one", "/joint_states", (None, None), 1, "",
        None, Source.KINESTHETIC, "scoop")))
    np.testing.assert_allclose(got.positions, joints.positions, atol=1e-9)
    assert got.source is Source.KINESTHETIC and got.name == "scoop"
    with pytest.raises(TrajectoryFormatError, match="say which robot"):
        read_upload(data, "run.mcap", "joint", None, "/joint_states", (None, None), 1, "",
                    None, Source.UPLOAD, "x")
    with pytest.raises(TrajectoryFormatError, match=r"a \.bag, an \.mcap or a \.zip"):
        unpack_upload(b"x", "demo.txt", tmp_path)


def test_a_corrupt_zip_is_refused_not_crashed(tmp_path: Path) -> None:
    """Every 8-byte corruption of a zipped ROS 2 bag folder is either unpacked or refused
    with a TrajectoryFormatError; nothing else escapes (no 500 at the upload)."""
    import io
    import zipfile

    buf = io.BytesIO()
    rng = np.random.default_rng(0)
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("run/metadata.yaml", rng.integers(0, 255, 600).tobytes().hex())
        z.writestr("run/run.db3", rng.integers(0, 255, 3000).tobytes().hex())
    raw = buf.getvalue()
    refused = 0
    for k, offset in enumerate(range(30, len(raw) - 30, 61)):
        data = bytearray(raw)
        data[offset:offset + 8] = b"\xff" * 8
        folder = tmp_path / str(k)
        folder.mkdir()
        try:
            unpack_upload(bytes(data), "run.zip", folder)
        except TrajectoryFormatError:
            refused += 1
    assert refused > 0
