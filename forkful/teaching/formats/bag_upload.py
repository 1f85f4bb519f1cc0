"""Bags that arrive as uploads: bytes with a file name, unpacked into a folder of their
own, then read by :mod:`bag_import`.

:func:`upload_topics` and :func:`read_upload` take and give plain data, so that the
server runs them in a heavy-work worker process (bounded in memory, file size and time,
apart from the server's GIL); the sizes a zipped ROS 2 bag folder declares are checked
before it is unpacked (:data:`MAX_UNZIPPED`).
"""

from __future__ import annotations

import io
import re
import tempfile
import zipfile
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from forkful.errors import TrajectoryFormatError
from forkful.teaching.formats import bag_import
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import Source, Trajectory

MAX_UNZIPPED = 512 * 1024 * 1024  # [bytes] a zipped ROS 2 bag folder, unpacked


def unpack_upload(data: bytes, filename: str, folder: Path) -> Path:
    """An uploaded bag written under ``folder``: a ``.bag`` or ``.mcap`` file as is, a
    ``.zip`` of a ROS 2 bag folder unpacked (flat, sizes checked); the path to read."""
    suffix = Path(filename).suffix.lower()
    # Kept under the name it was sent with (its folders and odd characters dropped), so
    # that an error names the file the person sent, not a temporary one.
    own = re.sub(r"[^A-Za-z0-9._-]", "_", Path(filename).stem)[:100].lstrip(".") or "upload"
    if suffix in (".bag", ".mcap"):
        target = folder / f"{own}{suffix}"
        target.write_bytes(data)
        return target
    if suffix != ".zip":
        raise TrajectoryFormatError(f"a bag upload is a .bag, an .mcap or a .zip of a ROS 2 "
                                    f"bag folder, not {filename!r}")
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except zipfile.BadZipFile:
        raise TrajectoryFormatError(f"{filename!r} is not a zip file") from None
    members = [m for m in archive.infolist() if not m.is_dir()]
    if sum(m.file_size for m in members) > MAX_UNZIPPED:
        raise TrajectoryFormatError(f"{filename!r} unpacks to more than "
                                    f"{MAX_UNZIPPED // 2**20} MB")
    bag = folder / own
    bag.mkdir()
    for member in members:  # flat: a name's folders are dropped, so nothing escapes
        name = Path(member.filename).name
        if name.endswith((".yaml", ".db3", ".mcap")):
            try:
                (bag / name).write_bytes(archive.read(member))
            except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError,
                    RuntimeError) as exc:  # corrupt, truncated, encrypted
                raise TrajectoryFormatError(f"{member.filename} in {filename!r} cannot be "
                                            f"unpacked: {exc}") from None
    if not (bag / "metadata.yaml").is_file():
        raise TrajectoryFormatError(f"{filename!r} holds no metadata.yaml: zip the ROS 2 bag "
                                    "folder itself")
    return bag


@contextmanager
def uploaded(data: bytes, filename: str) -> Iterator[Path]:
    """An uploaded bag unpacked (:func:`unpack_upload`) in a temporary folder of its own,
    removed after."""
    with tempfile.TemporaryDirectory(prefix="forkful-bag-") as folder:
        yield unpack_upload(data, filename, Path(folder))


def upload_topics(data: bytes, filename: str) -> list[dict[str, Any]]:
    """The topics of an uploaded bag (:func:`bag_import.bag_topics`), as plain dicts."""
    with uploaded(data, filename) as path:
        return [t.to_dict() for t in bag_import.bag_topics(path)]


def read_upload(data: bytes, filename: str, kind: str, robot: str | None, topic: str,
                window: tuple[float | None, float | None], decimate: int, joint_map: str,
                frame: str | None, source: Source, name: str) -> Trajectory | PoseTrajectory:
    """An uploaded bag read: tool poses (``kind="pose"``) or ``robot``'s joints on
    ``topic``, within ``window`` [s], every ``decimate``-th sample."""
    with uploaded(data, filename) as path:
        if kind == "pose":
            return bag_import.import_poses(path, topic, *window, decimate, frame=frame,
                                           robot=robot, name=name)
        if robot is None:
            raise TrajectoryFormatError("say which robot's joints the bag holds: add a "
                                        "'robot' field")
        return bag_import.import_joint_states(path, robot, topic, *window, decimate,
                                              bag_import.parse_joint_map(joint_map),
                                              source, name)
