"""Round two, finding 1: a studio client changes only the values of controls, never their
callbacks or structure. A raw viser WebSocket client, view only, sends STOP's button
``{"update_cb": []}`` and ``{"removed": true}``; an admin's STOP still stops a feeding run."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator

import httpx
import pytest
from server_process import LiveServer, feeding_running, no_feeding_left, poll_json
from studio_probe import RawStudio, press
from studio_probe import run as _run


@pytest.fixture(autouse=True)
def _no_run_left(studio_server: LiveServer) -> Iterator[None]:
    """Each test starts without a feeding run, whatever the test before it did."""
    yield
    no_feeding_left(studio_server)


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
    feeding_running(studio_server)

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
    feeding_running(studio_server)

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


def test_after_the_attack_a_stop_in_chromium_stops(studio_server: LiveServer,
                                                  studio_pages) -> None:
    """Finding 1 in headless Chromium: after a raw viewer's attacks on STOP, an admin's
    STOP pressed in a real browser stops a feeding run."""
    feeding_running(studio_server)

    async def attack() -> None:
        viewer = await RawStudio.open(studio_server)
        stop = await viewer.button("STOP")
        for attack in ATTACKS:
            await viewer.send({"type": "GuiUpdateMessage", "uuid": stop, "updates": attack})
        await viewer.close()

    _run(attack())
    page = studio_pages(studio_server, studio_server.admin_token,
                        shown="signed in as admin")  # (it shows the run)
    press(page, "STOP")
    page.get_by_text("STOPPED").first.wait_for(timeout=60000)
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
    # the newest session: the one a new view shows
    sid = max(s["id"] for s in studio_server.client().get("/api/sessions").json())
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
        # Each browser's own view: no other redraw can undo this change before viser's
        # thread runs its handler (the shared studio could), so it is asserted.
        changed = await asyncio.to_thread(  # not on this loop: the socket answers pings
            poll_json, studio_server.client(), f"/api/sessions/{sid}",
            lambda s: s["safety_check"] == "warn", 60.0)
        assert changed["safety_check"] == "warn", changed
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


def _markdown(m: dict) -> str:
    return str(m.get("updates", {}).get("_markdown", "")) if m.get(
        "type") == "GuiUpdateMessage" else str(m.get("props", {}).get("_markdown", ""))


def test_each_browser_has_its_own_picker(studio_server: LiveServer) -> None:
    """Round two, finding 2: each browser has its own picker, replay and labels. A
    view-only viewer switches its session picker to another session; the admin's studio
    still shows the first, and its Success labels the first (the picker was shared, and
    an admin's next Success went to the viewer's choice)."""
    admin = studio_server.admin()
    sid = min(s["id"] for s in studio_server.client().get("/api/sessions").json())
    demo = admin.get(f"/api/sessions/{sid}").json()["demonstration_id"]
    other = admin.post("/api/sessions", json={"demonstration_id": demo,
                                              "name": "viewer pick"}).json()["id"]
    for s in (sid, other):
        poll_json(studio_server.client(), f"/api/sessions/{s}",
                  lambda x: x["current_proposal"]["safety"] != "checking")
    before = {s: studio_server.client().get(f"/api/sessions/{s}").json()["iteration"]
              for s in (sid, other)}

    async def pick(client: RawStudio, session: int, name: str) -> None:
        picker = (await client.wait_for(
            lambda m: m.get("type") == "GuiDropdownMessage"
            and m.get("props", {}).get("label") == "Session"))["uuid"]
        earlier = {id(m) for m in client.seen}  # the redraw this pick makes, not an old one
        await client.send({"type": "GuiUpdateMessage", "uuid": picker,
                           "updates": {"value": f"{session}: {name}"}})
        await client.wait_for(lambda m: f"**{name}**" in _markdown(m) and id(m) not in earlier)

    async def switch_then_answer() -> None:
        owner = await RawStudio.open(studio_server, cookie=_studio_cookie(
            studio_server, studio_server.admin_token))
        success = await owner.button("Success")
        first = admin.get(f"/api/sessions/{sid}").json()["name"]
        await pick(owner, sid, first)  # a new view shows the newest session
        seen = len(owner.seen)
        viewer = await RawStudio.open(studio_server)
        await pick(viewer, sid, first)
        await pick(viewer, other, "viewer pick")  # its own view follows its own picker
        await owner.send({"type": "GuiUpdateMessage", "uuid": success,
                          "updates": {"value": True}})
        await owner.wait_for(lambda m: "Recorded success" in _markdown(m))
        assert not any("viewer pick" in _markdown(m) for m in owner.seen[seen:])
        await viewer.close()
        await owner.close()

    _run(switch_then_answer())
    after = {s: studio_server.client().get(f"/api/sessions/{s}").json()["iteration"]
             for s in (sid, other)}
    assert after == {sid: before[sid] + 1, other: before[other]}, (before, after)


def test_a_browser_looks_at_its_arm_and_dishes(studio_server: LiveServer) -> None:
    """Issue 32, point 7: a new view points its browser's camera at ``framing``'s point.
    (viser moves look_at along with a later position, so the order of the two matters:
    set the other way round, the camera looked past the arm at the empty table.)"""
    import numpy as np

    from forkful.robots.models.registry import load_robot
    from forkful.robots.simulation.layouts import layout_for
    from forkful.web.studio.scene import framing

    async def camera() -> tuple[str, list, list]:
        client = await RawStudio.open(studio_server)
        robot = (await client.wait_for(lambda m: m.get("type") == "GuiDropdownMessage"
                                       and m.get("props", {}).get("label") == "Robot"))
        await client.wait_for(lambda m: m.get("type") == "SetCameraLookAtMessage")
        await client.wait_for(lambda m: "proposal" in _markdown(m))  # the view is drawn
        said = {kind: [m for m in client.seen if m.get("type") == kind][-1]
                for kind in ("SetCameraLookAtMessage", "SetCameraPositionMessage")}
        await client.close()
        return (robot["value"], said["SetCameraLookAtMessage"]["look_at"],
                said["SetCameraPositionMessage"]["position"])

    name, look_at, position = _run(camera())  # type: ignore[misc]
    want_position, want_look_at = framing(layout_for(name), load_robot(name).reach)
    np.testing.assert_allclose(look_at, want_look_at, atol=1e-6)
    np.testing.assert_allclose(position, want_position, atol=1e-6)
