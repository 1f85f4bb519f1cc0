"""The plating task through the REST API and SSE, on a real server on loopback."""

from __future__ import annotations

from pathlib import Path

from server_process import listen_events, poll_json


def test_a_run_through_the_api_plates_and_shows_its_frame(server) -> None:
    admin = server.admin()
    assert admin.get("/api/plating").json()["state"] == "idle"
    assert server.client().get("/api/plating/frame").status_code == 404  # none yet
    assert server.client().post("/api/plating/start", json={}).status_code == 401
    started = admin.post("/api/plating/start", json={"slices": 2, "seed": 1,
                                                     "realtime": False})
    assert started.status_code == 201, started.text
    again = admin.post("/api/plating/start", json={"slices": 2})
    assert again.status_code in (201, 409)  # 409 while the first is going
    status = poll_json(admin, "/api/plating", lambda s: not s["running"], 120)
    assert status["state"] == "done" and status["placed"] == 2, status["log"][-3:]
    assert status["skill"].startswith("pickup v1 (skill ") and status["plan"]["tip_path"]
    assert [s["kind"] for s in status["served"]] == ["tomato", "mozzarella"]
    assert status["outcomes"]["placed"] == 2 == len(status["attempts"])
    states = [e["state"] for e in status["log"]]
    assert {"look", "locate", "plan", "approach", "turn", "lift", "carry", "release"} <= set(
        states)
    frame = server.client().get("/api/plating/frame")
    assert frame.status_code == 200 and frame.content[:8] == b"\x89PNG\r\n\x1a\n"


def test_stop_sse_and_bad_requests(server) -> None:
    admin = server.admin()
    events, ready, thread = listen_events(
        server, "/api/plating/events",
        lambda kind, data: kind == "state" and data["state"] in ("stopped", "estopped"))
    assert ready.wait(10)
    assert admin.post("/api/plating/start", json={"slices": 2}).status_code == 201
    poll_json(admin, "/api/plating", lambda s: s["state"] in ("approach", "turn"), 180)
    assert server.client().post("/api/plating/stop").status_code == 401  # needs a token
    stopped = admin.post("/api/stop").json()  # the big STOP stops plating too
    assert stopped["plating"] == "estopped"
    thread.join(20)
    assert {"status", "state", "frame"} <= {k for k, _ in events}
    for body in ({"slices": 0}, {"slices": 9}, {"pattern": "spiral"}, {"ring_radius": 1.0},
                 {"seed": -1}, {"rotation": "yes"}, {"nonsense": 1}):
        bad = admin.post("/api/plating/start", json=body)
        assert bad.status_code == 422, (body, bad.text)
    rim = admin.post("/api/plating/start", json={"pattern": "row", "row_spacing": 0.08})
    assert rim.status_code == 422 and "rim" in rim.json()["detail"]


def test_a_pickup_in_the_role_that_plans_nowhere_is_refused_at_start(
        server, shared_data: Path) -> None:
    """Issue 30, finding 6: the Niryo One's pickup role given a recording that cannot be
    carried to the UR5 anywhere on the board: the start says where and why, and the
    sample is used again once it is back in the role."""
    admin = server.admin()
    file = shared_data / "demonstrations/niryo_one/short_fork_stab.txt"
    demo = admin.post("/api/demonstrations", files={"file": (file.name, file.read_bytes())},
                      data={"format": "text", "kind": "pose", "robot": "niryo_one",
                            "source": "kinesthetic"})
    assert demo.status_code == 201, demo.text
    stab = admin.post("/api/skills", json={"name": "stab", "demonstration_id": demo.json()["id"]})
    assert stab.status_code == 201, stab.text
    sample = next(r for r in admin.get("/api/robots/niryo_one/roles").json()
                  if r["role"] == "pickup")["skill_id"]
    assert admin.put("/api/robots/niryo_one/roles/pickup",
                     json={"skill_id": stab.json()["id"]}).status_code == 200
    try:
        refused = admin.post("/api/plating/start", json={"slices": 2, "realtime": False})
        assert refused.status_code == 422, refused.text
        detail = refused.json()["detail"]
        assert "'stab v1' cannot be carried to the UR5 anywhere on the board" in detail
        assert "at (0.550, -0.300) m:" in detail
        assert admin.get("/api/plating").json()["running"] is False
    finally:
        admin.put("/api/robots/niryo_one/roles/pickup", json={"skill_id": sample})
