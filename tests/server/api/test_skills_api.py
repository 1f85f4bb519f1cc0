"""The skill routes over a live server: create, read, versions, promote, rollback,
transfer, execute behind the proposal's gates, and every bad input a clear 4xx."""

from __future__ import annotations

import numpy as np
import pytest
from server_process import LiveServer, label, poll_json, ur5_wave_session


def _ur5_skill(server: LiveServer, name: str) -> tuple[dict, int]:
    """A skill from a UR5 base sweep (safe), and a session improving it."""
    admin = server.admin()
    sid = ur5_wave_session(admin, 4.0, wait_for_check=True)
    demo_id = admin.get(f"/api/sessions/{sid}").json()["demonstration_id"]
    created = admin.post("/api/skills", json={"name": name, "demonstration_id": demo_id})
    assert created.status_code == 201, created.text
    return created.json(), sid


def test_a_skill_is_made_from_a_demonstration_and_read_back(server: LiveServer) -> None:
    skill, _ = _ur5_skill(server, "sweep")
    assert skill["robot"] == "ur5" and skill["kind"] == "joint"
    assert skill["current_version"] == 1 and len(skill["versions"]) == 1
    v1 = skill["current"]
    assert v1["origin"] == "demonstration" and v1["saved"] == 0.0
    assert v1["safety"] == "safe"  # checked in simulation when it was made
    client = server.client()  # reading is open
    assert client.get(f"/api/skills/{skill['id']}").json()["name"] == "sweep"
    assert [s["id"] for s in client.get("/api/skills", params={"robot": "ur5"}).json()
            if s["name"] == "sweep"] == [skill["id"]]
    full = client.get(f"/api/skills/{skill['id']}/versions/1").json()
    demo = client.get(f"/api/demonstrations/{v1['demonstration_id']}").json()
    assert np.allclose(full["positions"], demo["positions"])  # the taught joints, as taught
    assert len(full["tool_path"]) == len(full["times"])
    # The tool path is stored in the task frame: its deepest point lies just above it.
    assert min(p[2] for p in full["tool_path"]) == pytest.approx(0.004, abs=1e-6)


def test_promote_adds_a_version_and_rollback_goes_back(server: LiveServer) -> None:
    skill, sid = _ur5_skill(server, "sweep to promote")
    admin = server.admin()
    refused = admin.post(f"/api/sessions/{sid}/promote", json={"skill_id": skill["id"]})
    assert refused.status_code == 409 and "no successful proposal" in refused.json()["detail"]
    assert label(admin, sid, 0, {"success": False}).status_code == 200
    failed = admin.post(f"/api/sessions/{sid}/promote",
                        json={"skill_id": skill["id"], "proposal": 0})
    assert failed.status_code == 409 and "a failure" in failed.json()["detail"]
    assert label(admin, sid, 1, {"success": True}).status_code == 200
    session = admin.get(f"/api/sessions/{sid}").json()
    promoted = admin.post(f"/api/sessions/{sid}/promote", json={"skill_id": skill["id"],
                                                                 "note": "smoother"})
    assert promoted.status_code == 200, promoted.text
    body = promoted.json()
    v2 = body["current"]
    assert body["current_version"] == 2 and v2["proposal"] == 1 and v2["note"] == "smoother"
    assert v2["roughness"] == pytest.approx(session["best_roughness"])
    assert v2["baseline_roughness"] == pytest.approx(session["demo_roughness"])
    assert v2["saved"] == pytest.approx(1 - session["best_roughness"] / session["demo_roughness"])
    assert v2["safety"] == "safe" and v2["promoted_by"] is not None
    assert sid in body["sessions"]
    again = admin.post(f"/api/sessions/{sid}/promote", json={}).json()  # its skill now
    assert again["current_version"] == 2 and len(again["versions"]) == 2  # no second copy
    back = admin.post(f"/api/skills/{skill['id']}/rollback", json={})
    assert back.status_code == 200 and back.json()["current_version"] == 1
    assert [e["action"] for e in back.json()["log"]] == ["create", "promote", "rollback"]
    assert back.json()["log"][-1]["from"] == 2 and back.json()["log"][-1]["to"] == 1
    first = admin.post(f"/api/skills/{skill['id']}/rollback", json={})
    assert first.status_code == 409 and "version 1" in first.json()["detail"]
    forward = admin.post(f"/api/skills/{skill['id']}/rollback", json={"version": 2})
    assert forward.json()["current_version"] == 2


def test_a_new_skill_can_be_named_at_promotion(server: LiveServer) -> None:
    admin = server.admin()
    sid = ur5_wave_session(admin, 3.0, wait_for_check=True)
    assert label(admin, sid, 0, {"success": True}).status_code == 200
    unnamed = admin.post(f"/api/sessions/{sid}/promote", json={})
    assert unnamed.status_code == 409 and "skill_name" in unnamed.json()["detail"]
    named = admin.post(f"/api/sessions/{sid}/promote", json={"skill_name": "wave hello"})
    assert named.status_code == 200, named.text
    body = named.json()
    assert body["name"] == "wave hello" and body["current_version"] == 2
    assert [v["origin"] for v in body["versions"]] == ["demonstration", "proposal"]
    clash = admin.post(f"/api/sessions/{sid}/promote", json={"skill_name": "wave hello"})
    assert clash.status_code == 200  # its own skill now: the same promotion again


def test_a_version_executes_only_behind_the_gates(server: LiveServer) -> None:
    skill, _ = _ur5_skill(server, "sweep to run")
    admin = server.admin()
    path = f"/api/skills/{skill['id']}/versions/1/execute"
    assert admin.post(path, json={"confirm": True}).status_code == 404  # no driver yet
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        unconfirmed = admin.post(path, json={})
        assert unconfirmed.status_code == 422 and "confirm" in unconfirmed.json()["detail"]
        assert server.client().post(path, json={"confirm": True}).status_code == 401
        other = admin.post(path, json={"confirm": True, "robot": "kinova_mico"})
        assert other.status_code == 409 and "transfer" in other.json()["detail"]
        assert admin.post(f"/api/skills/{skill['id']}/versions/9/execute",
                          json={"confirm": True}).status_code == 404
        sample = next(s for s in admin.get("/api/skills", params={"robot": "ur5"}).json()
                      if s["name"] == "scoop")
        pose = admin.post(f"/api/skills/{sample['id']}/versions/1/execute",
                          json={"confirm": True})
        assert pose.status_code == 409 and "tool poses" in pose.json()["detail"]
        started = admin.post(path, json={"confirm": True})
        assert started.status_code == 202, started.text
        done = poll_json(admin, "/api/robots/ur5", lambda r: r["driver"]["motion"]
                         and r["driver"]["motion"]["state"] != "running", limit_s=60)
        assert done["driver"]["motion"]["state"] == "done", done["driver"]
        full = admin.get(f"/api/skills/{skill['id']}/versions/1").json()
        assert np.allclose(done["driver"]["q"], full["positions"][-1], atol=0.01)  # at its end
    finally:
        admin.post("/api/robots/ur5/disconnect")


def test_an_unsafe_version_does_not_execute(server: LiveServer) -> None:
    admin = server.admin()
    t = np.arange(40) / 20.0
    q = np.tile([0.0, -1.57, 1.57, -1.57, -1.57, 0.0], (40, 1))
    q[20:, 0] = 2.5  # a jump of 2.5 rad in 50 ms: far over the base joint's speed limit
    demo = admin.post("/api/demonstrations", json={"robot": "ur5", "times": t.tolist(),
                                                   "positions": q.tolist()}).json()["id"]
    skill = admin.post("/api/skills", json={"name": "lunge", "demonstration_id": demo}).json()
    assert skill["current"]["safety"] == "unsafe" and skill["current"]["safety_reason"]
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        run = admin.post(f"/api/skills/{skill['id']}/versions/1/execute",
                         json={"confirm": True})
        assert run.status_code == 409 and "simulation check" in run.json()["detail"]
    finally:
        admin.post("/api/robots/ur5/disconnect")


def test_bad_skill_requests_are_clear_4xx(server: LiveServer) -> None:
    admin = server.admin()
    client = server.client()
    assert client.post("/api/skills", json={"name": "x", "demonstration_id": 1}
                       ).status_code == 401
    assert admin.post("/api/skills", json={"name": "", "demonstration_id": 1}
                      ).status_code == 422
    assert admin.post("/api/skills", json={"name": "x", "demonstration_id": 99999}
                      ).status_code == 404
    assert admin.post("/api/skills", json={"name": "x", "demonstration_id": 1,
                                           "frame": [0, 0, 0, 2, 0, 0, 0]}).status_code == 422
    assert admin.post("/api/skills", json={"name": "x", "demonstration_id": 1,
                                           "frame": [0, 0, 0]}).status_code == 422
    assert client.get("/api/skills/0").status_code == 422
    assert client.get("/api/skills/123456").status_code == 404
    assert client.get(f"/api/skills/{2**60}").status_code == 422
    sample = client.get("/api/skills").json()[0]
    missing = client.get(f"/api/skills/{sample['id']}/versions/7")
    assert missing.status_code == 404 and "1..1" in missing.json()["detail"]
    assert admin.post(f"/api/skills/{sample['id']}/rollback",
                      json={"version": 5}).status_code == 404
    assert admin.post("/api/sessions/99999/promote", json={}).status_code == 404
    assert admin.post(f"/api/skills/{sample['id']}/transfer",
                      json={"robot": "r2d2"}).status_code == 422
    same = admin.post(f"/api/skills/{sample['id']}/transfer", json={"robot": sample["robot"]})
    assert same.status_code == 409
    bad_teacher = admin.post("/api/sessions", json={"demonstration_id": 1, "safety_check": "off",
                                                    "teacher": {"food": "rice"}})
    assert bad_teacher.status_code == 409 and "safety_check" in bad_teacher.json()["detail"]
    assert admin.post("/api/sessions", json={"demonstration_id": 1,
                                             "teacher": {"food": "soup"}}).status_code == 422
