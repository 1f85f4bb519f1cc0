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


def _refusal(m: dict) -> bool:
    return m.get("type") == "NotificationShowMessage" and \
        m.get("props", {}).get("title") == "Not allowed"


@pytest.mark.parametrize("attack", [{"update_cb": []}, {"removed": True},
                                    {"value": True, "update_cb": []}])
def test_a_viewer_cannot_take_stop_away(studio_server: LiveServer, attack: dict) -> None:
    admin = studio_server.admin()
    assert admin.post("/api/feeding/start", json={"bites": 3}).status_code == 201
    poll_json(admin, "/api/feeding", lambda s: s["running"] and s["state"] == "scoop", 60)

    async def attack_then_stop() -> str:
        viewer = await RawStudio.open(studio_server)
        stop = await viewer.button("STOP")
        await viewer.send({"type": "GuiUpdateMessage", "uuid": stop, "updates": attack})
        # The viewer's own STOP press, after the attack on one connection: its refusal
        # comes back only if STOP's callback is still there, and proves the attack was
        # handled first (viser handles one connection's messages in order).
        await viewer.send({"type": "GuiUpdateMessage", "uuid": stop,
                           "updates": {"value": True}})
        await viewer.wait_for(_refusal)
        await viewer.close()
        owner = await RawStudio.open(studio_server, cookie=_admin_cookie(studio_server))
        assert await owner.button("STOP") == stop
        await owner.send({"type": "GuiUpdateMessage", "uuid": stop,
                          "updates": {"value": True}})
        await owner.wait_for(lambda m: m.get("type") == "GuiUpdateMessage"
                             and "**STOPPED**" in str(m.get("updates", {}).get("_markdown")))
        await owner.close()
        return stop

    _run(attack_then_stop())
    state = poll_json(admin, "/api/feeding", lambda s: not s["running"], 30)
    # the studio's STOP stops every run at once (an e-stop; REST's feeding stop is "stopped")
    assert state["running"] is False and state["state"] == "estopped", state
