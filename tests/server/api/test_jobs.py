"""Jobs over the API, in process on SQLite: a workspace map and a skill transfer.

Each is answered 202 at once, streams its progress on ``/api/jobs/events``, and
leaves its answer in the store; the transfer job makes the same skill the
synchronous transfer route makes. Bad input is a clear 4xx before anything runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from server_process import LiveServer, listen_events, poll_json

SHARED = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "demonstrations"


def _done(client, job_id: int, limit_s: float = 300) -> dict:
    job = poll_json(client, f"/api/jobs/{job_id}",
                    lambda j: j["state"] in ("done", "failed"), limit_s=limit_s, every_s=0.2)
    assert job["state"] == "done", job
    return job


def test_a_workspace_map_job_streams_progress_and_stores_the_maps(server: LiveServer) -> None:
    admin = server.admin()
    events, ready, thread = listen_events(
        server, "/api/jobs/events", lambda kind, data: kind in ("done", "failed"))
    assert ready.wait(20)
    first = events[0][1]
    assert first["runner"] == "in-process" and first["workers"] is None
    made = admin.post("/api/jobs/workspace-maps", json={"robot": "ur5", "resolution": 0.2,
                                                        "rotations": 4})
    assert made.status_code == 202, made.text
    job = made.json()
    assert job["state"] == "queued" and job["kind"] == "workspace-map"
    assert job["runner"] == "in-process" and job["events_url"] == "/api/jobs/events"
    done = _done(admin, job["id"])
    thread.join(30)
    kinds = [kind for kind, data in events[1:] if data["id"] == job["id"]]
    assert kinds[0] == "queued" and kinds[1] == "running" and kinds[-1] == "done"
    fractions = [data["progress"] for kind, data in events[1:]
                 if kind == "progress" and data["id"] == job["id"]]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and len(fractions) >= 8
    result = done["result"]
    grid = np.array([[np.nan if v is None else v for v in row] for row in result["cost_with"]])
    assert grid.shape == (len(result["ys"]), len(result["xs"])) == (8, 8)  # 1.6 m / 0.2 m
    area = result["stats"]["with_rotation"]["feasible_area_m2"]
    assert area == pytest.approx(np.isfinite(grid).sum() * 0.04) and area > 0
    assert area >= result["stats"]["without_rotation"]["feasible_area_m2"]
    assert done["attempts"] == 1 and done["progress"] == 1.0 and "m² feasible" in done["message"]
    assert any(j["id"] == job["id"] for j in admin.get("/api/jobs").json())
    assert all(j["state"] == "done" for j in admin.get("/api/jobs?state=done").json())


def test_jobs_refuse_bad_input_and_strangers(server: LiveServer) -> None:
    admin, anyone = server.admin(), server.client()
    assert anyone.post("/api/jobs/workspace-maps", json={"robot": "ur5"}).status_code == 401
    bad = admin.post("/api/jobs/workspace-maps", json={"robot": "r2d2"})
    assert bad.status_code == 422 and "ur5" in bad.json()["detail"]  # names the valid ones
    for body in ({"robot": "ur5", "resolution": 0.001}, {"robot": "ur5", "rotations": 0},
                 {"robot": "ur5", "timeout_s": 1}, {"robot": "ur5", "extent": 10},
                 {"robot": "ur5", "colour": "red"}, {"robot": 5}):
        assert admin.post("/api/jobs/workspace-maps", json=body).status_code == 422, body
    assert admin.post("/api/jobs/transfers", json={"robot": "ur5", "skill_id": 999999}
                      ).status_code == 404
    before = len(admin.get("/api/jobs").json())
    unknown = admin.post("/api/jobs/workspace-maps", json={"robot": "ur5", "skill_id": 999})
    assert unknown.status_code == 404 and "999" in unknown.text, unknown.text  # not queued
    assert len(admin.get("/api/jobs").json()) == before
    sample = admin.get("/api/skills", params={"robot": "ur5"}).json()[0]
    same = admin.post("/api/jobs/transfers", json={"robot": "ur5", "skill_id": sample["id"]})
    assert same.status_code == 409 and "another robot" in same.json()["detail"]
    assert anyone.get("/api/jobs/999999").status_code == 404
    assert anyone.get("/api/jobs/0").status_code == 422
    assert anyone.get("/api/jobs?state=lost").status_code == 422


def test_a_transfer_job_makes_the_skill_the_route_makes(server: LiveServer) -> None:
    if not SHARED.is_dir():
        pytest.skip(f"shared data not present at {SHARED} (a fresh clone has none)")
    admin = server.admin()
    file = SHARED / "niryo_one" / "scoop_yogurt.txt"
    demo = admin.post("/api/demonstrations", files={"file": (file.name, file.read_bytes())},
                      data={"format": "text", "robot": "niryo_one", "source": "kinesthetic"}
                      ).json()["id"]
    source = admin.post("/api/skills", json={"name": "scoop yogurt", "demonstration_id": demo}
                        ).json()
    made = admin.post("/api/jobs/transfers", json={"robot": "niryo_one_v2",
                                                   "skill_id": source["id"]})
    assert made.status_code == 202, made.text
    done = _done(admin, made.json()["id"])
    derived = admin.get(f"/api/skills/{done['result']['skill_id']}").json()
    assert derived["robot"] == "niryo_one_v2" and derived["source_skill_id"] == source["id"]
    direct = admin.post(f"/api/skills/{source['id']}/transfer",
                        json={"robot": "niryo_one_v2", "name": "direct"})
    assert direct.status_code == 201, direct.text
    a = admin.get(f"/api/skills/{derived['id']}/versions/1").json()
    b = admin.get(f"/api/skills/{direct.json()['id']}/versions/1").json()
    assert np.allclose(a["positions"], b["positions"])  # two paths, one answer
    assert done["result"]["safety"] == a["safety"]
    failing = admin.post("/api/jobs/transfers", json={
        "robot": "niryo_one_v2", "skill_id": source["id"], "frame": [3, 3, 0, 1, 0, 0, 0]})
    failed = poll_json(admin, f"/api/jobs/{failing.json()['id']}",
                       lambda j: j["state"] in ("done", "failed"), limit_s=300, every_s=0.2)
    assert failed["state"] == "failed" and "unreachable" in failed["error"]


def test_an_ablation_and_a_plating_evaluation_run_as_jobs(server: LiveServer) -> None:
    admin = server.admin()
    ablation = admin.post("/api/jobs/ablations", json={"food": "rice", "bites": 2, "trials": 1})
    plating = admin.post("/api/jobs/plating-evaluations", json={"slices": 2, "layouts": 1})
    assert ablation.status_code == plating.status_code == 202, (ablation.text, plating.text)
    a = _done(admin, ablation.json()["id"], limit_s=600)
    assert set(a["result"]["rice"]) >= {"random+feedback", "fixed", "p_feedback"}
    assert a["result"]["rice"]["random+feedback"]["grams_per_bite"] > 0
    assert a["progress"] == 1.0 and "feedback against none" in a["message"]
    p = _done(admin, plating.json()["id"], limit_s=600)
    assert p["result"]["layouts"] == 1 and p["result"]["slices"] == 2
    assert p["result"]["placed"] == len(p["result"]["runs"][0]["errors_mm"])
    for path, body in (("ablations", {"bites": 1}), ("ablations", {"food": "soup"}),
                       ("plating-evaluations", {"slices": 9}),
                       ("plating-evaluations", {"layouts": 0})):
        assert admin.post(f"/api/jobs/{path}", json=body).status_code == 422, (path, body)
    assert server.client().post("/api/jobs/ablations", json={}).status_code == 401
