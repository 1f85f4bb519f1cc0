"""Finding 1: the 3D studio enforces the API's tokens and roles, checks origins, and is
reachable only through the API's authenticating /studio route (Chromium and raw
WebSockets against a real ``forkful serve``)."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import httpx
from server_process import LiveServer, poll_json
from studio_probe import open_socket as _open
from studio_probe import pick_session, press
from studio_probe import run as _run


def _seeded(server: LiveServer) -> int:
    """The sample session, which the studio shows first."""
    return min(s["id"] for s in server.client().get("/api/sessions").json())


def _labels(server: LiveServer) -> list[tuple[int, int | None]]:
    with sqlite3.connect(server.data_dir / "forkful.db") as db:
        return db.execute("SELECT proposal_id, token_id FROM labels").fetchall()


def test_without_a_token_the_studio_is_view_only(studio_server: LiveServer, studio_pages) -> None:
    sid = _seeded(studio_server)
    poll_json(studio_server.client(), f"/api/sessions/{sid}",
              lambda s: s["current_proposal"]["safety"] != "checking")
    page = studio_pages(studio_server, None)
    page.get_by_text("view only").wait_for()
    press(page, "Success")
    page.get_by_text("the studio is view-only without a token").wait_for(timeout=60000)
    press(page, "STOP")  # anyone may stop: it is always safe
    page.get_by_text("STOPPED").first.wait_for(timeout=60000)
    session = studio_server.client().get(f"/api/sessions/{sid}").json()
    assert session["iteration"] == 0 and session["safety_check"] == "auto"
    assert _labels(studio_server) == []


def test_a_labeler_answers_only_its_own_session(studio_server: LiveServer, studio_pages) -> None:
    admin = studio_server.admin()
    sid = _seeded(studio_server)
    other = admin.post("/api/sessions", json={"demonstration_id": admin.get(
        f"/api/sessions/{sid}").json()["demonstration_id"], "name": "another"}).json()["id"]
    foreign = admin.post(f"/api/sessions/{other}/share").json()["token"]
    page = studio_pages(studio_server, foreign)
    page.get_by_text(f"labeler of session {other}").wait_for()
    # its view opens on its own session; it picks another one in its own picker
    assert page.get_by_label("Session", exact=True).input_value().startswith(f"{other}: ")
    pick_session(page, sid)
    press(page, "Success")
    page.get_by_text(f"this labeler token is for session {other}, not {sid}").wait_for()
    assert admin.get(f"/api/sessions/{sid}").json()["iteration"] == 0


def test_an_admin_label_carries_its_token(studio_server: LiveServer, studio_pages) -> None:
    admin = studio_server.admin()
    sid = _seeded(studio_server)
    page = studio_pages(studio_server, studio_server.admin_token)
    page.get_by_text("signed in as admin").wait_for()
    pick_session(page, sid)  # a new view shows the newest session
    press(page, "Success")
    page.get_by_text("Recorded success").wait_for(timeout=60000)
    assert admin.get(f"/api/sessions/{sid}").json()["iteration"] == 1
    ((_, token_id),) = _labels(studio_server)
    with sqlite3.connect(studio_server.data_dir / "forkful.db") as db:
        (role,) = db.execute("SELECT role FROM tokens WHERE id = ?", (token_id,)).fetchone()
    assert token_id is not None and role == "admin"


def test_each_browser_picks_its_own_session(studio_server: LiveServer, studio_pages) -> None:
    """Round two, finding 2, in two Chromium pages: a view-only viewer switches its own
    picker; the admin's page still shows its session, and its Success labels that one."""
    admin = studio_server.admin()
    sid = _seeded(studio_server)
    other = admin.post("/api/sessions", json={"demonstration_id": admin.get(
        f"/api/sessions/{sid}").json()["demonstration_id"], "name": "viewer pick"}).json()["id"]
    for s in (sid, other):
        poll_json(studio_server.client(), f"/api/sessions/{s}",
                  lambda x: x["current_proposal"]["safety"] != "checking")
    before = {s: admin.get(f"/api/sessions/{s}").json()["iteration"] for s in (sid, other)}
    owner = studio_pages(studio_server, studio_server.admin_token)
    pick_session(owner, sid)
    viewer = studio_pages(studio_server, None)
    pick_session(viewer, other)
    viewer.get_by_text("viewer pick").first.wait_for()
    assert owner.get_by_label("Session", exact=True).input_value().startswith(f"{sid}: ")
    press(owner, "Success")
    owner.get_by_text("Recorded success").wait_for(timeout=60000)
    after = {s: admin.get(f"/api/sessions/{s}").json()["iteration"] for s in (sid, other)}
    assert after == {sid: before[sid] + 1, other: before[other]}, (before, after)
    assert viewer.get_by_label("Session", exact=True).input_value().startswith(f"{other}: ")


def test_origins_are_checked_and_viser_is_not_reachable_directly(
        studio_server: LiveServer) -> None:
    ws = studio_server.base_url.replace("http://", "ws://") + "/studio"
    own = studio_server.base_url
    assert _run(_open(ws, "http://evil.example")) == "refused 403"
    assert _run(_open(ws, own)) == "open"
    # viser itself listens on loopback only, and closes what did not come through /studio.
    listening = _listening_addresses(studio_server.studio_port)
    assert listening and all(a.startswith("127.0.0.1") for a in listening), listening
    direct = _run(_open(f"ws://127.0.0.1:{studio_server.studio_port}/", None))
    assert direct.startswith("closed"), direct


def test_the_viser_port_serves_no_page(studio_server: LiveServer) -> None:
    """Finding 9 of issue 31: viser's own page (no CSP) is not served on its port; the
    studio's page comes from the API's /studio/, with the CSP."""
    for path in ("/", "/index.html", "/assets/"):
        reply = httpx.get(f"http://127.0.0.1:{studio_server.studio_port}{path}")
        assert reply.status_code == 404, (path, reply.status_code)
        assert reply.headers["content-security-policy"].startswith("default-src 'none'")
        assert "<script" not in reply.text and "/studio/" in reply.text
    page = httpx.get(f"{studio_server.base_url}/studio/")
    assert page.status_code == 200 and "<script" in page.text
    assert "script-src" in page.headers["content-security-policy"]


def _listening_addresses(port: int) -> list[str]:
    """Local addresses in LISTEN state on ``port`` (from /proc/net/tcp, IPv4)."""
    out = []
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        address, hex_port = local.split(":")
        if state == "0A" and int(hex_port, 16) == port:
            octets = [str(int(address[i:i + 2], 16)) for i in (6, 4, 2, 0)]
            out.append(".".join(octets))
    return out
