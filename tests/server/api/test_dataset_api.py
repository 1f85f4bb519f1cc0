"""Sessions and skills as dataset downloads through the REST API."""

from __future__ import annotations

import io
import json
import zipfile


def test_session_and_skill_datasets_download(server) -> None:
    admin = server.admin()
    sid = admin.get("/api/sessions").json()[0]["id"]
    r = server.client().get(f"/api/sessions/{sid}/dataset")  # reading is open, as the page
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    assert 'filename="dataset.zip"' in r.headers["content-disposition"]
    names = zipfile.ZipFile(io.BytesIO(r.content)).namelist()
    assert {"dataset/meta/info.json", "dataset/meta/stats.json", "dataset/meta/tasks.parquet",
            "dataset/meta/episodes/chunk-000/file-000.parquet",
            "dataset/data/chunk-000/file-000.parquet"} <= set(names)
    info = json.loads(zipfile.ZipFile(io.BytesIO(r.content)).read("dataset/meta/info.json"))
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] >= 2
    episodes = server.client().get(f"/api/sessions/{sid}/dataset?format=json").json()
    assert episodes["episodes"][0]["kind"] == "demonstration"
    mcap = server.client().get(f"/api/sessions/{sid}/dataset?format=mcap")
    assert mcap.status_code == 200 and mcap.content[:8] == b"\x89MCAP0\r\n"
    csv = server.client().get(f"/api/sessions/{sid}/dataset?format=csv")
    assert csv.text.startswith("episode,kind,session,proposal,success,delta,t,")
    assert server.client().get(f"/api/sessions/{sid}/dataset?format=bag").status_code == 422
    assert server.client().get("/api/sessions/999999/dataset").status_code == 404
    skill = next(s for s in admin.get("/api/skills").json() if not s["sessions"])
    none = server.client().get(f"/api/skills/{skill['id']}/dataset")
    assert none.status_code == 409 and "no teaching session" in none.json()["detail"]
