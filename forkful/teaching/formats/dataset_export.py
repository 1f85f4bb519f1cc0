"""A teaching session (or a skill's sessions) as a dataset: LeRobot v3.0 and MCAP.

An **episode** is one trajectory the robot was shown or proposed: the demonstration,
and every proposal with the caretaker's label (success, failure or none yet), its δ,
its failure intervals and who labelled it (teacher, simulation).

**LeRobot dataset (v3.0)**, written with ``pyarrow`` alone (``lerobot`` not needed):

    meta/info.json                              codebase_version, fps, features, paths
    meta/stats.json                             min, max, mean, std, count per feature
    meta/tasks.parquet                          task_index, task
    meta/episodes/chunk-000/file-000.parquet    one row per episode, its frame range,
                                                and ``forkful/*`` columns: kind, proposal,
                                                success, delta, failure_intervals, reason
    data/chunk-000/file-000.parquet             observation.state, action, timestamp,
                                                frame_index, episode_index, index,
                                                task_index, next.done, next.success

``observation.state`` is the joints at a sample [rad] and ``action`` the joints
commanded next (the following sample; the last repeats). ``timestamp`` [s] is the
trajectory's own sample time from its start; ``fps`` is the median sample rate rounded to
a whole number [Hz], as LeRobot keeps it. ``meta/tasks.parquet`` is what pandas writes
for LeRobot: the task strings are its index. ``next.done`` and ``next.success`` mean what
they mean to LeRobot, what holds after a frame: ``next.done`` is True on an episode's last
frame, ``next.success`` on the last frame of an episode that did its task (the
demonstration, and every proposal labelled a success). The label itself, and whether
there is one, is the episode's ``forkful/success`` (docs/conventions.md, "Datasets").

**MCAP for Foxglove** (``mcap`` writer, JSON encoding): ``/joint_states`` per sample,
``/tool_pose`` (``foxglove.PoseInFrame``, the tool frame by forward kinematics) and
``/labels`` (``foxglove.Log``) at each episode's start. The first episode starts at the
recording's own time (``time_origin``: a ROS bag's Unix time), so the file lines up with
the robot's other logs; the others follow in time with a one-second gap.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from forkful.errors import ForkfulError
from forkful.robots.transforms import matrix_to_pose

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"


@dataclass
class Episode:
    """One trajectory of a session: times (n,) [s], joints (n, dof) [rad], and its label."""

    kind: str  # demonstration | proposal
    times: np.ndarray
    q: np.ndarray
    session: int
    proposal: int | None = None
    success: bool | None = None
    delta: float | None = None
    failure_intervals: list[list[float]] = field(default_factory=list)
    reason: str = ""
    time_origin: float = 0.0  # [s] the recording's own time at times[0] (a ROS bag's Unix time)

    @property
    def succeeded(self) -> bool:
        """Whether the episode did its task: a demonstration did; a proposal if so labelled."""
        return self.kind == "demonstration" or self.success is True

    def label_text(self) -> str:
        if self.kind == "demonstration":
            return f"session {self.session}: the demonstration"
        said = {True: "success", False: "failure", None: "not labelled"}[self.success]
        text = f"session {self.session}, proposal {self.proposal} (δ = {self.delta:g}): {said}"
        if self.failure_intervals:
            text += f", failed in {self.failure_intervals} s"
        return text + (f" ({self.reason})" if self.reason else "")


def _check(episodes: list[Episode]) -> int:
    if not episodes:
        raise ForkfulError("nothing to export: no episodes")
    dof = episodes[0].q.shape[1]
    if any(e.q.shape[1] != dof for e in episodes):
        raise ForkfulError("every episode of one dataset has the same joints")
    return dof


def _stats(values: np.ndarray) -> dict[str, list[float]]:
    v = np.asarray(values, dtype=float).reshape(len(values), -1)
    return {"min": v.min(0).tolist(), "max": v.max(0).tolist(), "mean": v.mean(0).tolist(),
            "std": v.std(0).tolist(), "count": [len(v)]}


def write_lerobot(episodes: list[Episode], out: str | Path, robot: str | None,
                  joint_names: list[str], task: str) -> Path:
    """The episodes as a LeRobot v3.0 dataset folder ``out`` (made, must not exist)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    dof = _check(episodes)
    root = Path(out)
    if root.exists():
        raise ForkfulError(f"{root} exists; export into a new folder")
    dt = np.concatenate([np.diff(e.times) for e in episodes])
    fps = max(1, round(float(1.0 / np.median(dt))))  # LeRobot's fps is a whole number [Hz]
    states, actions, ts, frame, episode, task_index = [], [], [], [], [], []
    success, done = [], []
    rows: list[dict[str, Any]] = []
    start = 0
    for k, e in enumerate(episodes):
        n = len(e.times)
        states.append(e.q)
        actions.append(np.vstack([e.q[1:], e.q[-1:]]))
        ts.append(e.times - e.times[0])
        frame.append(np.arange(n))
        episode.append(np.full(n, k))
        task_index.append(np.zeros(n, dtype=np.int64))
        last = np.arange(n) == n - 1  # LeRobot's next.*: what holds after the frame
        done.append(last)
        success.append(last & e.succeeded)
        rows.append({"episode_index": k, "tasks": [task], "length": n,
                     "data/chunk_index": 0, "data/file_index": 0,
                     "dataset_from_index": start, "dataset_to_index": start + n,
                     "meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                     "forkful/kind": e.kind, "forkful/session": e.session,
                     "forkful/proposal": e.proposal, "forkful/success": e.success,
                     "forkful/delta": e.delta,
                     "forkful/failure_intervals": json.dumps(e.failure_intervals),
                     "forkful/reason": e.reason})
        start += n
    state = np.vstack(states).astype(np.float32)
    action = np.vstack(actions).astype(np.float32)

    def vectors(a: np.ndarray) -> pa.Array:
        return pa.FixedSizeListArray.from_arrays(pa.array(a.reshape(-1), pa.float32()), dof)

    data = pa.table({"observation.state": vectors(state), "action": vectors(action),
                     "timestamp": pa.array(np.concatenate(ts), pa.float32()),
                     "frame_index": pa.array(np.concatenate(frame), pa.int64()),
                     "episode_index": pa.array(np.concatenate(episode), pa.int64()),
                     "index": pa.array(np.arange(start), pa.int64()),
                     "task_index": pa.array(np.concatenate(task_index), pa.int64()),
                     "next.done": pa.array(np.concatenate(done), pa.bool_()),
                     "next.success": pa.array(np.concatenate(success), pa.bool_())})
    (root / "meta" / "episodes" / "chunk-000").mkdir(parents=True)
    (root / "data" / "chunk-000").mkdir(parents=True)
    pq.write_table(data, root / DATA_PATH.format(chunk_index=0, file_index=0))
    pq.write_table(pa.Table.from_pylist(rows), root / EPISODES_PATH.format(chunk_index=0,
                                                                           file_index=0))
    pq.write_table(_tasks_table([task]), root / "meta" / "tasks.parquet")
    scalar = {"dtype": "int64", "shape": [1], "names": None}
    features = {
        "observation.state": {"dtype": "float32", "shape": [dof], "names": list(joint_names)},
        "action": {"dtype": "float32", "shape": [dof], "names": list(joint_names)},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": scalar, "episode_index": scalar, "index": scalar, "task_index": scalar,
        "next.done": {"dtype": "bool", "shape": [1], "names": None},
        "next.success": {"dtype": "bool", "shape": [1], "names": None}}
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": robot,
            "total_episodes": len(episodes), "total_frames": start, "total_tasks": 1,
            "chunks_size": 1000, "data_files_size_in_mb": 100, "video_files_size_in_mb": 500,
            "fps": fps, "splits": {"train": f"0:{len(episodes)}"}, "data_path": DATA_PATH,
            "video_path": None, "features": features}
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=2))
    stats = {"observation.state": _stats(state), "action": _stats(action),
             "timestamp": _stats(np.concatenate(ts)),
             "frame_index": _stats(np.concatenate(frame)),
             "episode_index": _stats(np.concatenate(episode)),
             "index": _stats(np.arange(start)), "task_index": _stats(np.zeros(start))}
    (root / "meta" / "stats.json").write_text(json.dumps(stats, indent=2))
    return root


def _tasks_table(tasks: list[str]) -> Any:
    """``meta/tasks.parquet`` as LeRobot writes it (``DataFrame.to_parquet``): the task
    strings are the pandas index, ``task_index`` the one column; LeRobot reads a frame's
    task as ``tasks.iloc[task_index].name``."""
    import pyarrow as pa

    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()),
                      "task": pa.array(tasks, pa.string())})
    pandas = {"index_columns": ["task"], "column_indexes": [], "columns": [
        {"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
         "numpy_type": "int64", "metadata": None},
        {"name": "task", "field_name": "task", "pandas_type": "unicode",
         "numpy_type": "object", "metadata": None}],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0"}
    return table.replace_schema_metadata({"pandas": json.dumps(pandas)})


def read_lerobot(path: str | Path) -> tuple[dict[str, Any], list[Episode]]:
    """A dataset :func:`write_lerobot` wrote: its info and its episodes back."""
    import pyarrow.parquet as pq

    root = Path(path)
    info = json.loads((root / "meta" / "info.json").read_text())
    data = pq.read_table(root / DATA_PATH.format(chunk_index=0, file_index=0)).to_pydict()
    rows = pq.read_table(root / EPISODES_PATH.format(chunk_index=0, file_index=0)).to_pylist()
    state = np.asarray(data["observation.state"], dtype=float)
    out = []
    for r in rows:
        a, b = r["dataset_from_index"], r["dataset_to_index"]
        out.append(Episode(r["forkful/kind"], np.asarray(data["timestamp"][a:b], dtype=float),
                           state[a:b], r["forkful/session"], r["forkful/proposal"],
                           r["forkful/success"], r["forkful/delta"],
                           json.loads(r["forkful/failure_intervals"]), r["forkful/reason"]))
    return info, out


def _time(t: float) -> dict[str, int]:
    """A time [s] as Foxglove's ``{sec, nsec}``."""
    return {"sec": int(t), "nsec": round((t % 1) * 1e9)}


def write_mcap(episodes: list[Episode], out: str | Path, joint_names: list[str],
               tool_poses: list[np.ndarray] | None = None, frame: str = "base_link") -> Path:
    """The episodes as an MCAP file (JSON messages): joints, tool poses and labels.
    ``tool_poses``: per episode (n, 4, 4) ``T_base_tool`` (optional)."""
    from mcap.writer import Writer

    _check(episodes)
    path = Path(out)
    schemas = {
        "joints": ("forkful.JointState", {"type": "object", "properties": {
            "name": {"type": "array", "items": {"type": "string"}},
            "position": {"type": "array", "items": {"type": "number"}},
            "episode": {"type": "integer"}}}),
        "pose": ("foxglove.PoseInFrame", {"type": "object", "properties": {
            "timestamp": {"type": "object"}, "frame_id": {"type": "string"},
            "pose": {"type": "object"}}}),
        "log": ("foxglove.Log", {"type": "object", "properties": {
            "timestamp": {"type": "object"}, "level": {"type": "integer"},
            "message": {"type": "string"}, "name": {"type": "string"},
            "file": {"type": "string"}, "line": {"type": "integer"}}}),
    }
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="forkful")
        ids = {k: writer.register_schema(name=n, encoding="jsonschema",
                                         data=json.dumps(s).encode()) for k, (n, s) in
               schemas.items()}
        channel = {"joints": writer.register_channel("/joint_states", "json", ids["joints"]),
                   "pose": writer.register_channel("/tool_pose", "json", ids["pose"]),
                   "log": writer.register_channel("/labels", "json", ids["log"])}

        def emit(kind: str, t: float, payload: dict[str, Any]) -> None:
            ns = round(t * 1e9)
            writer.add_message(channel[kind], log_time=ns, publish_time=ns,
                               data=json.dumps(payload).encode())

        clock = episodes[0].time_origin  # the recording's own time, to line up with its logs
        for k, e in enumerate(episodes):
            t0 = clock
            stamp = _time(t0)
            level = {True: 2, False: 4, None: 1}[e.success] if e.kind == "proposal" else 2
            emit("log", t0, {"timestamp": stamp, "level": level, "message": e.label_text(),
                             "name": "forkful", "file": e.kind, "line": k,
                             "episode": k, "success": e.success, "delta": e.delta,
                             "failure_intervals": e.failure_intervals, "reason": e.reason,
                             "proposal": e.proposal, "session": e.session,
                             "time_origin": e.time_origin})
            for i, (t, q) in enumerate(zip(e.times - e.times[0], e.q, strict=True)):
                emit("joints", t0 + t, {"name": list(joint_names),
                                        "position": [float(v) for v in q], "episode": k})
                if tool_poses is not None:
                    p, quat = matrix_to_pose(tool_poses[k][i])
                    ts = t0 + t
                    emit("pose", ts, {"timestamp": _time(ts),
                                      "frame_id": frame, "pose": {
                                          "position": dict(zip("xyz", map(float, p), strict=True)),
                                          "orientation": dict(zip("wxyz", map(float, quat),
                                                                  strict=True))}})
            clock = t0 + float(e.times[-1] - e.times[0]) + 1.0
        writer.finish()
    return path


def read_mcap(path: str | Path) -> list[Episode]:
    """The episodes of a file :func:`write_mcap` wrote (joints and labels)."""
    from mcap.reader import make_reader

    labels: dict[int, dict[str, Any]] = {}
    joints: dict[int, list[tuple[float, list[float]]]] = {}
    with Path(path).open("rb") as stream:
        for _schema, channel, message in make_reader(stream).iter_messages():
            data = json.loads(message.data)
            t = message.log_time * 1e-9
            if channel.topic == "/labels":
                labels[data["episode"]] = data
            elif channel.topic == "/joint_states":
                joints.setdefault(data["episode"], []).append((t, data["position"]))
    out = []
    for k in sorted(joints):
        lab = labels[k]
        t = np.array([s[0] for s in joints[k]])
        out.append(Episode(lab["file"], t - t[0], np.array([s[1] for s in joints[k]]),
                           lab["session"], lab["proposal"], lab["success"], lab["delta"],
                           lab["failure_intervals"], lab["reason"],
                           lab.get("time_origin", 0.0)))
    return out
