"""A session's or a skill's episodes written as a file: LeRobot, MCAP, JSON or CSV.

The formats themselves are :mod:`forkful.teaching.formats.dataset_export`; this module
gathers the episodes from the store (a skill: every session improving it, which must
all be of one robot) and writes one of the four formats. The CLI's ``forkful export``
and the API's ``.../export?format=`` both use it, so the two give the same file.
"""

from __future__ import annotations

import io
import json
import tempfile
import zipfile
from pathlib import Path

from forkful.errors import ConflictError, ForkfulError
from forkful.robots.models.registry import load_robot
from forkful.server.services.teaching_service import TeachingService
from forkful.teaching.formats.dataset_export import Episode, write_lerobot, write_mcap
from forkful.teaching.trajectory import Trajectory

FORMATS = ("lerobot", "mcap", "json", "csv")


def session_task(service: TeachingService, session_id: int) -> str:
    """A session's task text in a dataset: its name, or "session N"."""
    return service.get_session(session_id).name or f"session {session_id}"


def gather(service: TeachingService, sessions: list[int]) -> tuple[Trajectory, list[Episode]]:
    """The episodes of ``sessions`` (their demonstrations and proposals), in order."""
    if not sessions:
        raise ConflictError("nothing to export: no teaching session (a skill with none yet?)")
    first, episodes = service.episodes(sessions[0])
    for sid in sessions[1:]:
        demo, more = service.episodes(sid)
        if (demo.robot, demo.names) != (first.robot, first.names):
            raise ConflictError(f"session {sid} is of {demo.robot}, session {sessions[0]} of "
                                f"{first.robot}: one dataset holds one robot's joints")
        episodes += more
    return first, episodes


def write(service: TeachingService, sessions: list[int], fmt: str, out: Path, task: str
          ) -> Path:
    """The episodes of ``sessions`` in format ``fmt`` at ``out`` (a folder for lerobot)."""
    if fmt not in FORMATS:
        raise ForkfulError(f"unknown export format {fmt!r}; choose one of: {', '.join(FORMATS)}")
    demo, episodes = gather(service, sessions)
    if fmt == "lerobot":
        return write_lerobot(episodes, out, demo.robot, list(demo.names), task)
    if fmt == "mcap":
        poses = None
        if demo.robot is not None and demo.space == "joint":
            model = load_robot(demo.robot)
            poses = [[model.fk(q) for q in e.q] for e in episodes]
        return write_mcap(episodes, out, list(demo.names), poses)
    rows = [{"kind": e.kind, "session": e.session, "proposal": e.proposal,
             "success": e.success, "delta": e.delta, "failure_intervals": e.failure_intervals,
             "reason": e.reason, "times": e.times.tolist(), "positions": e.q.tolist()}
            for e in episodes]
    if fmt == "json":
        out.write_text(json.dumps({"robot": demo.robot, "joint_names": list(demo.names),
                                   "task": task, "episodes": rows}))
        return out
    lines = ["episode,kind,session,proposal,success,delta,t," + ",".join(demo.names)]
    for k, e in enumerate(episodes):
        label = "" if e.success is None else str(e.success).lower()
        for t, q in zip(e.times, e.q, strict=True):
            lines.append(f"{k},{e.kind},{e.session},{'' if e.proposal is None else e.proposal},"
                         f"{label},{'' if e.delta is None else repr(e.delta)},{t!r},"
                         + ",".join(repr(float(v)) for v in q))
    out.write_text("\n".join(lines) + "\n")
    return out


def as_bytes(service: TeachingService, sessions: list[int], fmt: str, task: str
             ) -> tuple[bytes, str, str]:
    """The export as one download: (bytes, media type, file name); a LeRobot folder zipped."""
    with tempfile.TemporaryDirectory(prefix="forkful-export-") as folder:
        name = {"lerobot": "dataset", "mcap": "episodes.mcap", "json": "episodes.json",
                "csv": "episodes.csv"}.get(fmt, "export")
        path = write(service, sessions, fmt, Path(folder) / name, task)
        if fmt != "lerobot":
            media = {"mcap": "application/octet-stream", "json": "application/json",
                     "csv": "text/csv"}[fmt]
            return path.read_bytes(), media, name
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(path.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(path.parent).as_posix())
        return buf.getvalue(), "application/zip", "dataset.zip"
