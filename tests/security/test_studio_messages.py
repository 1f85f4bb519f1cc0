"""Round two, finding 1: a studio client changes only the values of controls, never their
callbacks or structure. A raw viser WebSocket client, view only, sends STOP's button
``{"update_cb": []}`` and ``{"removed": true}``; an admin's STOP still stops a feeding run."""

from __future__ import annotations

import asyncio

import httpx
from server_process import LiveServer, feeding_scooping, poll_json
from studio_probe import RawStudio
from studio_probe import run as _run


def _studio_cookie(server: LiveServer, token: str | None) -> str:
    """The studio cookie ``POST /api/studio/login`` sets for ``token``."""
    r = httpx.post(f"{server.base_url}/api/studio/login",
                   headers={"Authorization": f"Bearer {token}"}, timeout=30)
    assert r.status_code == 204, r.text
    return "; ".join(f"{k}={v}" for k, v in r.cookies.items())


def _stopped(m: dict) -> bool:
    """The studio's message line saying what its STOP stopped."""
    return m.get("type") == "GuiUpdateMessage" and \
        "**STOPPED** feeding" in str(m.get("updates", {}).get("_markdown"))


def _estopped(server: LiveServer) -> None:
    state = poll_json(server.admin(), "/api/feeding", lambda s: not s["running"], 30)
    # the studio's STOP stops every run at once (an e-stop; REST's feeding stop is "stopped")
    assert state["state"] == "estopped", state


ATTACKS = ({"update_cb": []}, {"removed": True}, {"value": True, "update_cb": []},
           {"props": {"label": "gone"}})


def test_a_viewer_cannot_take_stop_away(studio_server: LiveServer) -> None:
    feeding_scooping(studio_server)

    async def attack_then_stop(cookie: str | None) -> str:
        viewer = await RawStudio.open(studio_server)
        stop = await viewer.button("STOP")
        for attack in ATTACKS:
            await viewer.send({"type": "GuiUpdateMessage", "uuid": stop, "updates": attack})
        # The viewer's own STOP press, after the attack on the same connection (viser
        # handles one connection's messages in order): anyone may stop, so this stops the
        # run, unless the attack took STOP's callback away.
        await viewer.send({"type": "GuiUpdateMessage", "uuid": stop,
                           "updates": {"value": True}})
        await viewer.wait_for(_stopped)
        await viewer.close()
        return stop

    _run(attack_then_stop(None))
    _estopped(studio_server)

    # ... and an admin's STOP from a fresh connection stops the next run too.
    feeding_scooping(studio_server)

    async def admin_stop() -> None:
        cookie = _studio_cookie(studio_server, studio_server.admin_token)
        owner = await RawStudio.open(studio_server, cookie=cookie)
        stop = await owner.button("STOP")
        await owner.send({"type": "GuiUpdateMessage", "uuid": stop,
                          "updates": {"value": True}})
        await owner.wait_for(_stopped)
        await owner.close()

    _run(admin_stop())
    _estopped(studio_server)


def test_an_open_socket_does_not_outlive_its_token(studio_server: LiveServer,
                                                   tmp_path) -> None:
    """Round two, finding 7: every studio action re-checks its token. A socket opened
    with an admin token changes the safety mode; once the token is revoked, the same
    socket's Success is refused and nothing is labelled."""
    import sqlite3

    from server_process import run_cli

    made = run_cli("token", "create", "--note", "studio, revoked soon", "--data-dir",
                   str(studio_server.data_dir), cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    token = made.stdout.strip().splitlines()[-1]
    sid = min(s["id"] for s in studio_server.client().get("/api/sessions").json())
    cookie = _studio_cookie(studio_server, token)
    before = studio_server.client().get(f"/api/sessions/{sid}").json()["iteration"]

    def control(owner: RawStudio, kind: str, label: str) -> str:
        return next(m for m in owner.seen if m.get("type") == kind
                    and m.get("props", {}).get("label") == label)["uuid"]

    async def allowed_then_revoked() -> str:
        owner = await RawStudio.open(studio_server, cookie=cookie)
        await owner.button("Success")  # the panel has arrived
        await owner.send({"type": "GuiUpdateMessage", "updates": {"value": "warn"},
                          "uuid": control(owner, "GuiDropdownMessage", "Safety check")})
        # Not asserted: the shared studio's redraw can undo this change before viser's
        # thread runs its handler (a known race, in the closing note); so wait 10 s, not 60.
        await asyncio.to_thread(  # not on this loop: the socket keeps answering pings
            poll_json, studio_server.client(), f"/api/sessions/{sid}",
            lambda s: s["safety_check"] == "warn", 10.0)
        with sqlite3.connect(studio_server.data_dir / "forkful.db") as db:
            db.execute("UPDATE tokens SET revoked_at = CURRENT_TIMESTAMP WHERE note = ?",
                       ("studio, revoked soon",))
        await owner.send({"type": "GuiUpdateMessage", "updates": {"value": True},
                          "uuid": control(owner, "GuiButtonMessage", "Success")})
        refusal = await owner.wait_for(
            lambda m: m.get("type") == "NotificationShowMessage"
            and "revoked" in m.get("props", {}).get("body", ""))
        await owner.close()
        return refusal["props"]["body"]

    said = _run(allowed_then_revoked())
    assert "sign in again" in said
    after = studio_server.client().get(f"/api/sessions/{sid}").json()
    assert after["iteration"] == before  # the revoked token labelled nothing
    admin = studio_server.admin()
    assert admin.patch(f"/api/sessions/{sid}", json={"safety_check": "auto"}).status_code == 200
