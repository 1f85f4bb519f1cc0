"""axe-core on every state of the tablet page and on the studio: no serious or critical
violation. A keyboard alone labels a Failure with its interval. Screenshots at phone,
tablet and desktop sizes go to ``artifacts/``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from page_helpers import wait_js
from server_process import LiveServer, label, poll_json, ur5_wave_session

SIZES = {"phone": (390, 844), "tablet": (820, 1180), "desktop": (1280, 800)}


def _audit(page, where: str) -> None:
    from axe_playwright_python.sync_playwright import Axe

    results = Axe().run(page)
    bad = [v for v in results.response["violations"]
           if v["impact"] in ("serious", "critical")]
    detail = "; ".join(f"{v['id']} ({v['impact']}): {v['help']} at "
                       f"{[n['target'] for n in v['nodes']][:3]}" for v in bad)
    assert not bad, f"{where}: {detail}"


def _shots(browser, url: str, name: str, artifacts: Path, ready: str) -> None:
    for size, (w, h) in SIZES.items():
        page = browser.new_page(viewport={"width": w, "height": h})
        page.goto(url)
        wait_js(page, ready)
        page.screenshot(path=str(artifacts / f"a11y-{name}-{size}.png"), full_page=True)
        page.close()


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory):
    # Its own server: STOP below must not stop another module's motions.
    server = LiveServer(tmp_path_factory.mktemp("a11y")).start()
    yield server
    server.stop()


def test_every_state_of_the_tablet_page_passes_axe(live, browser, artifacts: Path) -> None:
    admin = live.admin()
    page = browser.new_page(viewport={"width": 820, "height": 1180})
    page.goto(live.base_url + "/")
    wait_js(page, "document.querySelectorAll('#sessions .card').length > 0")
    _audit(page, "the list")
    _shots(browser, live.base_url + "/", "list", artifacts,
           "document.querySelectorAll('#sessions .card').length > 0")

    sid = ur5_wave_session(admin, 4.0, wait_for_check=True)
    page.goto(f"{live.base_url}/?session={sid}")
    wait_js(page, "document.querySelector('#legend').children.length === 6")
    _audit(page, "a session without a token")

    link = admin.post(f"/api/sessions/{sid}/share").json()["url"]
    page = browser.new_page(viewport={"width": 820, "height": 1180})  # a fresh load
    page.goto(link)
    wait_js(page, "!document.querySelector('#btn-failure').disabled")
    _audit(page, "a session from a share link")
    page.fill("#fail-from", "1")
    page.fill("#fail-to", "2")
    page.click("#btn-failure")
    wait_js(page, "document.querySelector('#message').textContent.includes('failure')")
    _audit(page, "after Failure with an interval marked")
    _shots(browser, link, "session", artifacts,
           "document.querySelector('#legend').children.length === 6")

    t = np.arange(200) / 50.0
    q = np.tile([1.2, 0.3, -1.2, -0.6, 0.0], (200, 1))
    q[:, 0] = 1.2 - 1.2 * np.clip((t - 1.0) / 0.3, 0, 1)
    demo = admin.post("/api/demonstrations", json={
        "robot": "pepper_left_arm", "times": t.tolist(), "positions": q.tolist(),
        "name": "too fast"}).json()["id"]
    unsafe = admin.post("/api/sessions", json={"demonstration_id": demo,
                                               "safety_check": "warn"}).json()["id"]
    page.goto(f"{live.base_url}/?session={unsafe}")
    page.wait_for_selector("#safety.unsafe")
    wait_js(page, "document.querySelector('#alert').textContent.includes('Unsafe in simulation')")
    assert page.get_attribute("#alert", "role") == "alert"  # said at once
    _audit(page, "an unsafe proposal")

    done = admin.post("/api/sessions", json={"demonstration_id": 1, "max_iterations": 1}
                      ).json()["id"]
    assert label(admin, done, 0, {"success": True}).status_code == 200
    page = browser.new_page(viewport={"width": 820, "height": 1180})
    page.goto(f"{live.base_url}/?session={done}#token={live.admin_token}")
    wait_js(page, "!document.querySelector('#done').hidden")
    _audit(page, "a finished session")
    page.click("#stop-all")
    wait_js(page, "document.querySelector('#stop-message').textContent.includes('STOPPED')")
    _audit(page, "after STOP")
    skill = admin.get("/api/skills").json()[0]["id"]
    page.goto(f"{live.base_url}/?skill={skill}")
    wait_js(page, "document.querySelectorAll('#k-versions tbody tr').length > 0")
    _audit(page, "a skill page")


def test_a_keyboard_alone_labels_a_failure_with_its_interval(live, browser) -> None:
    admin = live.admin()
    sid = ur5_wave_session(admin, 4.0, wait_for_check=True)
    link = admin.post(f"/api/sessions/{sid}/share").json()["url"]
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(link)
    wait_js(page, "!document.querySelector('#btn-failure').disabled")
    page.focus("#fail-from")  # reached with Tab like any field; typed, not dragged
    page.keyboard.type("0.5")
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.id") == "fail-to"
    page.keyboard.type("1.5")
    page.keyboard.press("Tab")
    wait_js(page, "document.querySelector('#drag-text').textContent.includes('Marked 0.5')")
    # "clear mark" comes after the fields it clears in the tab order
    assert page.evaluate("""() => Boolean(document.querySelector('#fail-to')
        .compareDocumentPosition(document.querySelector('#clear-interval'))
        & Node.DOCUMENT_POSITION_FOLLOWING)""")
    # Tab on to Failure, and answer with Enter.
    for _ in range(10):
        if page.evaluate("document.activeElement.id") == "btn-failure":
            break
        page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.id") == "btn-failure"
    page.keyboard.press("Enter")
    state = poll_json(admin, f"/api/sessions/{sid}", lambda s: s["iteration"] == 1)
    assert state["history"][0]["label"] is False
    assert state["history"][0]["failure_intervals"] == [[0.5, 1.5]]
    # Focus stays on the message line, not on <body> and not on an answer: a second Enter
    # once the next proposal is checked answers nothing (issue 32, point 5).
    wait_js(page, "!document.querySelector('#btn-success').disabled", timeout=60000)
    assert page.evaluate("document.activeElement.id") == "message"
    page.keyboard.press("Enter")
    # label() would disable the answers at once, before any reply: they stay enabled
    assert page.evaluate("!document.querySelector('#btn-success').disabled")
    assert admin.get(f"/api/sessions/{sid}").json()["iteration"] == 1
    page.keyboard.press("Shift+Tab")  # and the answers are one key away
    assert page.evaluate("document.activeElement.id") == "btn-failure"
    # One polite, atomic announcement of what is asked now, not six rewritten nodes.
    said = page.locator("#announce").inner_text()
    assert said.startswith("Proposal 2 of 10, δ 0.05, ") and said.endswith(
        "passed the simulation check."), said
    assert page.get_attribute("#announce", "aria-atomic") == "true"
    assert page.locator("section.status[aria-live]").count() == 0
    assert page.locator("#live-text").inner_text() == "live"


def test_the_studio_page_passes_axe(browser, tmp_path: Path, artifacts: Path) -> None:
    studio = LiveServer(tmp_path / "data", studio=True).start()
    try:
        page = browser.new_page(viewport={"width": 820, "height": 1180})
        page.goto(studio.studio_url)
        page.wait_for_selector("canvas", timeout=60000)
        wait_js(page, "document.querySelectorAll('button').length > 5", timeout=60000)
        _audit(page, "the studio")
        heights = page.evaluate("""[...document.querySelectorAll('button')]
            .filter(b => ['STOP', 'Success', 'Failure'].includes(b.textContent.trim()))
            .map(b => b.getBoundingClientRect().height)""")
        assert heights and min(heights) >= 44, heights
        panel = page.evaluate("""(() => {
            const c = document.querySelector('canvas').getBoundingClientRect();
            return c.width * c.height; })()""")
        assert panel >= 0.6 * 820 * 1180  # the scene keeps most of the tablet's screen
        page.screenshot(path=str(artifacts / "a11y-studio-tablet.png"))
    finally:
        studio.stop()


def test_the_api_docs_need_no_internet(live, browser) -> None:
    page = browser.new_page()
    outside: list[str] = []

    def only_here(route) -> None:  # a care facility without internet
        if route.request.url.startswith(live.base_url):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    page.route("**/*", only_here)
    html = live.client().get("/docs").text
    assert "cdn.jsdelivr" not in html and "/docs-assets/swagger-ui-bundle.js" in html
    page.goto(live.base_url + "/docs")
    page.wait_for_selector(".swagger-ui .info .title", timeout=30000)
    assert "Forkful" in page.locator(".swagger-ui .info .title").inner_text()
    assert page.locator(".opblock").count() > 20  # every route, rendered
    page.goto(live.base_url + "/redoc")
    page.wait_for_selector("h1", timeout=30000)
    assert not outside, outside
