"""Sessions and skills as datasets: LeRobot v3.0 (read back with pyarrow against the
format's schema) and MCAP (read back with the mcap reader) round-trip samples and labels."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from forkful.server.bootstrap import open_database
from forkful.server.config import Settings
from forkful.server.schemas.core import LabelCreate, SessionCreate
from forkful.server.services import dataset_files
from forkful.server.services.teaching_service import TeachingService
from forkful.teaching.formats.dataset_export import read_lerobot, read_mcap
from forkful.teaching.worlds.synthetic import kinesthetic_demo

FORKFUL = Path(sys.executable).with_name("forkful")


@pytest.fixture
def store(tmp_path: Path) -> tuple[TeachingService, int, Path]:
    data = tmp_path / "data"
    service = TeachingService(open_database(Settings(data_dir=data)))
    demo = service.add_demonstration(kinesthetic_demo(n=120, dof=5, robot="pepper_left_arm",
                                                      seed=2))
    session, _ = service.create_session(SessionCreate(demonstration_id=demo.id, delta0=0.01,
                                                      safety_check="off"))
    for n, ok in enumerate((True, True, False)):
        body = LabelCreate(success=ok, failure_intervals=[] if ok else [[1.0, 2.0]])
        service.label(session.id, n, body)
    return service, session.id, data


def _labels(episodes) -> list:
    return [(e.kind, e.proposal, e.success, e.delta, e.failure_intervals) for e in episodes]


def test_a_session_round_trips_through_lerobot(store, tmp_path: Path) -> None:
    service, sid, _ = store
    demo, episodes = dataset_files.gather(service, [sid])
    root = dataset_files.write(service, [sid], "lerobot", tmp_path / "ds", "scoop rice")
    info, back = read_lerobot(root)
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == len(episodes) == 5
    assert info["robot_type"] == "pepper_left_arm" and info["fps"] == pytest.approx(20.0)
    assert info["features"]["observation.state"]["names"] == list(demo.names)
    assert _labels(back) == _labels(episodes)
    assert [e.success for e in back] == [None, True, True, False, None]  # the last unlabelled
    assert back[3].failure_intervals == [[1.0, 2.0]]
    for a, b in zip(episodes, back, strict=True):
        np.testing.assert_allclose(b.q, a.q, atol=1e-6)  # float32 in the file
    # the format's schema (LeRobot v3.0): columns and types of data and episodes
    data = pq.read_schema(root / "data/chunk-000/file-000.parquet")
    assert data.field("observation.state").type == pa.list_(pa.float32(), 5)
    assert data.field("action").type == pa.list_(pa.float32(), 5)
    for name, kind in (("timestamp", pa.float32()), ("frame_index", pa.int64()),
                       ("episode_index", pa.int64()), ("index", pa.int64()),
                       ("task_index", pa.int64())):
        assert data.field(name).type == kind
    meta = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [m["length"] for m in meta] == [demo.n] * 5
    assert meta[1]["dataset_from_index"] == demo.n and meta[-1]["dataset_to_index"] == 5 * demo.n
    assert pq.read_table(root / "meta/tasks.parquet").to_pylist() == [
        {"task_index": 0, "task": "scoop rice"}]
    stats = json.loads((root / "meta/stats.json").read_text())
    assert set(stats["observation.state"]) == {"min", "max", "mean", "std", "count"}


def test_a_session_round_trips_through_mcap(store, tmp_path: Path) -> None:
    from mcap.reader import make_reader

    service, sid, _ = store
    _, episodes = dataset_files.gather(service, [sid])
    path = dataset_files.write(service, [sid], "mcap", tmp_path / "s.mcap", "scoop")
    back = read_mcap(path)
    assert _labels(back) == _labels(episodes)
    for a, b in zip(episodes, back, strict=True):
        np.testing.assert_allclose(b.q, a.q, atol=1e-12)
        np.testing.assert_allclose(b.times, a.times - a.times[0], atol=1e-6)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    topics = {c.topic for c in summary.channels.values()}
    assert topics == {"/joint_states", "/tool_pose", "/labels"}


def test_the_cli_and_the_api_write_the_same_dataset(store, tmp_path: Path) -> None:
    service, sid, data = store
    out = tmp_path / "cli.json"
    run = subprocess.run([str(FORKFUL), "export", str(sid), "--format", "json", "--out",
                          str(out), "--data-dir", str(data)], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    task = dataset_files.session_task(service, sid)
    body, media, _ = dataset_files.as_bytes(service, [sid], "json", task)
    assert media == "application/json" and json.loads(body) == json.loads(out.read_text())
    bad = subprocess.run([str(FORKFUL), "export", "999", "--out", str(tmp_path / "x"),
                          "--data-dir", str(data)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "999" in bad.stderr


def test_lerobotdataset_loads_it_where_lerobot_is_installed(store, tmp_path: Path) -> None:
    lerobot = pytest.importorskip("lerobot.datasets.lerobot_dataset",
                                  reason="lerobot (optional) is not installed")
    service, sid, _ = store
    root = dataset_files.write(service, [sid], "lerobot", tmp_path / "ds", "scoop")
    ds = lerobot.LeRobotDataset("local/forkful", root=root)
    assert ds.num_episodes == 5


def test_lerobot_reads_what_it_expects(store, tmp_path: Path) -> None:
    """Issue 32, files that real clients read: read as LeRobot reads a dataset (pandas for
    the tasks, a frame's task by its index), with a whole-number fps, features that match
    the data file, and ``next.*`` in LeRobot's meaning."""
    pd = pytest.importorskip("pandas")
    service, sid, _ = store
    _, episodes = dataset_files.gather(service, [sid])
    root = dataset_files.write(service, [sid], "lerobot", tmp_path / "ds", "scoop rice")
    info = json.loads((root / "meta/info.json").read_text())
    assert isinstance(info["fps"], int) and info["fps"] == 20
    tasks = pd.read_parquet(root / "meta/tasks.parquet")  # LeRobot's load_tasks
    data = pd.read_parquet(root / "data/chunk-000/file-000.parquet")
    assert {tasks.iloc[i].name for i in data["task_index"]} == {"scoop rice"}
    assert set(data.columns) == set(info["features"])
    for name, feature in info["features"].items():
        first = data[name].iloc[0]
        assert np.asarray(first).dtype == np.dtype(feature["dtype"]), name
        assert np.asarray(first).reshape(-1).shape == tuple(feature["shape"]), name
    done = data.groupby("episode_index")["next.done"].apply(list)
    success = data.groupby("episode_index")["next.success"].apply(list)
    for k, e in enumerate(episodes):
        assert done[k] == [False] * (len(e.times) - 1) + [True]
        ended_well = e.kind == "demonstration" or e.success is True
        assert success[k] == [False] * (len(e.times) - 1) + [ended_well], (k, e.kind)


def test_mcap_times_are_the_recordings_own(tmp_path: Path) -> None:
    """The first episode starts at the recording's time (here a ROS-style Unix time), so
    the file lines up with the robot's other logs in Foxglove."""
    from mcap.reader import make_reader

    service = TeachingService(open_database(Settings(data_dir=tmp_path / "data")))
    made = kinesthetic_demo(n=60, dof=5, robot="pepper_left_arm", seed=3)
    recorded = made.replace(times=made.times + 1_700_000_000.25)
    demo = service.add_demonstration(recorded)
    session, _ = service.create_session(SessionCreate(demonstration_id=demo.id, delta0=0.01,
                                                      safety_check="off"))
    path = dataset_files.write(service, [session.id], "mcap", tmp_path / "s.mcap", "scoop")
    with path.open("rb") as f:
        times = [m.log_time for _, c, m in make_reader(f).iter_messages()
                 if c.topic == "/joint_states"]
    assert times[0] == round(1_700_000_000.25 * 1e9)
    assert times[len(made.times) - 1] == pytest.approx(
        round((1_700_000_000.25 + made.times[-1] - made.times[0]) * 1e9), abs=1000)
    back = read_mcap(path)
    assert back[0].time_origin == pytest.approx(1_700_000_000.25)
