"""Read and write trajectories: JSON, CSV with a header, and plain ``t,values...`` text.

- ``json``: ``Trajectory.to_dict()`` or ``PoseTrajectory.to_dict()`` (``kind`` tells
  which).
- ``csv``: a header row, ``t`` (or ``time``) then the joint/axis names. A header of
  exactly ``t,x,y,z,qw,qx,qy,qz`` is a pose trajectory (wxyz).
- ``text``: no header, one ``t,v1,v2,...`` row per sample (commas or spaces), as the
  recordings in ``shared/data/demonstrations``. ``kind="pose"`` reads
  ``t,x,y,z,qx,qy,qz,qw`` (xyzw, as those files are written) and stores wxyz;
  ``arm=0`` or ``arm=1`` picks one arm of a two-arm pose file.

Every parse error is a :class:`TrajectoryFormatError` naming the line, and nothing is
returned half-built.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any, Literal

import numpy as np

from forkful.errors import TrajectoryFormatError
from forkful.robots.transforms import xyzw_to_wxyz
from forkful.teaching.formats import human_fork
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import Source, Trajectory

FORMATS = ("json", "csv", "text", "human_fork")
_EXTENSIONS = {".json": "json", ".csv": "csv", ".txt": "text", ".dat": "text"}
_TIME_COLUMNS = ("t", "time", "time_s", "t_s", "time(s)", "t[s]")
_POSE_COLUMNS = ["x", "y", "z", "qw", "qx", "qy", "qz"]

AnyTrajectory = Trajectory | PoseTrajectory
Kind = Literal["joint", "task", "pose"]


def _check_format(fmt: str) -> str:
    if fmt not in FORMATS:
        raise TrajectoryFormatError(f"unknown format {fmt!r}; choose one of: {', '.join(FORMATS)}")
    return fmt


def format_for_path(path: str | Path) -> str:
    """The format implied by a file name's extension."""
    suffix = Path(path).suffix.lower()
    if suffix not in _EXTENSIONS:
        raise TrajectoryFormatError(
            f"cannot tell the format of {Path(path).name!r}; use one of the extensions "
            f"{', '.join(_EXTENSIONS)} or name the format ({', '.join(FORMATS)})"
        )
    return _EXTENSIONS[suffix]


def _number_rows(rows: list[tuple[int, list[str]]], width: int | None = None,
                 reference: str = "the first row") -> np.ndarray:
    """Rows of number strings (with their 1-based line numbers) as one float table."""
    if not rows:
        raise TrajectoryFormatError("no samples found")
    width = len(rows[0][1]) if width is None else width
    out = np.empty((len(rows), width))
    for r, (line, cells) in enumerate(rows):
        if len(cells) != width:
            raise TrajectoryFormatError(
                f"line {line}: {len(cells)} columns where {reference} has {width}"
            )
        try:
            out[r] = [float(c) for c in cells]
        except ValueError:
            raise TrajectoryFormatError(f"line {line}: not a number in {cells!r}") from None
    return out


def _text_table(text: str) -> np.ndarray:
    rows = []
    for line_no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")] if "," in line else line.split()
        rows.append((line_no, cells))
    return _number_rows(rows)


def _from_table(table: np.ndarray, kind: Kind, names: list[str] | None, arm: int | None,
                **fields: Any) -> AnyTrajectory:
    times, values = table[:, 0], table[:, 1:]
    if kind == "pose":
        if arm is not None:
            if values.shape[1] % 7 != 0 or not 0 <= arm < values.shape[1] // 7:
                arms = values.shape[1] // 7
                raise TrajectoryFormatError(
                    f"arm {arm} asked for, but the rows hold {values.shape[1]} values "
                    f"({arms} arm(s) of 7); choose arm in 0..{max(arms - 1, 0)}"
                )
            values = values[:, 7 * arm: 7 * arm + 7]
        if values.shape[1] != 7:
            raise TrajectoryFormatError(
                f"a pose row is t,x,y,z,qx,qy,qz,qw (8 numbers); got {values.shape[1] + 1}"
                + ("; for a two-arm file pass arm=0 or arm=1" if values.shape[1] == 14 else "")
            )
        return PoseTrajectory(times=times, positions=values[:, :3],
                              quaternions=xyzw_to_wxyz(values[:, 3:]), **fields)
    return Trajectory(times=times, positions=values, names=tuple(names or ()), space=kind,
                      **fields)


def _parse_csv(text: str, robot: str | None, **fields: Any) -> AnyTrajectory:
    reader = csv.reader(io.StringIO(text))
    header: list[str] | None = None
    rows = []
    for line_no, cells in enumerate(reader, start=1):
        cells = [c.strip() for c in cells]
        if not any(cells) or cells[0].startswith("#"):
            continue
        if header is None:
            header = cells
            continue
        rows.append((line_no, cells))
    if header is None:
        raise TrajectoryFormatError("the CSV is empty; it needs a header row and samples")
    if header[0].lower() not in _TIME_COLUMNS:
        raise TrajectoryFormatError(
            f"the CSV's first header cell must be the time column (one of "
            f"{', '.join(_TIME_COLUMNS)}), got {header[0]!r}"
        )
    table = _number_rows(rows, len(header), "the header")
    asked_human = fields.pop("human", False)
    if human_fork.is_human_fork(header):  # detected from its header
        return human_fork.from_table(header, table, **fields)
    if asked_human:
        raise TrajectoryFormatError(
            f"format=human_fork needs the instrumented fork's columns "
            f"({', '.join(human_fork.COLUMNS)}); the header is {', '.join(header)}")
    names = header[1:]
    if [n.lower() for n in names] == _POSE_COLUMNS:
        return PoseTrajectory(times=table[:, 0], positions=table[:, 1:4],
                              quaternions=table[:, 4:8], robot=robot, **fields)
    space = "joint" if robot is not None else "task"
    return Trajectory(times=table[:, 0], positions=table[:, 1:], names=tuple(names),
                      robot=robot, space=space, **fields)


def parse_trajectory(text: str | bytes, fmt: str, *, kind: Kind = "joint",
                     robot: str | None = None, names: list[str] | None = None,
                     source: Source | str = Source.UPLOAD, name: str = "",
                     arm: int | None = None) -> AnyTrajectory:
    """Parse ``text`` in format ``fmt`` (``json``, ``csv``, ``text`` or ``human_fork``, a
    CSV of the instrumented fork, also detected from a CSV's header).

    ``robot``, ``names``, ``kind`` and ``arm`` describe header-less text; JSON and CSV
    carry their own names (a ``robot`` given here fills in one the file lacks).
    """
    _check_format(fmt)
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise TrajectoryFormatError("the file is not UTF-8 text") from None
    if fmt == "json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise TrajectoryFormatError(f"invalid JSON: {exc}") from None
        except RecursionError:
            raise TrajectoryFormatError("invalid JSON: nested too deeply") from None
        if isinstance(data, dict):  # what the caller says fills in what the file lacks
            given = {"robot": robot, "name": name, "names": names}
            data = {**data, **{k: v for k, v in given.items() if v and not data.get(k)}}
        if isinstance(data, dict) and data.get("kind") == "pose_trajectory":
            return PoseTrajectory.from_dict(data)
        return Trajectory.from_dict(data)
    if fmt in ("csv", "human_fork"):
        return _parse_csv(text, robot, source=source, name=name,
                          **({"human": True} if fmt == "human_fork" else {}))
    return _from_table(_text_table(text), kind, names, arm, robot=robot, source=source,
                       name=name)


def load_trajectory(path: str | Path, fmt: str | None = None, **kwargs: Any) -> AnyTrajectory:
    """Read a trajectory file; the format comes from the extension unless ``fmt`` is given."""
    path = Path(path)
    fmt = _check_format(fmt) if fmt else format_for_path(path)
    kwargs.setdefault("name", path.stem)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise TrajectoryFormatError(f"cannot read {path}: {exc.strerror}") from None
    return parse_trajectory(data, fmt, **kwargs)


def dump_trajectory(traj: AnyTrajectory, fmt: str) -> str:
    """``traj`` as text in ``fmt`` (what :func:`parse_trajectory` reads back)."""
    _check_format(fmt)
    if fmt == "json":
        return json.dumps(traj.to_dict())
    if isinstance(traj, PoseTrajectory):
        table = np.column_stack([traj.times, traj.positions, traj.quaternions])
        header = ["t", *_POSE_COLUMNS]
        if fmt == "text":  # the recordings' own column order: xyzw
            q = traj.quaternions
            table = np.column_stack([traj.times, traj.positions, q[:, 1:], q[:, :1]])
    else:
        table = np.column_stack([traj.times, traj.positions])
        header = ["t", *traj.names]
    out = io.StringIO()
    if fmt == "csv":
        out.write(",".join(header) + "\n")
    for row in table:
        out.write(",".join(repr(float(v)) for v in row) + "\n")
    return out.getvalue()


def save_trajectory(traj: AnyTrajectory, path: str | Path, fmt: str | None = None) -> Path:
    """Write ``traj`` to ``path`` (format from the extension unless ``fmt`` is given)."""
    path = Path(path)
    fmt = _check_format(fmt) if fmt else format_for_path(path)
    path.write_text(dump_trajectory(traj, fmt))
    return path
