"""Small ROS 1 / ROS 2 / MCAP bags written with rosbags' own writers, for the tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

KINDS = ("ros1", "ros2_sqlite3", "ros2_mcap", "mcap_file")


def _stamp(ts, t: float):
    T = ts.types["builtin_interfaces/msg/Time"]
    sec = int(np.floor(t))
    return T(sec=sec, nanosec=round((t - sec) * 1e9))


def write_bag(kind: str, folder: Path, joints=None, poses=None, names=None,
              topic: str = "/joint_states") -> Path:
    """A bag of ``kind`` with JointState (and PoseStamped on /tool_pose, and /tf)."""
    ros1 = kind == "ros1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if ros1:  # Noetic's store has no tf2_msgs; a real ROS 1 bag carries its definition
        tf2 = get_typestore(Stores.ROS2_HUMBLE).fielddefs["tf2_msgs/msg/TFMessage"]
        ts.register({"tf2_msgs/msg/TFMessage": tf2})
    JS, H = ts.types["sensor_msgs/msg/JointState"], ts.types["std_msgs/msg/Header"]
    PS = ts.types["geometry_msgs/msg/PoseStamped"]
    P, Q = ts.types["geometry_msgs/msg/Pose"], ts.types["geometry_msgs/msg/Quaternion"]
    Pt = ts.types["geometry_msgs/msg/Point"]
    TFM, TS = ts.types["tf2_msgs/msg/TFMessage"], ts.types["geometry_msgs/msg/TransformStamped"]
    Tr, V = ts.types["geometry_msgs/msg/Transform"], ts.types["geometry_msgs/msg/Vector3"]

    def header(t: float, frame: str = ""):
        return H(seq=0, stamp=_stamp(ts, t), frame_id=frame) if ros1 else H(
            stamp=_stamp(ts, t), frame_id=frame)

    def ser(msg, msgtype: str) -> bytes:
        return ts.serialize_ros1(msg, msgtype) if ros1 else ts.serialize_cdr(msg, msgtype)

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / ("demo.bag" if ros1 else "demo")
    writer = Writer1(path) if ros1 else Writer2(
        path, version=9, storage_plugin=StoragePlugin.MCAP if "mcap" in kind
        else StoragePlugin.SQLITE3)
    with writer as w:
        if joints is not None:
            c = w.add_connection(topic, JS.__msgtype__, typestore=ts)
            for t, q in zip(joints.times + joints.meta.get("time_origin", 0.0),
                            joints.positions, strict=True):
                msg = JS(header=header(t), name=list(names or joints.names),
                         position=np.array(q, dtype=float), velocity=np.zeros(0),
                         effort=np.zeros(0))
                w.write(c, int(t * 1e9), ser(msg, JS.__msgtype__))
        if poses is not None:
            cp = w.add_connection("/tool_pose", PS.__msgtype__, typestore=ts)
            ctf = w.add_connection("/tf", TFM.__msgtype__, typestore=ts)
            for t, p, q in zip(poses.times, poses.positions, poses.quaternions, strict=True):
                quat = Q(x=q[1], y=q[2], z=q[3], w=q[0])
                msg = PS(header=header(t, "base_link"),
                         pose=P(position=Pt(x=p[0], y=p[1], z=p[2]), orientation=quat))
                w.write(cp, int(t * 1e9), ser(msg, PS.__msgtype__))
                tf = TS(header=header(t, "base_link"), child_frame_id="fork_tip",
                        transform=Tr(translation=V(x=p[0], y=p[1], z=p[2]), rotation=quat))
                w.write(ctf, int(t * 1e9), ser(TFM(transforms=[tf]), TFM.__msgtype__))
    if kind == "mcap_file":
        return next(path.glob("*.mcap"))
    return path


def _record(op: int, content: bytes) -> bytes:
    import struct

    return bytes([op]) + struct.pack("<Q", len(content)) + content


def _string(text: str) -> bytes:
    import struct

    return struct.pack("<I", len(text)) + text.encode()


def write_mcap_bomb(path: Path, declared: int = 1024, inflated: int = 1 << 30,
                    compression: str = "zstd") -> Path:
    """A bare MCAP file (ROS 2 JointState channel, no summary) of one chunk that declares
    ``declared`` bytes and inflates to ``inflated``: a decompression bomb, tiny on disk."""
    import struct

    from backports import zstd

    if compression == "zstd":
        packer = zstd.ZstdCompressor(level=1)
        block = bytes(1 << 20)
        parts = [packer.compress(block) for _ in range(inflated >> 20)]
        data = b"".join(parts) + packer.flush()
    else:
        import lz4.frame

        data = lz4.frame.compress(bytes(inflated))
    ts = get_typestore(Stores.ROS2_HUMBLE)
    msgdef = ts.generate_msgdef("sensor_msgs/msg/JointState")[0]
    chunk = (struct.pack("<QQQI", 0, 1, declared, 0) + _string(compression)
             + struct.pack("<Q", len(data)) + data)
    body = b"".join([
        _record(0x01, _string("ros2") + _string("forkful-test")),
        _record(0x03, struct.pack("<H", 1) + _string("sensor_msgs/msg/JointState")
                + _string("ros2msg") + struct.pack("<I", len(msgdef)) + msgdef.encode()),
        _record(0x04, struct.pack("<HH", 1, 1) + _string("/joint_states") + _string("cdr")
                + struct.pack("<I", 0)),
        _record(0x06, chunk),
        _record(0x0F, struct.pack("<I", 0)),
        _record(0x02, struct.pack("<QQI", 0, 0, 0)),
    ])
    magic = b"\x89MCAP0\r\n"
    path.write_bytes(magic + body + magic)
    return path


def lie_about_counts(bag: Path, said: int) -> None:
    """Make ``bag``'s own index claim ``said`` messages on every topic: a ROS 2 folder's
    metadata.yaml, or a bare MCAP file's statistics record (its summary CRC cleared)."""
    import re
    import struct

    if bag.is_dir():
        meta = bag / "metadata.yaml"
        meta.write_text(re.sub(r"message_count: \d+", f"message_count: {said}",
                               meta.read_text()))
        return
    raw = bytearray(bag.read_bytes())
    footer = len(raw) - 8 - 20
    summary_start, _ = struct.unpack_from("<QQ", raw, footer)
    struct.pack_into("<I", raw, footer + 16, 0)  # no summary CRC to check
    at = summary_start
    while raw[at] != 0x0B:  # the statistics record
        at += 9 + struct.unpack_from("<Q", raw, at + 1)[0]
    content = at + 9
    struct.pack_into("<Q", raw, content, said)
    pairs = struct.unpack_from("<I", raw, content + 42)[0] // 10
    for k in range(pairs):
        struct.pack_into("<Q", raw, content + 46 + 10 * k + 2, said)
    bag.write_bytes(bytes(raw))
