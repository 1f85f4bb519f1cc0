"""bench/server.py's floor (issue 33): the bare one-row POST a label is measured against,
and the capacity model it projects from the measured CPU a label."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from fastapi.testclient import TestClient

BENCH = Path(__file__).resolve().parents[2] / "bench"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(BENCH.parent / "tests"))  # server.py imports the test helpers
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCH.parent / "tests"))
    return module


def test_the_floor_writes_one_row_a_post(tmp_path: Path) -> None:
    floor = _module("floor_app")
    client = TestClient(floor.create(f"sqlite:///{tmp_path / 'floor.db'}"))
    assert client.get("/health").json() == {"status": "ok"}
    assert [client.post("/floor", json={"success": True}).json()["id"]
            for _ in range(3)] == [1, 2, 3]
    assert client.post("/floor", json={"success": "maybe"}).status_code == 422


def test_the_bare_samples_get_renders_one_stored_row(tmp_path: Path) -> None:
    """The floor's samples GET answers the 2000 x 5 samples it stored, as JSON, on SQLite
    and (the bench's store) PostgreSQL."""
    import numpy as np
    from postgres_fixture import postgres_server

    floor = _module("floor_app")
    with postgres_server() as url:
        for store in (url, f"sqlite:///{tmp_path / 'floor.db'}"):
            client = TestClient(floor.create(store))
            body = client.get("/floor/samples").json()
            positions = np.asarray(body["positions"])
            assert positions.shape == (2000, 5) and len(body["times"]) == 2000
            assert body["times"][:2] == [0.0, 0.01] and np.all(np.isfinite(positions))
            assert body["joint_names"] == ["q0", "q1", "q2", "q3", "q4"]


def test_the_capacity_model_shares_the_cores_as_a_label_does() -> None:
    server = _module("server")
    cap = server.capacity({"replica": 15.0, "postgres": 5.0, "clients": 3.0, "workers": 0.1})
    assert round(cap["labels_per_s_per_replica_core"], 6) == round(1000 / 15, 6)
    assert round(cap["labels_per_s_per_postgres_core"], 6) == 200
    eight = cap["machines"]["8"]
    assert round(eight["labels_per_s"], 6) == 400  # 8 cores x 1000 / (15 + 5) ms
    assert round(eight["replica_cores"], 6) == 6 and round(eight["postgres_cores"], 6) == 2


def test_the_psps_step_is_timed_alone_on_the_bench_demonstration() -> None:
    server = _module("server")
    step = server.psps_step(3, repeats=1)
    assert step["steps"] == 3 and 0 < step["cpu_ms_per_step"] < 1000


def test_the_floor_pass_measures_the_post_closed_loop_and_at_the_teaching_pace(
        tmp_path: Path) -> None:
    """floor_pass runs the floor app on uvicorn and counts every request of each loop:
    the closed-loop POSTs, the samples GETs and the paced POSTs (clients pausing between
    requests, as the teaching pass's do), each with its CPU a request."""
    server = _module("server")
    floor = server.floor_pass(f"sqlite:///{tmp_path / 'floor.db'}", tmp_path, clients=2,
                              requests=3, paced_clients=3, think=(0.01, 0.02),
                              paced_requests=2)
    assert floor["requests"] == 6 and floor["samples_get"]["requests"] == 6
    paced = floor["paced"]
    assert (paced["requests"], paced["clients"], paced["think_s"]) == (6, 3, [0.01, 0.02])
    for figures in (floor, floor["samples_get"], paced):
        assert figures["cpu_ms_per_request"] >= 0 and figures["requests_per_s"] > 0


def test_the_loop_routes_take_a_label_s_two_requests_as_the_thread_routes_do() -> None:
    """On PostgreSQL the floor's loop routes (a label's two bare requests as a replica
    takes them, on the event loop) write a row a POST and answer the same samples as the
    samples GET of a worker thread."""
    from postgres_fixture import postgres_server

    floor = _module("floor_app")
    with postgres_server() as url, TestClient(floor.create(url)) as client:
        ids = [client.post("/loop", json={"success": True}).json()["id"] for _ in range(3)]
        assert ids == sorted(set(ids)) and len(ids) == 3
        assert client.post("/floor", json={"success": True}).json()["id"] == ids[-1] + 1
        assert client.get("/loop/samples").json() == client.get("/floor/samples").json()
        assert client.post("/loop", json={"success": "maybe"}).status_code == 422


def test_the_floor_pass_on_postgresql_paces_a_label_s_two_requests_on_the_loop(
        tmp_path: Path) -> None:
    """On PostgreSQL the floor pass also runs the loop routes at the teaching pace, a
    POST and a samples GET a round, each round counted, with its CPU and PostgreSQL's."""
    from postgres_fixture import postgres_server

    server = _module("server")
    with postgres_server() as url:
        floor = server.floor_pass(url, tmp_path, clients=2, requests=3, paced_clients=3,
                                  think=(0.01, 0.02), paced_requests=2)
    label = floor["paced_label"]
    assert (label["requests"], label["clients"], label["think_s"]) == (6, 3, [0.01, 0.02])
    assert label["cpu_ms_per_request"] > 0 and label["postgres_cpu_ms_per_request"] >= 0


def test_a_process_s_cpu_counts_its_children_that_ended(tmp_path: Path) -> None:
    """cpu_seconds counts what a process's ended children spent (as a PostgreSQL
    backend's CPU is its postmaster's once its connection has closed), so a pass's
    figure cannot drop when a process it read first has gone by its last reading."""
    import subprocess

    server = _module("server")
    burn = ("import time\nt = time.process_time()\n"
            "while time.process_time() - t < 0.3: pass")
    with subprocess.Popen(
            [sys.executable, "-c", "import subprocess, sys, time\n"
             f"subprocess.run([sys.executable, '-c', {burn!r}], check=True)\n"
             "print('done', flush=True)\ntime.sleep(60)"],
            stdout=subprocess.PIPE, text=True) as parent:
        try:
            assert parent.stdout is not None and parent.stdout.readline().strip() == "done"
            assert server.cpu_seconds([parent.pid]) >= 0.3
        finally:
            parent.kill()
