"""The 3D studio inside ``forkful serve``, driven in headless Chromium."""

from __future__ import annotations

from pathlib import Path

import httpx
from page_helpers import wait_js
from server_process import LiveServer, label


def signed_in(browser, server: LiveServer, token: str | None, **page_args):
    """A page in a browser context whose studio cookie carries ``token``."""
    context = browser.new_context(**page_args)
    if token is not None:
        r = context.request.post(f"{server.base_url}/api/studio/login",
                                 headers={"Authorization": f"Bearer {token}"})
        assert r.status == 204, r.text()
    return context.new_page()


def test_serve_announces_the_studio(studio_server: LiveServer) -> None:
    assert httpx.get(f"{studio_server.base_url}/api/studio").json()["url"] == (
        studio_server.studio_url)
    assert "3D studio" in studio_server.log.read_text()
    page = httpx.get(studio_server.studio_url, timeout=10)
    assert page.status_code == 200 and "<html" in page.text.lower()
    assert "frame-ancestors 'none'" in page.headers["content-security-policy"]


def test_label_in_the_studio_shows_everywhere(studio_server: LiveServer, browser,
                                              artifacts: Path) -> None:
    sid = studio_server.client().get("/api/sessions").json()[0]["id"]
    tablet = browser.new_page(viewport={"width": 1000, "height": 700})
    tablet.goto(f"{studio_server.base_url}/?session={sid}")
    tablet.wait_for_selector("#live.on", timeout=15000)
    assert tablet.locator("#studio-link").get_attribute("href") == studio_server.studio_url

    first = signed_in(browser, studio_server, studio_server.admin_token,
                      viewport={"width": 1200, "height": 800})
    second = signed_in(browser, studio_server, None, viewport={"width": 900, "height": 700})
    for page in (first, second):
        page.goto(studio_server.studio_url)
        page.wait_for_selector("canvas", timeout=30000)
        page.get_by_text("proposal 1 of").wait_for(timeout=30000)
    first.wait_for_timeout(3000)  # software WebGL draws a few frames a second
    first.get_by_role("button", name="Success").click()
    first.get_by_text("Recorded success").wait_for(timeout=15000)

    state = studio_server.client().get(f"/api/sessions/{sid}").json()
    assert state["iteration"] == 1 and state["history"][0]["label"] is True
    second.get_by_text("proposal 2 of").wait_for(timeout=15000)  # the other browser
    wait_js(tablet,
        "document.querySelector('#s-iter').textContent.startsWith('2 of')", timeout=15000)

    # And the other way round: a REST label shows up in the studio.
    n = state["current_proposal"]["n"]
    label(studio_server.admin(), sid, n, {"success": False})
    first.get_by_text("proposal 3 of").wait_for(timeout=15000)
    first.wait_for_timeout(1500)
    first.screenshot(path=str(artifacts / "studio.png"))
    assert (artifacts / "studio.png").stat().st_size > 30_000
