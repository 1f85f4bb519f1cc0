"""Demonstrations from ROS bags and MCAP files, read with ``rosbags`` (no ROS install).

Reads ROS 1 bags (``.bag``), ROS 2 bags (a folder with ``metadata.yaml`` and sqlite3
``.db3`` or ``.mcap`` storage) and bare MCAP files with ROS 2 messages.

- :func:`bag_topics` lists every topic with its message type and count, so a person
  can pick one.
- ``sensor_msgs/msg/JointState`` on a topic becomes a joint demonstration of a robot:
  the message's joint names are mapped to the robot's (``joint_map`` renames them
  first), put in the robot's order, and a name the robot does not have is refused with
  the valid names listed.
- ``geometry_msgs/msg/PoseStamped`` on a topic, or the ``tf`` transform from a parent
  frame to a child frame (``tf2_msgs/msg/TFMessage`` on ``/tf``), becomes a pose
  demonstration (tool poses, wxyz), which can then go through transfer.

Times are the messages' header stamps (the bag's receive time where a stamp is zero),
in seconds; the demonstration keeps the first as its ``time_origin``. A time window
``[start, end]`` [s] counts from the topic's first message, and ``decimate`` keeps every
k-th sample. A repeated stamp keeps its first message. Every failure is a
:class:`TrajectoryFormatError` naming the problem, and nothing is returned half-built.
"""

from __future__ import annotations

import errno
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from forkful.errors import BagTooLargeError, TrajectoryFormatError
from forkful.robots.models.registry import joint_names
from forkful.teaching.formats import bag_limits
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import Source, Trajectory

JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TF = "tf2_msgs/msg/TFMessage"
READABLE = (JOINT_STATE, POSE_STAMPED, TF)
MAX_MESSAGES = 500_000  # on one topic, counted as read (a bag's own count may lie)


@dataclass(frozen=True)
class Topic:
    name: str
    msgtype: str
    count: int

    def to_dict(self) -> dict[str, Any]:
        return {"topic": self.name, "type": self.msgtype, "messages": self.count}


def _too_large(exc: BaseException | None) -> BagTooLargeError | None:
    """What a bound hit while reading (memory, a file's size) says, or None."""
    if isinstance(exc, MemoryError):
        return BagTooLargeError("reading this bag needs more memory than an upload may use; "
                                "cut it into smaller files first")
    if isinstance(exc, OSError) and exc.errno == errno.EFBIG:
        return BagTooLargeError("this bag inflates past the largest file an upload may "
                                "write; cut it into smaller files first")
    return None


@contextmanager
def _reader(path: Path) -> Iterator[Any]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag_limits.install()
    if not path.exists():
        raise TrajectoryFormatError(f"no such bag: {path}")
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except TrajectoryFormatError:
        raise
    except Exception as exc:  # whatever a garbled file makes it raise
        bound = _too_large(exc) or _too_large(exc.__cause__ or exc.__context__)
        if bound is not None:
            raise bound from None
        raise TrajectoryFormatError(
            f"{path.name} is not a ROS bag or MCAP file rosbags can read (a ROS 1 .bag, a "
            f"ROS 2 bag folder with metadata.yaml, or an .mcap file): {exc}") from None
    try:
        yield reader
    finally:
        reader.close()


def bag_topics(path: str | Path) -> list[Topic]:
    """Every topic of the bag with its message type and message count."""
    with _reader(Path(path)) as reader:
        return sorted((Topic(c.topic, c.msgtype, int(c.msgcount)) for c in reader.connections),
                      key=lambda t: t.name)


def _messages(path: Path, topic: str, wanted: tuple[str, ...]) -> Iterator[tuple[float, Any]]:
    """(time [s], message) of ``topic``, whose type must be one of ``wanted``."""
    with _reader(path) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        if not connections:
            names = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
            raise TrajectoryFormatError(f"no topic {topic!r} in {path.name}; its topics: {names}")
        kinds = {c.msgtype for c in connections}
        if not kinds <= set(wanted):
            raise TrajectoryFormatError(
                f"topic {topic!r} carries {', '.join(sorted(kinds))}; this import reads "
                f"{' or '.join(wanted)}")
        said = sum(int(c.msgcount) for c in connections)
        if said > MAX_MESSAGES:
            raise BagTooLargeError(_too_many(topic, f"its index says {said}"))
        read = 0
        try:
            for connection, stamp_ns, raw in reader.messages(connections=connections):
                read += 1  # what is read, not what the index says
                if read > MAX_MESSAGES:
                    raise BagTooLargeError(_too_many(topic, f"its index says {said}, but "
                                                            f"there are more"))
                yield stamp_ns * 1e-9, reader.deserialize(raw, connection.msgtype)
        except TrajectoryFormatError:
            raise
        except Exception as exc:  # a truncated or garbled message
            bound = _too_large(exc)
            if bound is not None:
                raise bound from None
            raise TrajectoryFormatError(f"a message on {topic!r} could not be decoded: "
                                        f"{exc}") from None


def _too_many(topic: str, count: str) -> str:
    return (f"topic {topic!r} has more than {MAX_MESSAGES} messages ({count}); cut the bag "
            "to the demonstration first (e.g. `mcap filter` or `ros2 bag convert`)")


def _stamp(message: Any, received: float) -> float:
    header = getattr(message, "header", None)
    if header is None:
        return received
    t = float(header.stamp.sec) + float(header.stamp.nanosec) * 1e-9
    return t if t > 0 else received


def _window(times: np.ndarray, start: float | None, end: float | None, decimate: int
            ) -> np.ndarray:
    """Indices of the samples kept: distinct times, inside the window, every k-th."""
    if decimate < 1:
        raise TrajectoryFormatError(f"decimate keeps every k-th sample: k >= 1, got {decimate}")
    if times.size == 0:
        raise TrajectoryFormatError("the topic has no messages")
    rel = times - times[0]
    keep = np.ones(times.size, bool)
    keep[1:] = np.diff(times) > 0  # a repeated (or earlier) stamp: keep the first
    if start is not None:
        keep &= rel >= start
    if end is not None:
        keep &= rel <= end
    index = np.flatnonzero(keep)[::decimate]
    if index.size < 4:
        raise TrajectoryFormatError(f"{index.size} samples are left in the window "
                                    f"[{start or 0:g}, {end if end is not None else 'end'}] s "
                                    f"(of {rel[-1]:.3f} s); a demonstration needs 4")
    return index


def import_joint_states(path: str | Path, robot: str, topic: str = "/joint_states",
                        start: float | None = None, end: float | None = None,
                        decimate: int = 1, joint_map: dict[str, str] | None = None,
                        source: Source = Source.UPLOAD, name: str = "") -> Trajectory:
    """A joint demonstration of ``robot`` from ``JointState`` messages on ``topic``."""
    path = Path(path)
    wanted = list(joint_names(robot))
    rename = dict(joint_map or {})
    bad_targets = sorted(set(rename.values()) - set(wanted))
    if bad_targets:
        raise TrajectoryFormatError(f"the joint map names {', '.join(bad_targets)}, which "
                                    f"{robot} does not have; its joints: {', '.join(wanted)}")
    times, rows = [], []
    order: list[int] | None = None
    seen: tuple[str, ...] = ()
    for received, message in _messages(path, topic, (JOINT_STATE,)):
        names = tuple(rename.get(str(n), str(n)) for n in message.name)
        if names != seen:  # the names (or their order) changed: map them again
            unknown = [n for n in names if n not in wanted]
            missing = [n for n in wanted if n not in names]
            if unknown or missing:
                what = (f"names {', '.join(unknown)} that {robot} does not have" if unknown
                        else f"no {', '.join(missing)}")
                raise TrajectoryFormatError(
                    f"the JointState messages on {topic!r} have {what}; {robot}'s joints are "
                    f"{', '.join(wanted)} (map others with joint_map / --joint-map A=B)")
            order, seen = [names.index(n) for n in wanted], names
        position = np.asarray(message.position, dtype=float)
        if position.size != len(names):
            raise TrajectoryFormatError(f"a JointState on {topic!r} has {position.size} "
                                        f"positions for {len(names)} names")
        assert order is not None
        times.append(_stamp(message, received))
        rows.append(position[order])
    t = np.asarray(times)
    keep = _window(t, start, end, decimate)
    traj = Trajectory(times=t[keep] - t[keep][0], positions=np.asarray(rows)[keep],
                      names=tuple(wanted), robot=robot, source=source,
                      name=name or f"{path.name} {topic}",
                      meta={"time_origin": float(t[keep][0])})
    traj.check_joint_limits()
    return traj


def import_poses(path: str | Path, topic: str = "/tool_pose", start: float | None = None,
                 end: float | None = None, decimate: int = 1, frame: str | None = None,
                 parent: str | None = None, robot: str | None = None, name: str = ""
                 ) -> PoseTrajectory:
    """Tool poses from ``PoseStamped`` on ``topic``, or with ``frame`` the ``tf``
    transform ``parent`` → ``frame`` on ``topic`` (``/tf``)."""
    path = Path(path)
    times, positions, quaternions = [], [], []
    wanted = (TF,) if frame else (POSE_STAMPED,)
    for received, message in _messages(path, topic, wanted):
        if frame:
            for tf in message.transforms:
                if tf.child_frame_id.strip("/") == frame.strip("/") and (
                        parent is None or tf.header.frame_id.strip("/") == parent.strip("/")):
                    tr, rot = tf.transform.translation, tf.transform.rotation
                    times.append(_stamp(tf, received))
                    positions.append([tr.x, tr.y, tr.z])
                    quaternions.append([rot.w, rot.x, rot.y, rot.z])
        else:
            p, q = message.pose.position, message.pose.orientation
            times.append(_stamp(message, received))
            positions.append([p.x, p.y, p.z])
            quaternions.append([q.w, q.x, q.y, q.z])
    if frame and not times:
        raise TrajectoryFormatError(f"no transform to {frame!r}"
                                    + (f" from {parent!r}" if parent else "")
                                    + f" on {topic!r}")
    t = np.asarray(times)
    keep = _window(t, start, end, decimate)
    return PoseTrajectory(times=t[keep] - t[keep][0], positions=np.asarray(positions)[keep],
                          quaternions=np.asarray(quaternions)[keep], robot=robot,
                          frame=frame or "tool", source=Source.UPLOAD,
                          name=name or f"{path.name} {topic}")


def parse_joint_map(text: str | None) -> dict[str, str]:
    """``"a=joint_1,b=joint_2"`` as a mapping (bag name -> robot name)."""
    out: dict[str, str] = {}
    for part in filter(None, (p.strip() for p in (text or "").split(","))):
        bag_name, sep, robot_name = part.partition("=")
        if not sep or not bag_name.strip() or not robot_name.strip():
            raise TrajectoryFormatError(f"a joint map entry is BAG_NAME=ROBOT_NAME, got {part!r}")
        out[bag_name.strip()] = robot_name.strip()
    return out
