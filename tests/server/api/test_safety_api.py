"""The simulation safety check through the REST API, on a real server on loopback."""

from __future__ import annotations

import numpy as np
from server_process import poll_json

HOME = [1.2, 0.3, -1.2, -0.6, 0.0]


def _jerk_body() -> dict:
    """Shoulder pitch drops 1.2 rad in 0.3 s: unsafe for Pepper (2 rad/s²) at any small δ."""
    t = np.arange(200) / 50.0
    q = np.tile(HOME, (200, 1))
    q[:, 0] = 1.2 - 1.2 * np.clip((t - 1.0) / 0.3, 0, 1)
    return {"robot": "pepper_left_arm", "times": t.tolist(), "positions": q.tolist(),
            "name": "jerk"}


def test_unsafe_proposals_fail_in_simulation_without_asking(server) -> None:
    admin = server.admin()
    demo = admin.post("/api/demonstrations", json=_jerk_body()).json()
    created = admin.post("/api/sessions", json={"demonstration_id": demo["id"],
                                                "max_iterations": 2})
    assert created.status_code == 201, created.text
    body = created.json()
    assert body["safety_check"] == "auto" and body["proposal"]["safety"] == "checking"
    session = poll_json(admin, f"/api/sessions/{body['id']}", lambda s: s["state"] == "done",
                        limit_s=120)
    assert session["state"] == "done" and session["iteration"] == 2
    for p in session["history"]:
        assert p["label"] is False and p["reason"] == "simulation"
        assert p["safety"] == "unsafe" and "exceeds 2.0 rad/s²" in p["safety_reason"]
    proposal = admin.get(f"/api/sessions/{body['id']}/proposals/0").json()
    assert proposal["safety_reason"].startswith("LShoulderPitch exceeds")


def test_warn_mode_and_switching_the_check(server) -> None:
    admin = server.admin()
    demo = admin.post("/api/demonstrations", json=_jerk_body()).json()
    sid = admin.post("/api/sessions", json={"demonstration_id": demo["id"],
                                            "safety_check": "warn"}).json()["id"]
    session = poll_json(admin, f"/api/sessions/{sid}",
                        lambda s: s["current_proposal"]["safety"] != "checking", limit_s=120)
    assert session["current_proposal"]["safety"] == "unsafe" and session["iteration"] == 0
    assert server.client().patch(f"/api/sessions/{sid}",
                                 json={"safety_check": "off"}).status_code == 401
    bad = admin.patch(f"/api/sessions/{sid}", json={"safety_check": "maybe"})
    assert bad.status_code == 422 and "'auto', 'warn' or 'off'" in bad.json()["detail"]
    switched = admin.patch(f"/api/sessions/{sid}", json={"safety_check": "auto"})
    assert switched.status_code == 200 and switched.json()["safety_check"] == "auto"
    session = poll_json(admin, f"/api/sessions/{sid}", lambda s: s["iteration"] >= 1,
                        limit_s=120)
    assert session["history"][0]["reason"] == "simulation"
    assert admin.patch("/api/sessions/999999", json={"name": "x"}).status_code == 404
