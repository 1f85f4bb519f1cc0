"""Finding 5: script in every user-writable field stays inert text on the tablet page and
in the studio, and every page carries the security headers."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from page_helpers import wait_js
from server_process import LiveServer, label

IMG = '<img src=x onerror="document.title=\'XSS\'">'
FRAME = '<iframe srcdoc="<script>parent.document.title=\'XSS\'</script>"></iframe>'
PAYLOAD = f"{IMG}{FRAME}<b>bold</b>**md**"


@pytest.fixture(scope="module")
def poisoned(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[LiveServer, int]]:
    live = LiveServer(tmp_path_factory.mktemp("xss"), studio=True).start()
    admin = live.admin()
    t = np.arange(40) * 0.1
    q = np.column_stack([0.3 * np.sin(t), 0.2 + 0 * t, -1.0 + 0.1 * t, -0.5 + 0 * t, 0 * t])
    demo = admin.post("/api/demonstrations", json={
        "robot": "pepper_left_arm", "times": t.tolist(), "positions": q.tolist(),
        "name": PAYLOAD[:200]})
    assert demo.status_code == 201, demo.text
    sid = admin.post("/api/sessions", json={"demonstration_id": demo.json()["id"],
                                            "name": PAYLOAD[:200]}).json()["id"]
    r = label(admin, sid, 0, {"success": False, "note": PAYLOAD,
                              "failure_intervals": [[0.5, 1.0]]})
    assert r.status_code == 200, r.text
    live.stop()  # the studio starts on the newest session: this one
    live.start()
    yield live, sid
    live.stop()


def _inert(page) -> None:
    """Called once the page shows every piece of user text it will: the text is text. Had
    any of it been parsed as HTML, its elements would be in the page from then on (the
    title is the script's, should one of them have run already)."""
    assert page.title() != "XSS"
    assert page.evaluate("document.querySelectorAll('iframe, img[src=x], b').length") == 0


def test_the_tablet_shows_user_text_as_text(poisoned, browser) -> None:
    live, sid = poisoned
    page = browser.new_page()
    page.goto(f"{live.base_url}/")
    # the list is drawn at once, every card with its name
    page.locator(".card .title", has_text="<img src=x").first.wait_for(timeout=30000)
    _inert(page)
    page.goto(f"{live.base_url}/?session={sid}")
    wait_js(page, "document.querySelector('#s-name').textContent.includes('<iframe')")
    # the name, then the history with the label's note: the last of the user's text
    wait_js(page, "[...document.querySelectorAll('#history li')]"
                  ".some(li => li.textContent.includes('<img src=x'))")
    _inert(page)
    headers = page.request.get(f"{live.base_url}/").headers
    csp = headers["content-security-policy"]
    assert "script-src 'self'" in csp and "unsafe-inline" not in csp.split("script-src")[1]
    assert "frame-ancestors 'none'" in csp and headers["x-frame-options"] == "DENY"
    assert headers["x-content-type-options"] == "nosniff"
    assert headers["referrer-policy"] == "no-referrer"
    api = page.request.get(f"{live.base_url}/api/sessions").headers
    assert api["x-frame-options"] == "DENY" and "content-security-policy" in api


def test_the_studio_shows_user_text_as_text(poisoned, studio_pages) -> None:
    live, _ = poisoned
    # open once the view shows its proposal, which it draws last (the names before it)
    page = studio_pages(live, None)
    page.get_by_text("bold</b>").first.wait_for(timeout=60000)  # the name, as text
    _inert(page)
    assert "frame-ancestors 'none'" in page.request.get(live.studio_url).headers[
        "content-security-policy"]
