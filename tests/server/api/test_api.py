"""The REST API against a real server on loopback."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest
from server_process import label, poll_json

from forkful.teaching.formats.trajectory_io import parse_trajectory

PEPPER = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw"]


def _demo_body(n: int = 40, name: str = "wave") -> dict:
    t = np.arange(n) * 0.1
    q = np.column_stack([0.3 * np.sin(t), 0.2 + 0.0 * t, -1.0 + 0.1 * t, -0.5 + 0.0 * t,
                         0.1 * np.cos(t)])
    q[:, 0] += np.where(np.arange(n) % 3 == 0, 0.01, 0.0)  # a little roughness
    return {"robot": "pepper_left_arm", "times": t.tolist(), "positions": q.tolist(),
            "name": name}


def test_health_robots_and_seed(server) -> None:
    c = server.client()
    assert c.get("/api/health").json()["status"] == "ok"
    robots = c.get("/api/robots").json()
    assert [r["name"] for r in robots] == ["kinova_mico", "niryo_one", "niryo_one_v2",
                                          "pepper_left_arm", "ur5"]
    pepper = c.get("/api/robots/pepper_left_arm").json()
    assert pepper["joint_names"] == PEPPER and pepper["velocity_limits"][0] == 7.33998
    assert "choose one of" in c.get("/api/robots/r2d2").json()["detail"]
    sessions = c.get("/api/sessions").json()
    assert len(sessions) >= 1
    seeded = sessions[-1]
    assert seeded["robot"] == "pepper_left_arm" and seeded["current_proposal"]["delta"] == 0.1
    assert c.get("/").text.count("Forkful") >= 1
    assert c.get("/openapi.json").json()["info"]["title"] == "Forkful"


def test_demonstration_lifecycle(server) -> None:
    admin = server.admin()
    created = admin.post("/api/demonstrations", json=_demo_body(name="lifecycle"))
    assert created.status_code == 201, created.text
    demo = created.json()
    assert demo["joint_names"] == PEPPER and demo["n"] == 40 and demo["source"] == "upload"
    full = admin.get(f"/api/demonstrations/{demo['id']}").json()
    assert len(full["times"]) == 40 and len(full["positions"][0]) == 5
    assert demo["id"] in [d["id"] for d in admin.get("/api/demonstrations").json()]
    assert admin.delete(f"/api/demonstrations/{demo['id']}").json()["deleted"] is True
    assert demo["id"] not in [d["id"] for d in admin.get("/api/demonstrations").json()]
    kept = admin.get("/api/demonstrations", params={"include_deleted": True}).json()
    assert demo["id"] in [d["id"] for d in kept]  # soft: still there
    assert admin.get(f"/api/demonstrations/{demo['id']}").json()["deleted"] is True
    assert admin.delete(f"/api/demonstrations/{demo['id']}").status_code == 404
    refused = admin.post("/api/sessions", json={"demonstration_id": demo["id"]})
    assert refused.status_code == 404


@pytest.mark.parametrize("fmt", ["csv", "json", "text"])
def test_upload_files(server, fmt: str) -> None:
    body = _demo_body(n=12)
    t, q = body["times"], body["positions"]
    rows = "\n".join(",".join(str(v) for v in [ti, *qi]) for ti, qi in zip(t, q, strict=True))
    if fmt == "csv":
        content = "t," + ",".join(PEPPER) + "\n" + rows
    elif fmt == "json":
        content = json.dumps({"times": t, "positions": q, "names": PEPPER})
    else:
        content = rows
    r = server.admin().post("/api/demonstrations",
                            data={"format": fmt, "robot": "pepper_left_arm", "name": f"up-{fmt}"},
                            files={"file": (f"demo.{fmt}", content.encode())})
    assert r.status_code == 201, r.text
    assert r.json()["n"] == 12 and r.json()["name"] == f"up-{fmt}"


def test_upload_errors_are_clear(server) -> None:
    admin = server.admin()
    r = admin.post("/api/demonstrations", data={"format": "xlsx"}, files={"file": ("a", b"x")})
    assert r.status_code == 422 and "json, csv, text" in r.json()["detail"]
    r = admin.post("/api/demonstrations", data={"format": "text"},
                   files={"file": ("a.txt", b"0,1\n1,2\n2,3\n3,4\n")})
    assert r.status_code == 422 and "robot" in r.json()["detail"]
    r = admin.post("/api/demonstrations", data={"format": "text", "robot": "pepper_left_arm"},
                   files={"file": ("a.txt", b"0,1\n1,2\n2,3\n3,4\n")})
    assert r.status_code == 422 and "has 5 joints" in r.json()["detail"]


def _new_session(server, delta0: float = 0.1, max_iterations: int = 6) -> dict:
    demo = server.admin().post("/api/demonstrations", json=_demo_body()).json()
    r = server.admin().post("/api/sessions", json={"demonstration_id": demo["id"],
                                                   "delta0": delta0,
                                                   "max_iterations": max_iterations})
    assert r.status_code == 201, r.text
    return r.json()


def test_pepper_run_through_the_api(server) -> None:
    """δ0 = 0.1 and a teacher accepting δ <= 0.155 reproduce the thesis's run."""
    created = _new_session(server)
    sid = created["id"]
    assert created["proposal"]["n"] == 0 and created["proposal"]["delta"] == 0.1
    assert len(created["proposal"]["positions"]) == 40
    admin = server.admin()
    deltas = []
    for _ in range(6):
        cur = admin.get(f"/api/sessions/{sid}").json()["current_proposal"]
        deltas.append(cur["delta"])
        r = label(admin, sid, cur['n'], {"success": cur["delta"] <= 0.155})
        assert r.status_code == 200, r.text
    assert deltas == [0.1, 0.2, 0.15, 0.175, 0.1625, 0.15625]
    final = admin.get(f"/api/sessions/{sid}").json()
    assert (final["delta_min"], final["delta_max"]) == (0.15, 0.15625)
    assert final["state"] == "done" and final["current_proposal"] is None
    assert final["iteration"] == 6 and final["best_proposal_id"] == 2
    assert r.json()["done"] is True and r.json()["next_proposal"] is None
    proposals = admin.get(f"/api/sessions/{sid}/proposals").json()
    assert [p["label"] for p in proposals] == [True, False, True, False, False, False]
    best = admin.get(f"/api/sessions/{sid}/proposals/2").json()
    assert best["delta"] == 0.15 and best["distance"] == pytest.approx(0.15, rel=1e-6)
    assert final["best_roughness"] == best["roughness"] < final["demo_roughness"]


def test_labels_are_idempotent_and_conflicts_409(server) -> None:
    sid = _new_session(server)["id"]
    admin = server.admin()
    first = label(admin, sid, 0, {"success": True})
    again = label(admin, sid, 0, {"success": True})
    assert first.status_code == again.status_code == 200
    assert again.json()["replayed"] is True and first.json()["replayed"] is False
    assert again.json()["next_proposal"]["n"] == first.json()["next_proposal"]["n"] == 1
    changed = label(admin, sid, 0, {"success": False})
    assert changed.status_code == 409 and "already labelled success" in changed.json()["detail"]
    future = label(admin, sid, 5, {"success": True})
    assert future.status_code == 404 and "numbered 0..1" in future.json()["detail"]
    assert admin.get(f"/api/sessions/{sid}").json()["iteration"] == 1
    assert admin.get(f"/api/sessions/{sid}/proposals/9").status_code == 404
    assert admin.get("/api/sessions/99999").status_code == 404


def test_failure_intervals_and_notes_are_kept(server) -> None:
    sid = _new_session(server)["id"]
    admin = server.admin()
    r = label(admin, sid, 0,
              {"success": False, "failure_intervals": [[1.0, 2.0]], "note": "spilled"})
    assert r.status_code == 200
    p0 = admin.get(f"/api/sessions/{sid}/proposals/0").json()
    assert p0["failure_intervals"] == [[1.0, 2.0]] and p0["note"] == "spilled"
    bad = label(admin, sid, 1, {"success": False, "failure_intervals": [[3.0]]})
    assert bad.status_code == 422


def test_export_json_and_csv(server) -> None:
    sid = _new_session(server)["id"]
    admin = server.admin()
    label(admin, sid, 0, {"success": True})
    label(admin, sid, 1, {"success": False, "note": "a,b"})
    data = admin.get(f"/api/sessions/{sid}/export").json()
    assert data["best"]["meta"]["proposal"] == 0 and not data["best_is_demonstration"]
    assert [p["label"] for p in data["history"]] == [True, False, None]
    csv = admin.get(f"/api/sessions/{sid}/export", params={"format": "csv"})
    assert csv.headers["content-type"].startswith("text/csv")
    assert csv.text.startswith(f"# forkful session {sid}")
    assert '# 1,0.2,' in csv.text and '"a,b"' in csv.text
    traj = parse_trajectory(csv.text, "csv", robot="pepper_left_arm")
    np.testing.assert_allclose(traj.positions, data["best"]["positions"])
    assert admin.get(f"/api/sessions/{sid}/export", params={"format": "xml"}).status_code == 422


def test_events_stream_a_label(server) -> None:
    sid = _new_session(server)["id"]
    received: list[tuple[str, str]] = []  # (event, data)
    ready = threading.Event()

    def listen() -> None:
        event = ""
        with server.client().stream("GET", f"/api/sessions/{sid}/events", timeout=20) as r:
            assert r.headers["content-type"].startswith("text/event-stream")
            for line in r.iter_lines():
                if line.startswith("event:"):
                    event = line.split(":", 1)[1].strip()
                    ready.set()
                if line.startswith("data:"):
                    received.append((event, line[len("data:"):]))
                    if event == "label":
                        return

    poll_json(server.client(), f"/api/sessions/{sid}/proposals/0",
              lambda p: p["safety"] != "checking")  # then only the label comes
    thread = threading.Thread(target=listen, daemon=True)
    thread.start()
    assert ready.wait(10)
    label(server.admin(), sid, 0, {"success": True})
    thread.join(10)
    events = [e for e, _ in received]
    assert events[0] == "state" and events[-1] == "label"
    assert set(events[1:-1]) <= {"safety"}  # the simulation check may report meanwhile
    payload = json.loads(received[-1][1])
    assert payload["labelled"] == 0 and payload["session"]["iteration"] == 1


def test_a_robust_session_shows_its_mode_and_belief(server) -> None:
    admin = server.admin()
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    made = admin.post("/api/sessions", json={"demonstration_id": demo, "search": "robust",
                                             "label_error": 0.05, "safety_check": "off"})
    assert made.status_code == 201, made.text
    sid = made.json()["id"]
    assert made.json()["search"] == "robust"
    for n in range(3):
        r = admin.post(f"/api/sessions/{sid}/proposals/{n}/label", json={"success": True})
        assert r.status_code == 200, r.text
    session = admin.get(f"/api/sessions/{sid}").json()
    assert [p["delta"] for p in session["history"][:3]] == [0.1, 0.2, 0.4]
    assert "90% belief" in session["confidence"]
    assert session["best_proposal_id"] == 2  # the confirmed success at the largest δ
    plain = admin.get("/api/sessions").json()[-1]
    assert plain["search"] == "algorithm1" and plain["confidence"] == ""
    bad = admin.post("/api/sessions", json={"demonstration_id": demo, "search": "robust",
                                            "label_error": 0.5})
    assert bad.status_code == 422
    assert admin.post("/api/sessions", json={"demonstration_id": demo,
                                             "search": "bayes"}).status_code == 422


def test_a_robust_session_may_estimate_the_label_error(server) -> None:
    admin = server.admin()
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    made = admin.post("/api/sessions", json={"demonstration_id": demo, "search": "robust",
                                             "label_error": None, "safety_check": "off"})
    assert made.status_code == 201, made.text
    sid = made.json()["id"]
    for n, ok in enumerate((True, True, False)):
        r = admin.post(f"/api/sessions/{sid}/proposals/{n}/label", json={"success": ok})
        assert r.status_code == 200, r.text
    confidence = admin.get(f"/api/sessions/{sid}").json()["confidence"]
    assert "90% belief" in confidence and "(estimated)" in confidence
