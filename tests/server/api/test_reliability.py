"""Nothing is ever lost: kill -9, concurrent labellers, bad input."""

from __future__ import annotations

import json
import sqlite3
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
from server_process import LiveServer, label


def _label(server: LiveServer, sid: int, n: int, success: bool) -> httpx.Response:
    return label(server.admin(), sid, n, {"success": success, "note": f"label {n}"})


def test_kill9_between_labels_resumes_with_every_label(fresh_server: LiveServer) -> None:
    live = fresh_server.start()
    sid = live.client().get("/api/sessions").json()[0]["id"]
    assert _label(live, sid, 0, True).status_code == 200
    assert _label(live, sid, 1, False).status_code == 200
    before = live.client().get(f"/api/sessions/{sid}").json()
    live.kill9()
    live.start()  # same data dir, same admin token
    after = live.client().get(f"/api/sessions/{sid}").json()
    assert after["iteration"] == before["iteration"] == 2
    for state in (before, after):
        assert {k: state["current_proposal"][k] for k in ("n", "delta")} == {"n": 2,
                                                                            "delta": 0.15}
    assert [(p["label"], p["note"]) for p in after["history"]] == [
        (True, "label 0"), (False, "label 1"), (None, "")]
    assert _label(live, sid, 2, True).json()["next_proposal"]["delta"] == 0.175
    live.kill9()
    live.start()
    assert live.client().get(f"/api/sessions/{sid}").json()["iteration"] == 3


def test_twenty_concurrent_labellers_record_exactly_one_label(server: LiveServer) -> None:
    admin = server.admin()
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    sid = admin.post("/api/sessions", json={"demonstration_id": demo}).json()["id"]

    def one(i: int) -> tuple[int, bool]:
        with server.admin() as c:
            r = label(c, sid, 0, {"success": i % 2 == 0})
            return r.status_code, r.json().get("replayed", False)

    with ThreadPoolExecutor(20) as pool:
        results = list(pool.map(one, range(20)))
    codes = [code for code, _ in results]
    assert set(codes) <= {200, 409}
    fresh = [r for r in results if r == (200, False)]
    assert len(fresh) == 1  # exactly one request recorded a label; the rest replayed or 409
    state = admin.get(f"/api/sessions/{sid}").json()
    assert state["iteration"] == 1 and len(state["history"]) == 2
    with sqlite3.connect(server.data_dir / "forkful.db") as db:
        (count,) = db.execute("SELECT COUNT(*) FROM labels l JOIN proposals p ON "
                              "l.proposal_id = p.id WHERE p.session_id = ?", (sid,)).fetchone()
    assert count == 1


def _counts(server: LiveServer) -> tuple[int, int]:
    c = server.client()
    demos = len(c.get("/api/demonstrations", params={"include_deleted": True}).json())
    return demos, len(c.get("/api/sessions").json())


def test_bad_input_gets_4xx_and_stores_nothing(tmp_path: Path) -> None:
    live = LiveServer(tmp_path / "data", env={"FORKFUL_MAX_UPLOAD_BYTES": "50000"}).start()
    try:
        admin = live.admin()
        before = _counts(live)
        good = {"robot": "pepper_left_arm", "times": [0, 1, 2, 3],
                "positions": [[0, 0.1, 0, -0.5, 0]] * 4}
        nan_text = json.dumps(good).replace('"positions": [[0, 0.1', '"positions": [[NaN, 0.1')
        cases = [
            ("/api/demonstrations", {"content": b"{not json", "headers": {
                "content-type": "application/json"}}, 422, "not valid JSON"),
            ("/api/demonstrations", {"content": nan_text.encode(), "headers": {
                "content-type": "application/json"}}, 422, "finite"),
            ("/api/demonstrations", {"json": {**good, "times": [0, 1, 1, 3]}}, 422,
             "strictly increasing"),
            ("/api/demonstrations", {"json": {**good, "robot": "hal"}}, 422, "choose one of"),
            ("/api/demonstrations", {"json": {**good, "positions": [[0, 1]] * 4}}, 422,
             "has 5 joints"),
            ("/api/demonstrations", {"json": {**good, "extra": 1}}, 422, "extra"),
            ("/api/demonstrations", {"json": [1, 2]}, 422, "body"),
            ("/api/demonstrations", {"content": b"x" * 60000, "headers": {
                "content-type": "application/json"}}, 413, "upload limit"),
            ("/api/demonstrations", {"files": {"file": ("big.csv", b"t,a\n" + b"0,1\n" * 20000)},
                                     "data": {"format": "csv", "robot": "pepper_left_arm"}},
             413, "upload limit"),
            ("/api/sessions", {"json": {"demonstration_id": 1, "delta0": -1}}, 422, "delta0"),
            ("/api/sessions", {"content": b'{"demonstration_id": 1, "delta0": NaN}',
                               "headers": {"content-type": "application/json"}}, 422, ""),
            ("/api/sessions", {"json": {"demonstration_id": "one"}}, 422, ""),
        ]
        for path, kwargs, status, message in cases:
            r = admin.post(path, **kwargs)
            assert r.status_code == status, (path, kwargs.get("json"), r.text)
            assert message in r.text
        sid = live.client().get("/api/sessions").json()[0]["id"]
        r = admin.post(f"/api/sessions/{sid}/proposals/0/label",
                       content=b'{"success": true, "failure_intervals": [[0, NaN]]}',
                       headers={"content-type": "application/json"})
        assert r.status_code == 422
        assert _counts(live) == before
        assert live.client().get(f"/api/sessions/{sid}").json()["iteration"] == 0
    finally:
        live.stop()
