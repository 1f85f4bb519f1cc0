"""Tokens, scopes, share links, expiry and the failed-attempt limiter, on a real server."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import httpx
from server_process import LiveServer, label

FORKFUL = Path(sys.executable).with_name("forkful")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(FORKFUL), *args], capture_output=True, text=True, timeout=60)


def _session_id(server) -> int:
    return server.client().get("/api/sessions").json()[-1]["id"]


def test_mutations_need_a_token(server) -> None:
    anon, wrong = server.client(), server.client("fk_not-a-token")
    sid = _session_id(server)
    calls = [("post", "/api/demonstrations", {"json": {}}),
             ("delete", "/api/demonstrations/1", {}),
             ("post", "/api/sessions", {"json": {"demonstration_id": 1}}),
             ("post", f"/api/sessions/{sid}/share", {}),
             ("post", f"/api/sessions/{sid}/proposals/0/label", {"json": {"success": True}})]
    for method, path, kw in calls:
        for client in (anon, wrong):
            r = getattr(client, method)(path, **kw)
            assert r.status_code == 401, (method, path, r.text)
            assert r.headers["www-authenticate"] == "Bearer"
    assert "Bearer" in anon.post("/api/sessions", json={}).json()["detail"]
    assert server.client().get(f"/api/sessions/{sid}").json()["iteration"] == 0


def test_admin_token_is_stored_hashed(server) -> None:
    with sqlite3.connect(server.data_dir / "forkful.db") as db:
        stored = [row[0] for row in db.execute("SELECT token_hash FROM tokens")]
    assert server.admin_token not in stored and len(stored[0]) == 64
    dump = (server.data_dir / "forkful.db").read_bytes()
    assert server.admin_token.encode() not in dump


def test_share_link_scopes_a_labeler_to_one_session(server) -> None:
    admin = server.admin()
    sid = _session_id(server)
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    other = admin.post("/api/sessions", json={"demonstration_id": demo}).json()["id"]
    share = admin.post(f"/api/sessions/{sid}/share", json={"expires_hours": 2})
    assert share.status_code == 201
    link = share.json()
    assert f"?session={sid}#token=" in link["url"] and link["token"] in link["url"]
    labeler = server.client(link["token"])
    ok = label(labeler, sid, 0, {"success": True})
    assert ok.status_code == 200, ok.text
    r = label(labeler, other, 0, {"success": True})
    assert r.status_code == 403 and f"for session {sid}, not {other}" in r.json()["detail"]
    assert labeler.post("/api/sessions", json={"demonstration_id": demo}).status_code == 403
    assert labeler.post(f"/api/sessions/{sid}/share").status_code == 403
    assert admin.post("/api/sessions/99999/share").status_code == 404


def test_cli_tokens_and_expiry(server) -> None:
    sid = _session_id(server)
    out = _cli("token", "create", "--role", "labeler", "--session", str(sid), "--expires", "1s",
               "--data-dir", str(server.data_dir))
    assert out.returncode == 0, out.stderr
    token = out.stdout.strip().splitlines()[-1]
    assert token.startswith("fk_") and "labeler token for session" in out.stdout
    client = server.client(token)
    time.sleep(1.5)
    r = label(client, sid, 0, {"success": True})
    assert r.status_code == 401 and "expired" in r.json()["detail"]
    admin_out = _cli("token", "create", "--data-dir", str(server.data_dir))
    admin = server.client(admin_out.stdout.strip().splitlines()[-1])
    assert admin.post(f"/api/sessions/{sid}/share").status_code == 201
    bad = _cli("token", "create", "--role", "labeler", "--data-dir", str(server.data_dir))
    assert bad.returncode == 2 and "needs --session" in bad.stderr
    bad = _cli("token", "create", "--expires", "soon", "--data-dir", str(server.data_dir))
    assert bad.returncode == 2 and "8h" in bad.stderr


def test_failed_attempts_are_rate_limited(tmp_path: Path) -> None:
    live = LiveServer(tmp_path / "data", env={"FORKFUL_AUTH_FAILURES_PER_MINUTE": "5"}).start()
    try:
        bad = live.client("fk_guess")
        codes = [bad.post("/api/sessions", json={}).status_code for _ in range(7)]
        assert codes[:5] == [401] * 5 and codes[5:] == [429, 429]
        limited = bad.post("/api/sessions", json={})
        assert int(limited.headers["retry-after"]) > 0
        assert "too many failed" in limited.json()["detail"]
        # The right token from the same address is never locked out (a shared tablet,
        # a NAT): it is checked, and only the body is wrong here.
        assert live.admin().post("/api/sessions", json={}).status_code == 422
        assert httpx.get(f"{live.base_url}/api/health").status_code == 200
    finally:
        live.stop()
