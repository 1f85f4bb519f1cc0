"""Issue 32, point 1: STOP works from every Forkful page without a token. The rule
(docs/security.md): a stop needs a token, or ``X-Forkful-Stop: 1`` from this server's own
origin (or from no web page at all); it only stops, and a stop without a token is logged
with the client's address."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from page_helpers import wait_js
from server_process import LiveServer, feeding_running, no_feeding_left, poll_json

STOP = {"X-Forkful-Stop": "1"}


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    server = LiveServer(tmp_path_factory.mktemp("stop-without-token")).start()
    yield server
    server.stop()


@pytest.fixture(autouse=True)
def _no_run_left(live: LiveServer) -> Iterator[None]:
    """Each test starts without a feeding run, whatever the test before it did."""
    yield
    no_feeding_left(live)


def _stopped(server: LiveServer) -> dict:
    return poll_json(server.client(), "/api/feeding", lambda s: not s["running"], 30)


def test_the_rule_over_rest(live: LiveServer) -> None:
    anonymous = live.client()
    for path in ("/api/stop", "/api/feeding/stop", "/api/plating/stop"):
        refused = anonymous.post(path)
        assert refused.status_code == 401 and "X-Forkful-Stop" in refused.json()["detail"]
        foreign = anonymous.post(path, headers={**STOP, "Origin": "https://evil.example"})
        assert foreign.status_code == 401, path  # another site cannot stop the arm
    feeding_running(live)
    stopped = anonymous.post("/api/stop", headers={**STOP, "Origin": live.base_url})
    assert stopped.status_code == 200, stopped.text
    assert stopped.json()["feeding"] in ("stopped", "estopped")
    assert _stopped(live)["running"] is False
    # an expired or revoked token on the page does not keep it from stopping
    stale = live.client("fk_" + "x" * 43).post("/api/feeding/stop", headers=STOP)
    assert stale.status_code == 200, stale.text
    assert "stop without a token from 127.0.0.1" in live.log.read_text()


@pytest.mark.parametrize("width", [390, 1280])
def test_stop_from_every_page_without_a_token(live: LiveServer, browser, artifacts: Path,
                                              width: int) -> None:
    sid = min(s["id"] for s in live.client().get("/api/sessions").json())
    skill = live.client().get("/api/skills").json()[0]["id"]
    pages = {"list": "/", "session": f"/?session={sid}", "skill": f"/?skill={skill}"}
    for name, path in pages.items():
        feeding_running(live)
        page = browser.new_page(viewport={"width": width, "height": 900})
        page.goto(live.base_url + path)
        page.get_by_role("button", name="STOP").click()
        wait_js(page, "document.querySelector('#stop-message').textContent"
                      ".startsWith('STOPPED')", timeout=30000)
        assert "feeding estopped" in page.locator("#stop-message").inner_text()
        assert _stopped(live)["running"] is False, name
        if name == "list":
            page.screenshot(path=str(artifacts / f"stop-without-token-{width}.png"))
        page.close()
