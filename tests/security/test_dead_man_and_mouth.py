"""Finding 3: only the client that started a hold-to-run motion keeps it alive, and
only an admin moves the mouth, within the arm's reach and no faster than a head."""

from __future__ import annotations

import subprocess

from server_process import FORKFUL, poll_json, ur5_wave_session


def test_only_the_starting_token_holds_the_dead_man_switch(server) -> None:
    admin = server.admin()
    sid = ur5_wave_session(admin, 20.0, wait_for_check=True)
    stranger = server.client(admin.post(f"/api/sessions/{sid}/share").json()["token"])
    made = subprocess.run([str(FORKFUL), "token", "create", "--data-dir", str(server.data_dir)],
                          capture_output=True, text=True, timeout=60, check=True)
    other_admin = server.client(made.stdout.strip().splitlines()[-1])
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        started = admin.post(f"/api/sessions/{sid}/proposals/0/execute",
                             json={"confirm": True, "hold_to_run": True})
        assert started.status_code == 202, started.text
        refused = stranger.post("/api/robots/ur5/heartbeat")
        assert refused.status_code == 403
        assert "only the client that started this motion" in refused.json()["detail"]
        assert other_admin.post("/api/robots/ur5/heartbeat").status_code == 403
        assert admin.post("/api/robots/ur5/heartbeat").status_code == 200
        # Nobody else's beats keep it going: without the owner's it stops by itself.
        motion = poll_json(admin, "/api/robots/ur5",
                           lambda r: r["driver"]["motion"]["state"] != "running")
        assert "client sent no heartbeat" in motion["driver"]["motion"]["reason"]
    finally:
        admin.post("/api/robots/ur5/disconnect")


def test_the_mouth_is_admin_only_bounded_and_physical(server) -> None:
    admin = server.admin()
    sid = admin.get("/api/sessions").json()[-1]["id"]
    labeler = server.client(admin.post(f"/api/sessions/{sid}/share").json()["token"])
    start = admin.post("/api/feeding/start", json={"robot": "ur5", "bites": 1,
                                                   "realtime": True})
    assert start.status_code == 201, start.text
    try:
        mouth = start.json()["mouth"]
        assert labeler.post("/api/feeding/mouth",
                            json={"position": mouth}).status_code == 403
        assert admin.post("/api/feeding/mouth",
                          json={"position": [1e300, 0, 0]}).status_code == 422
        far = admin.post("/api/feeding/mouth", json={"position": [2.5, 2.5, 2.5]})
        assert far.status_code == 422 and "beyond ur5's reach" in far.json()["detail"]
        jump = admin.post("/api/feeding/mouth",
                          json={"position": [mouth[0] - 0.6, mouth[1], mouth[2]]})
        assert jump.status_code == 422 and "cannot jump" in jump.json()["detail"]
        moved = admin.post("/api/feeding/mouth",
                           json={"position": [mouth[0] + 0.01, mouth[1], mouth[2]]})
        assert moved.status_code == 200, moved.text
        assert moved.json()["mouth"][0] == mouth[0] + 0.01
    finally:
        admin.post("/api/feeding/stop", json={"emergency": True})
