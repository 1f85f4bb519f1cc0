"""The feeding loop through the REST API and SSE, on a real server on loopback."""

from __future__ import annotations

import time

from server_process import listen_events, poll_json


def test_a_quick_run_finishes_and_logs_every_transition(server) -> None:
    admin = server.admin()
    assert admin.get("/api/feeding").json()["state"] == "idle"
    started = admin.post("/api/feeding/start", json={"bites": 1, "realtime": False})
    assert started.status_code == 201, started.text
    status = poll_json(admin, "/api/feeding", lambda s: not s["running"])
    assert status["state"] == "done" and status["grams_fed"] > 3.0
    assert [e["state"] for e in status["log"]] == [  # out of the home pose, spoon level
        "move_to_ready", "move_to_plate", "scoop", "check_spoon", "move_to_mouth",
        "wait_for_bite", "return", "done"]


def test_start_conflict_mouth_sse_and_stop(server) -> None:
    admin = server.admin()
    events, ready, thread = listen_events(
        server, "/api/feeding/events",
        lambda kind, data: kind == "state" and data["state"] == "stopped", timeout=30)
    assert ready.wait(10)
    assert admin.post("/api/feeding/start", json={"bites": 3}).status_code == 201
    again = admin.post("/api/feeding/start", json={"bites": 3})
    assert again.status_code == 409 and "already going" in again.json()["detail"]
    moved = admin.post("/api/feeding/mouth", json={"position": [0.28, -0.42, 0.42]})
    assert moved.status_code == 200 and moved.json()["mouth"] == [0.28, -0.42, 0.42]
    status = poll_json(admin, "/api/feeding", lambda s: s["state"] == "scoop", 30)
    assert status["running"] and status["target"]
    assert server.client().post("/api/feeding/stop").status_code == 401  # needs a token
    stopped = admin.post("/api/feeding/stop").json()
    assert stopped["state"] == "stopped" and not stopped["running"]
    q = stopped["q"]
    time.sleep(0.3)
    assert admin.get("/api/feeding").json()["q"] == q  # held
    thread.join(10)
    kinds = {k for k, _ in events}
    assert {"status", "state", "tick"} <= kinds
    assert [d["state"] for k, d in events if k == "state"][:3] == [
        "move_to_ready", "move_to_plate", "scoop"]


def test_estop_and_bad_requests(server) -> None:
    admin = server.admin()
    assert admin.post("/api/feeding/start", json={"bites": 2}).status_code == 201
    assert poll_json(admin, "/api/feeding", lambda s: s["running"], 30)["running"]
    assert admin.post("/api/feeding/stop", json={"emergency": True}).json()["state"] == (
        "estopped")
    bad = admin.post("/api/feeding/start", json={"robot": "r2d2"})
    assert bad.status_code == 422 and "'ur5'" in bad.json()["detail"]
    assert admin.post("/api/feeding/start", json={"bites": 0}).status_code == 422
    assert admin.post("/api/feeding/mouth", json={"position": [1, 2]}).status_code == 422
    assert admin.post("/api/feeding/start", json={"speed": 0.5}).status_code == 422


def test_a_start_holds_its_mouth_to_the_mouth_update_bounds(server) -> None:
    """Security round two, finding 6: the mouth given at start gets the bounds of
    ``/feeding/mouth`` (±3 m a coordinate) and the arm's reach; nothing runs when refused."""
    admin = server.admin()
    for mouth, said in (([1e308, 0, 0], "less than or equal to 3"),
                        ([2.9, 2.9, 2.9], "beyond ur5's reach"),
                        ([0.3, -0.4], "at least 3")):
        r = admin.post("/api/feeding/start", json={"mouth": mouth, "realtime": False})
        assert r.status_code == 422 and said in r.text, (mouth, r.text)
    assert admin.get("/api/feeding").json()["running"] is False
    ok = admin.post("/api/feeding/start", json={"mouth": [0.3, -0.45, 0.4], "bites": 1,
                                                 "realtime": False})
    assert ok.status_code == 201 and ok.json()["mouth"] == [0.3, -0.45, 0.4], ok.text
    poll_json(admin, "/api/feeding", lambda s: not s["running"])
