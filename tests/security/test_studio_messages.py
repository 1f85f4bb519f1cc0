"""Round two, finding 1: a studio client changes only the values of controls, never their
callbacks or structure. A raw viser WebSocket client, view only, sends STOP's button
``{"update_cb": []}`` and ``{"removed": true}``; an admin's STOP still stops a feeding run."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
from server_process import LiveServer, poll_json
from studio_probe import RawStudio
from studio_probe import run as _run


@pytest.fixture(scope="module")
def studio_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    live = LiveServer(tmp_path_factory.mktemp("studio-messages"), studio=True).start()
    yield live
    live.stop()


def _admin_cookie(server: LiveServer) -> str:
    r = httpx.post(f"{server.base_url}/api/studio/login",
                   headers={"Authorization": f"Bearer {server.admin_token}"}, timeout=30)
    assert r.status_code == 204, r.text
    return "; ".join(f"{k}={v}" for k, v in r.cookies.items())


def _stopped(m: dict) -> bool:
    """The studio's message line saying what its STOP stopped."""
    return m.get("type") == "GuiUpdateMessage" and \
        "**STOPPED** feeding" in str(m.get("updates", {}).get("_markdown"))


def _feeding_running(server: LiveServer) -> None:
    admin = server.admin()
    assert admin.post("/api/feeding/start", json={"bites": 3}).status_code == 201
    poll_json(admin, "/api/feeding", lambda s: s["running"] and s["state"] == "scoop", 60)


def _estopped(server: LiveServer) -> None:
    state = poll_json(server.admin(), "/api/feeding", lambda s: not s["running"], 30)
    # the studio's STOP stops every run at once (an e-stop; REST's feeding stop is "stopped")
    assert state["state"] == "estopped", state


@pytest.mark.parametrize("attack", [{"update_cb": []}, {"removed": True},
                                    {"value": True, "update_cb": []}])
def test_a_viewer_cannot_take_stop_away(studio_server: LiveServer, attack: dict) -> None:
    _feeding_running(studio_server)

    async def attack_then_stop(cookie: str | None) -> str:
        viewer = await RawStudio.open(studio_server)
        stop = await viewer.button("STOP")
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
    _feeding_running(studio_server)

    async def admin_stop() -> None:
        owner = await RawStudio.open(studio_server, cookie=_admin_cookie(studio_server))
        stop = await owner.button("STOP")
        await owner.send({"type": "GuiUpdateMessage", "uuid": stop,
                          "updates": {"value": True}})
        await owner.wait_for(_stopped)
        await owner.close()

    _run(admin_stop())
    _estopped(studio_server)
