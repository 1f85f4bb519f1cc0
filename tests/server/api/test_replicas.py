"""Two ``forkful serve`` replicas and one ``forkful worker`` over one PostgreSQL, as the
compose deployment runs them (without docker).

Nothing correct may depend on which replica a request lands on: labels taken on
alternate replicas keep one δ sequence, an event stream on one replica hears the
other's labels in commit order, and racing labels on both give one answer. Safety
checks and jobs run on the worker: a job submitted on one replica streams its
progress on the other, a job whose process dies is tried again, one that overruns
its limit is ended.
"""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from postgres_fixture import postgres_server
from server_process import LiveServer, label, listen_events, live_worker, poll_json

from forkful.server.schemas.core import SessionCreate, TeacherCreate
from forkful.server.services.teaching_service import TeachingService
from forkful.server.storage.database import Database


@pytest.fixture(scope="module")
def replicas(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[LiveServer, ...]]:
    try:
        cm = postgres_server()
        url = cm.__enter__()
    except RuntimeError as exc:
        pytest.skip(f"PostgreSQL could not be started here: {exc}")
    first = LiveServer(tmp_path_factory.mktemp("replica-a"), database_url=url).start()
    second = LiveServer(tmp_path_factory.mktemp("replica-b"), database_url=url)
    second.admin_token = first.admin_token  # one store, one set of tokens
    second.start()
    worker = live_worker(url, tmp_path_factory.mktemp("worker") / "worker.log")
    # Its sweep comes every 5 s (half this), not every 30: a test of what the sweep
    # does waits for one sweep, not for a clock. Its heartbeat, every 10/6 s, stays well
    # inside the second worker's 6 s limit in the last test.
    worker.env["FORKFUL_QUEUE_STALLED_S"] = "10"
    worker.start()
    try:
        yield first, second
    finally:
        worker.stop()
        second.stop()
        first.stop()
        cm.__exit__(None, None, None)


def _session(admin, **extra) -> int:
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    made = admin.post("/api/sessions", json={"demonstration_id": demo, "delta0": 0.1,
                                             "max_iterations": 6, **extra})
    assert made.status_code == 201, made.text
    return made.json()["id"]


def test_both_replicas_listen_and_see_the_worker(replicas) -> None:
    for replica in replicas:
        # The worker says it is there once it has started: wait for that, not a clock.
        health = poll_json(replica.client(), "/api/health", lambda h: h["workers"] >= 1)
        assert (health["database"], health["events"]) == ("postgresql", "listening")
        assert health["jobs"] == "queue" and health["workers"] >= 1


def test_alternate_labels_keep_one_delta_sequence_and_stream_everywhere(replicas) -> None:
    a, b = replicas
    sid = _session(a.admin())
    # A tablet on replica B, watching; it must hear every label, the ones taken on A too.
    events, ready, thread = listen_events(
        b, f"/api/sessions/{sid}/events",
        lambda kind, data: kind == "label" and data["session"]["state"] == "done")
    assert ready.wait(20)
    deltas, taken_on = [], []
    for i in range(6):
        replica = replicas[i % 2]
        with replica.admin() as c:
            cur = c.get(f"/api/sessions/{sid}").json()["current_proposal"]
            deltas.append(cur["delta"])
            r = label(c, sid, cur["n"], {"success": cur["delta"] <= 0.155})
            assert r.status_code == 200, r.text
            taken_on.append(replica.port)
    thread.join(30)
    assert deltas == [0.1, 0.2, 0.15, 0.175, 0.1625, 0.15625]  # what one process gives
    state = b.client().get(f"/api/sessions/{sid}").json()
    assert (state["delta_min"], state["delta_max"], state["state"]) == (0.15, 0.15625, "done")
    assert a.client().get(f"/api/sessions/{sid}").json() == state
    heard = [data["labelled"] for kind, data in events if kind == "label"]
    assert heard == [0, 1, 2, 3, 4, 5]  # in commit order, half of them taken on A
    assert len(set(taken_on)) == 2


def test_racing_labels_on_both_replicas_give_one_answer(replicas) -> None:
    a, b = replicas
    sid = _session(a.admin())

    def one(i: int) -> tuple[int, bool]:
        with replicas[i % 2].admin() as c:
            r = label(c, sid, 0, {"success": True})
            return r.status_code, r.json()["replayed"]

    with ThreadPoolExecutor(12) as pool:
        results = list(pool.map(one, range(12)))
    assert all(code == 200 for code, _ in results)
    assert sum(not replayed for _, replayed in results) == 1
    history = b.client().get(f"/api/sessions/{sid}").json()["history"]
    assert [p["label"] for p in history] == [True, None]


def test_a_safety_verdict_reaches_the_other_replica(replicas) -> None:
    a, b = replicas
    sid = _session(a.admin(), safety_check="auto")
    events, ready, thread = listen_events(
        b, f"/api/sessions/{sid}/events", lambda kind, data: kind == "label")
    assert ready.wait(20)
    with a.admin() as c:
        r = label(c, sid, 0, {"success": True})  # waits for A's check of proposal 0
        assert r.status_code == 200, r.text
    thread.join(60)
    kinds = [kind for kind, _ in events]
    assert kinds[0] == "state" and kinds[-1] == "label"
    assert set(kinds[1:-1]) <= {"safety"}


def test_a_check_its_teacher_never_answered_is_answered_by_the_workers_sweep(
        replicas) -> None:
    """A worker that stopped between a proposal's check and its automatic teacher's
    answer left the session waiting, with nothing in the queue: the sweep queues the
    answer, and the teacher takes the session on to done."""
    a, _ = replicas
    db = Database(a.database_url)
    try:
        service = TeachingService(db)
        service.on_proposal = None  # nothing queued, as if the worker stopped after the check
        demo = a.admin().get("/api/demonstrations").json()[0]["id"]
        session, _ = service.create_session(SessionCreate(
            demonstration_id=demo, delta0=0.1, max_iterations=2, teacher=TeacherCreate()))
        service.record_safety(session.id, 0, True)
        assert (session.id, 0) in service.unanswered_by_teacher()
    finally:
        db.dispose()
    done = poll_json(a.admin(), f"/api/sessions/{session.id}",
                     lambda s: s["state"] == "done", limit_s=180, every_s=0.5)
    assert done["state"] == "done", done["state"]
    assert done["history"][0]["reason"] == "simulated teacher"  # the one it had missed


def _job_done(client, job_id: int, limit_s: float = 300) -> dict:
    return poll_json(client, f"/api/jobs/{job_id}",
                     lambda j: j["state"] in ("done", "failed"), limit_s=limit_s, every_s=0.2)


def test_a_job_submitted_on_one_replica_runs_on_the_worker_and_streams_on_the_other(
        replicas) -> None:
    a, b = replicas
    events, ready, thread = listen_events(
        b, "/api/jobs/events", lambda kind, data: kind in ("done", "failed"))
    assert ready.wait(20)
    assert events[0][1]["runner"] == "queue" and events[0][1]["workers"] >= 1
    made = a.admin().post("/api/jobs/workspace-maps", json={"robot": "ur5", "resolution": 0.2,
                                                            "rotations": 4})
    assert made.status_code == 202 and made.json()["runner"] == "queue", made.text
    done = _job_done(b.client(), made.json()["id"])
    thread.join(30)
    assert done["state"] == "done", done
    kinds = [kind for kind, data in events[1:] if data["id"] == done["id"]]
    assert kinds[0] == "queued" and kinds[-1] == "done" and "progress" in kinds
    assert done["result"]["stats"]["with_rotation"]["feasible_area_m2"] > 0


def _running_map(admin, resolution: float) -> tuple[dict, int]:
    """A MICO workspace map submitted and seen running: the job, and its process id."""
    made = admin.post("/api/jobs/workspace-maps", json={
        "robot": "kinova_mico", "resolution": resolution, "rotations": 4}).json()
    running = poll_json(admin, f"/api/jobs/{made['id']}",
                        lambda j: j["state"] == "running", limit_s=120, every_s=0.05)
    assert running["state"] == "running" and running["attempts"] == 1, running
    return made, int(running["worker"].rsplit(":", 1)[1])  # "host:pid"


def test_a_job_whose_process_dies_is_tried_again(replicas) -> None:
    import os
    import signal

    a, _ = replicas
    admin = a.admin()
    made, job_pid = _running_map(admin, 0.1)
    os.kill(job_pid, signal.SIGKILL)
    done = _job_done(admin, made["id"], limit_s=600)
    assert done["state"] == "done" and done["attempts"] == 2, done


def test_a_job_past_its_limit_is_ended_and_failed(replicas) -> None:
    a, _ = replicas
    admin = a.admin()
    # A 2 cm MICO map takes over 30 s on a quiet machine: it cannot finish in 10 s.
    made = admin.post("/api/jobs/workspace-maps", json={
        "robot": "kinova_mico", "resolution": 0.02, "timeout_s": 10}).json()
    done = _job_done(admin, made["id"], limit_s=300)
    assert done["state"] == "failed" and "10 s limit" in done["error"], done
    assert done["attempts"] == 1  # an overrun is not tried again


def _loaded(pid: int, name: str) -> list[str]:
    """The files mapped into process ``pid`` whose name contains ``name``."""
    maps = Path(f"/proc/{pid}/maps").read_text().splitlines()
    return sorted({line.split()[-1] for line in maps if name in line.rsplit("/", 1)[-1]})


def test_replicas_that_taught_and_ran_jobs_carry_no_pybullet(replicas) -> None:
    """By here both replicas have taken labels, waited for the worker's simulation checks,
    and submitted jobs the worker ran: none of it loaded PyBullet into an API process
    (the next test starts a live feeding run, which does)."""
    for replica in replicas:
        assert replica.proc is not None
        assert _loaded(replica.proc.pid, "pybullet") == []
        assert _loaded(replica.proc.pid, "python") != []  # the check reads a real map


def test_a_run_on_one_replica_is_answered_for_by_the_other(replicas) -> None:
    """A feeding run lives in replica A; every request about it works on B as well:
    its status, a second start (refused), the mouth moving (forwarded to A, and A's
    own checks answer), and its stop."""
    a, b = replicas
    with a.admin() as ca, b.admin() as cb:
        started = ca.post("/api/feeding/start", json={"bites": 20, "realtime": True})
        assert started.status_code == 201, started.text
        seen = poll_json(cb, "/api/feeding", lambda s: s["running"] and s["mouth"], 60)
        assert seen["robot"] == "ur5" and seen["bites"] == 20
        again = cb.post("/api/feeding/start", json={"bites": 1})
        assert again.status_code == 409 and "another server process" in again.text

        mouth = [round(x + 0.01, 4) for x in seen["mouth"]]
        moved = cb.post("/api/feeding/mouth", json={"position": mouth})
        assert moved.status_code == 200, moved.text
        assert moved.json()["mouth"] == pytest.approx(mouth)  # A's status, from A
        assert ca.get("/api/feeding").json()["mouth"] == pytest.approx(mouth)
        far = cb.post("/api/feeding/mouth", json={"position": [2.5, 0.0, 0.3]})
        assert far.status_code == 422 and "beyond ur5's reach" in far.text  # A's check

        stopped = cb.post("/api/feeding/stop", json={"emergency": False})
        assert stopped.status_code == 200, stopped.text
        assert not stopped.json()["running"] and stopped.json()["state"] == "stopped"
        assert not ca.get("/api/feeding").json()["running"]
        assert not poll_json(cb, "/api/feeding", lambda s: not s["running"], 10)["running"]


def test_the_camera_frame_of_a_plating_run_on_one_replica_is_served_by_the_other(
        replicas) -> None:
    a, b = replicas
    with a.admin() as ca, b.admin() as cb:
        assert ca.post("/api/plating/start", json={"realtime": True}).status_code == 201
        poll_json(ca, "/api/plating", lambda s: s["detections"], 120)
        frame = cb.get("/api/plating/frame")
        assert frame.status_code == 200 and frame.content.startswith(b"\x89PNG"), frame.text
        assert frame.headers["content-type"] == "image/png"
        assert cb.post("/api/plating/stop", json={}).json()["running"] is False
    assert not a.client().get("/api/plating").json()["running"]


def test_stop_on_one_replica_stops_a_run_on_the_other(replicas) -> None:
    a, b = replicas
    with a.admin() as c:
        assert c.post("/api/feeding/start", json={"bites": 3}).status_code == 201
        assert poll_json(c, "/api/feeding", lambda s: s["running"], 60)["running"]
    with b.admin() as c:  # B runs nothing itself: the run is A's
        assert c.post("/api/stop", json={"emergency": False}).status_code == 200
    status = poll_json(a.client(), "/api/feeding", lambda s: not s["running"], 30)
    assert status["state"] == "estopped" and not status["running"], status["state"]


def test_serve_workers_runs_processes_that_share_the_store(replicas, tmp_path) -> None:
    """``forkful serve --workers 2``: two server processes on one port, over the same
    PostgreSQL as the replicas: what either takes, the others hear."""
    a, _ = replicas
    url = a.database_url
    many = LiveServer(tmp_path / "many", database_url=url, args=["--workers", "2"])
    many.admin_token = a.admin_token
    many.start()
    try:
        children = [p for p in Path("/proc").glob("[0-9]*/stat")
                    if _parent(p) == many.proc.pid and b"python" in _cmdline(p.parent)]
        assert len(children) >= 2, children  # uvicorn's two server processes
        sid = _session(many.admin())
        events, ready, thread = listen_events(
            a, f"/api/sessions/{sid}/events", lambda kind, data: kind == "label")
        assert ready.wait(20)
        with many.admin() as c:
            assert label(c, sid, 0, {"success": True}).status_code == 200
        thread.join(30)
        assert [d["labelled"] for k, d in events if k == "label"] == [0]
    finally:
        many.stop()
    sqlite = LiveServer(tmp_path / "one", args=["--workers", "2"])
    with pytest.raises(RuntimeError, match="needs a PostgreSQL store"):
        sqlite.start(timeout=60)


def _parent(stat: Path) -> int:
    try:
        return int(stat.read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return -1


def _cmdline(proc: Path) -> bytes:
    try:
        return (proc / "cmdline").read_bytes()
    except OSError:
        return b""


def test_a_dead_workers_job_is_taken_over_by_another(replicas, tmp_path) -> None:
    """Last in this module: it kills the module's worker. A job running on it is queued
    again by a second worker once the first's heartbeat is older than its limit."""
    import os
    import signal

    a, _ = replicas
    admin = a.admin()
    made, job_pid = _running_map(admin, 0.05)
    worker_pid = _parent(Path(f"/proc/{job_pid}/stat"))
    second = live_worker(a.database_url, tmp_path / "second.log")
    second.env["FORKFUL_QUEUE_STALLED_S"] = "6"
    second.start()
    try:
        os.kill(worker_pid, signal.SIGKILL)  # the worker itself; its job process follows
        done = poll_json(admin, f"/api/jobs/{made['id']}",
                         lambda j: j["state"] in ("done", "failed"), limit_s=300, every_s=0.2)
        assert done["state"] == "done" and done["attempts"] == 2, done
        assert int(done["worker"].rsplit(":", 1)[1]) != job_pid
    finally:
        second.stop()
