"""The 3D studio inside ``forkful serve``, driven in headless Chromium."""

from __future__ import annotations

import re
from pathlib import Path

import httpx
from page_helpers import frames_drawn, wait_js
from server_process import LiveServer, label
from studio_probe import STUDIO_CONTEXT, press, studio_address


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
    printed = studio_server.log.read_text()
    assert "3D studio" in printed
    # viser's own address is not advertised: it serves no page (issue 32, point 3)
    assert f":{studio_server.studio_port}" not in printed, printed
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
    second = signed_in(browser, studio_server, None, viewport={"width": 900, "height": 700},
                       device_scale_factor=STUDIO_CONTEXT["device_scale_factor"])
    first.goto(studio_server.studio_url)  # drawn in full: its screenshot is looked at
    second.goto(studio_address(studio_server))
    for page in (first, second):
        page.wait_for_selector("canvas", timeout=30000)
        # A view draws its proposal last, once its controls and their callbacks are made.
        page.get_by_text("proposal 1 of").wait_for(timeout=30000)
    press(first, "Success")
    first.get_by_text("Recorded success").wait_for(timeout=60000)

    state = studio_server.client().get(f"/api/sessions/{sid}").json()
    assert state["iteration"] == 1 and state["history"][0]["label"] is True
    second.get_by_text("proposal 2 of").wait_for(timeout=60000)  # the other browser
    wait_js(tablet,
        "document.querySelector('#s-iter').textContent.startsWith('2 of')", timeout=15000)

    # And the other way round: a REST label shows up in the studio.
    n = state["current_proposal"]["n"]
    label(studio_server.admin(), sid, n, {"success": False})
    first.get_by_text("proposal 3 of").wait_for(timeout=60000)
    frames_drawn(first)
    first.screenshot(path=str(artifacts / "studio.png"))
    assert (artifacts / "studio.png").stat().st_size > 30_000
    for page in (tablet, first, second):  # an open studio page keeps drawing
        page.context.close()


def test_the_studio_panel_reads_plainly(studio_server: LiveServer, browser,
                                        artifacts: Path) -> None:
    """Issue 32, point 7, in Chromium at a tablet's 820 px: the joint plot's legend names
    every joint's two lines, the failure-mark fields start empty (they showed 0), and the
    page logs no error and no failed request (an uncaught EvalError and a failed blob:
    image were seen: the wrist camera's image is now added only with a plating run)."""
    problems: list[str] = []
    page = browser.new_page(viewport={"width": 820, "height": 1180})
    page.on("pageerror", lambda e: problems.append(f"page error: {e} {e.stack}"))
    said: list[str] = []
    page.on("console", lambda m: problems.append(f"console: {m.text}")
            if m.type == "error" else said.append(m.text))
    page.on("requestfailed", lambda r: problems.append(f"failed: {r.url} {r.failure}"))
    page.goto(studio_server.studio_url)
    page.get_by_text(re.compile(r"proposal \d+ of")).wait_for(timeout=60000)
    legend = page.locator(".u-legend").first
    legend.wait_for(timeout=30000)
    names = httpx.get(f"{studio_server.base_url}/api/robots/pepper_left_arm").json()[
        "joint_names"]
    text = legend.inner_text()
    for name in names:
        assert f"{name} (demo)" in text and text.count(name) == 2, (name, text)
    for field in ("from", "to"):
        assert page.get_by_role("textbox", name=field, exact=True).input_value() == ""
    page.get_by_label("Play").uncheck()  # settle: the legend and fields are drawn
    page.get_by_text("Failed between (s)").scroll_into_view_if_needed()
    page.screenshot(path=str(artifacts / "studio-plot-820.png"))
    assert problems == [], problems
    # viser's splat sorter, refused by the CSP as it must be, is said once as information
    assert sum("splat sorter is off" in line for line in said) == 1, said
    page.close()
