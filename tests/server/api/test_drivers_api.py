"""Connected robots through the REST API: drivers, recording, executing, STOP."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest
from server_process import poll_json

from forkful.robots.drivers.niryo_emulator import NiryoFirmwareEmulator

UR5_HOME = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]


def _ur5_session(admin: httpx.Client, wave: float = 0.1) -> int:
    t = np.arange(80) / 20.0
    q = np.tile(UR5_HOME, (80, 1))
    q[:, 0] = wave * np.sin(t)
    demo = admin.post("/api/demonstrations", json={"robot": "ur5", "times": t.tolist(),
                                                   "positions": q.tolist(), "name": "ur5 wave"})
    assert demo.status_code == 201, demo.text
    sid = admin.post("/api/sessions", json={"demonstration_id": demo.json()["id"]}).json()["id"]
    poll_json(admin, f"/api/sessions/{sid}",
              lambda s: s["current_proposal"]["safety"] != "checking")
    return sid


def test_connect_record_and_disconnect_a_simulated_arm(server) -> None:
    admin = server.admin()
    created = admin.post("/api/robots/ur5/connect", json={"type": "sim"})
    assert created.status_code == 201, created.text
    assert created.json()["connected"] and len(created.json()["q"]) == 6
    again = admin.post("/api/robots/ur5/connect", json={"type": "sim"})
    assert again.status_code == 409 and "already has a sim driver" in again.json()["detail"]
    listed = {r["name"]: r for r in admin.get("/api/robots").json()}
    assert listed["ur5"]["driver"]["type"] == "sim" and listed["niryo_one"]["driver"] is None
    assert admin.post("/api/robots/ur5/teach-mode", json={"enabled": True}).json()["teach_mode"]
    assert admin.post("/api/robots/ur5/record/start", json={"name": "by hand",
                                                            "rate_hz": 50}).status_code == 200
    # until it has samples, not for a time: a loaded machine's recorder may tick late
    poll_json(admin, "/api/robots/ur5",
              lambda r: r["driver"]["recording"]["samples"] >= 8, 60)
    stored = admin.post("/api/robots/ur5/record/stop")
    assert stored.status_code == 201, stored.text
    demo = stored.json()
    assert demo["robot"] == "ur5" and demo["source"] == "kinesthetic" and demo["n"] >= 8
    assert admin.post("/api/robots/ur5/record/stop").status_code == 409
    admin.post("/api/robots/ur5/teach-mode", json={"enabled": False})
    assert admin.post("/api/robots/ur5/disconnect").status_code == 204
    assert admin.get("/api/robots/ur5").json()["driver"] is None


def test_bad_connections_name_the_choices(server) -> None:
    admin = server.admin()
    kind = admin.post("/api/robots/ur5/connect", json={"type": "telepathy"})
    assert kind.status_code == 422 and "niryo_serial, pepper_naoqi, ros_bridge, sim, ur_rtde" in (
        kind.json()["detail"])
    option = admin.post("/api/robots/niryo_one/connect",
                        json={"type": "niryo_serial", "options": {"prot": "/dev/x"}})
    assert option.status_code == 422 and "its options are: baudrate" in option.json()["detail"]
    assert admin.post("/api/robots/r2d2/connect", json={"type": "sim"}).status_code == 404
    ur = admin.post("/api/robots/ur5/connect",
                    json={"type": "ur_rtde", "options": {"host": "127.0.0.1"}})
    assert ur.status_code == 503
    assert ("pip install 'forkful[ur]'" in ur.json()["detail"]
            or "cannot reach the UR5 at 127.0.0.1" in ur.json()["detail"])
    assert server.client().post("/api/robots/ur5/connect", json={}).status_code == 401
    assert admin.post("/api/robots/kinova_mico/teach-mode",
                      json={"enabled": True}).status_code == 404


def test_a_niryo_on_the_firmware_emulator_through_the_api(server, tmp_path) -> None:
    emulator = NiryoFirmwareEmulator(q0=np.full(6, 0.1)).start()
    admin = server.admin()
    try:
        made = admin.post("/api/robots/niryo_one/connect", json={
            "type": "niryo_serial", "options": {"port": emulator.tty_path}})
        assert made.status_code == 201, made.text
        assert np.allclose(made.json()["q"], 0.1, atol=1e-3)
        assert made.json()["capabilities"]["streaming_hz"] == 100.0
        refused = admin.post("/api/robots/niryo_one/teach-mode", json={"enabled": True})
        assert refused.status_code == 503 and "disable button" in refused.json()["detail"]
    finally:
        admin.post("/api/robots/niryo_one/disconnect")
        emulator.close()


def test_execute_only_checked_confirmed_proposals_one_at_a_time_and_stop(server) -> None:
    admin = server.admin()
    sid = _ur5_session(admin)
    assert admin.get(f"/api/sessions/{sid}").json()["current_proposal"]["safety"] == "safe"
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        path = f"/api/sessions/{sid}/proposals/0/execute"
        unconfirmed = admin.post(path, json={})
        assert unconfirmed.status_code == 422 and "confirm" in unconfirmed.json()["detail"]
        started = admin.post(path, json={"confirm": True})
        assert started.status_code == 202, started.text
        assert started.json()["motion"]["state"] == "running"
        busy = admin.post(path, json={"confirm": True})
        assert busy.status_code == 409 and "one motion at a time" in busy.json()["detail"]
        time.sleep(0.5)
        labeler = admin.post(f"/api/sessions/{sid}/share").json()["token"]
        assert server.client().post("/api/stop").status_code == 401
        stopped = server.client(labeler).post("/api/stop")  # a labeler may stop
        assert stopped.status_code == 200 and stopped.json()["stopped"] == ["ur5"]
        status = admin.get("/api/robots/ur5").json()["driver"]
        assert status["motion"]["state"] == "stopped"
        assert "STOP button" in status["motion"]["reason"]
        held = status["q"]
        time.sleep(0.3)
        assert np.allclose(admin.get("/api/robots/ur5").json()["driver"]["q"], held, atol=2e-3)
    finally:
        admin.post("/api/robots/ur5/disconnect")


def test_an_unchecked_or_unsafe_proposal_does_not_run(server) -> None:
    admin = server.admin()
    t = np.arange(60) / 20.0
    q = np.tile(UR5_HOME, (60, 1))
    q[:, 1] = -1.57 + 3.0 * np.clip(t - 1.0, 0, 0.3)  # a violent shoulder swing
    demo = admin.post("/api/demonstrations", json={"robot": "ur5", "times": t.tolist(),
                                                   "positions": q.tolist()}).json()
    sid = admin.post("/api/sessions", json={"demonstration_id": demo["id"],
                                            "safety_check": "warn"}).json()["id"]
    poll_json(admin, f"/api/sessions/{sid}",
              lambda s: s["current_proposal"]["safety"] != "checking")
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        refused = admin.post(f"/api/sessions/{sid}/proposals/0/execute", json={"confirm": True})
        assert refused.status_code == 409
        assert "has not passed the simulation check (safety: unsafe" in refused.json()["detail"]
    finally:
        admin.post("/api/robots/ur5/disconnect")


@pytest.mark.parametrize("emergency", [True])
def test_an_emergency_stop_latches_until_reset(server, emergency: bool) -> None:
    admin = server.admin()
    sid = _ur5_session(admin)
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        assert admin.post("/api/stop", json={"emergency": emergency}).status_code == 200
        assert admin.get("/api/robots/ur5").json()["driver"]["estopped"]
        latched = admin.post(f"/api/sessions/{sid}/proposals/0/execute", json={"confirm": True})
        assert latched.status_code == 409 and "e-stop is latched" in latched.json()["detail"]
        assert not admin.post("/api/robots/ur5/reset-estop").json()["estopped"]
        assert admin.post(f"/api/sessions/{sid}/proposals/0/execute",
                          json={"confirm": True}).status_code == 202
    finally:
        admin.post("/api/robots/ur5/disconnect")


def test_hold_to_run_stops_when_the_client_goes_quiet(server) -> None:
    admin = server.admin()
    sid = _ur5_session(admin)
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        assert admin.post("/api/robots/ur5/heartbeat").status_code == 409  # nothing to hold
        started = admin.post(f"/api/sessions/{sid}/proposals/0/execute",
                             json={"confirm": True, "hold_to_run": True})
        assert started.status_code == 202
        for _ in range(6):  # the tablet holds "run" for ~0.6 s
            assert admin.post("/api/robots/ur5/heartbeat").status_code == 200
            time.sleep(0.1)
        # The simulated arm's layer counts simulated seconds: a busy machine only makes
        # the heartbeat's 0.5 s take longer to pass, so the wait is a limit, not a figure.
        status = poll_json(admin, "/api/robots/ur5",
                           lambda r: r["driver"]["motion"]["state"] != "running")
        motion = status["driver"]["motion"]
        # Aborted for its quiet client, not run on to the end ("done").
        assert motion["state"] == "aborted" and "client sent no heartbeat" in motion["reason"]
    finally:
        admin.post("/api/robots/ur5/disconnect")
