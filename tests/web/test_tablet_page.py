"""The tablet page in headless Chromium against ``forkful serve`` on loopback."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from page_helpers import frames_drawn, wait_js
from server_process import poll_json, ur5_wave_session


def _painted(page, selector: str) -> int:
    """How many pixels of a canvas are not transparent."""
    return page.evaluate("""(sel) => {
        const c = document.querySelector(sel);
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++; return n; }""",
                         selector)


def test_share_link_label_and_live_update(server, browser, artifacts: Path) -> None:
    admin = server.admin()
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    sid = admin.post("/api/sessions", json={"demonstration_id": demo, "delta0": 0.1,
                                            "max_iterations": 6,
                                            "name": "browser test"}).json()["id"]
    link = admin.post(f"/api/sessions/{sid}/share").json()["url"]

    watcher = browser.new_page(viewport={"width": 1024, "height": 768})
    watcher.goto(f"{server.base_url}/?session={sid}")
    watcher.wait_for_selector("#live.on", timeout=15000)
    assert watcher.get_by_role("button", name="Success").is_disabled()  # no token: read-only

    tablet = browser.new_page(viewport={"width": 1280, "height": 800}, has_touch=True)
    tablet.goto(link)
    wait_js(tablet, "document.querySelector('#legend').children.length === 5")
    assert "token=" not in tablet.url  # the token leaves the address bar at once
    assert _painted(tablet, "#joints") > 5000
    assert _painted(tablet, "#deltas") > 100 and _painted(tablet, "#rough") > 1000
    assert tablet.locator("#s-delta").inner_text() == "0.1"

    # Mark where it failed by dragging over the time axis, then Failure.
    box = tablet.locator("#joints").bounding_box()
    tablet.mouse.move(box["x"] + box["width"] * 0.3, box["y"] + 80)
    tablet.mouse.down()
    tablet.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + 90, steps=6)
    tablet.mouse.up()
    assert "Marked" in tablet.locator("#drag-text").inner_text()
    tablet.wait_for_selector("#safety.safe")  # answers wait for the simulation check
    assert "Passed the simulation check" in tablet.locator("#safety").inner_text()
    tablet.get_by_role("button", name="Failure").click()
    wait_js(tablet, "document.querySelector('#message').textContent.includes('failure')")
    wait_js(tablet, "document.querySelector('#s-delta').textContent === '0.05'")
    tablet.get_by_role("button", name="Success").click()
    wait_js(tablet, "document.querySelector('#message').textContent.includes('success')")

    state = server.client().get(f"/api/sessions/{sid}").json()
    assert state["iteration"] == 2
    assert [p["label"] for p in state["history"]] == [False, True, None]
    (t0, t1), = state["history"][0]["failure_intervals"]
    assert 0 < t0 < t1
    assert {k: state["current_proposal"][k] for k in ("n", "delta")} == {"n": 2, "delta": 0.075}
    assert [p["safety"] for p in state["history"][:2]] == ["safe", "safe"]
    # The page redraws after the label's reply: wait for it rather than race it.
    wait_js(tablet, "document.querySelectorAll('#history li').length === 3")

    # The other open page followed along through Server-Sent Events.
    wait_js(watcher, "document.querySelector('#s-iter').textContent.startsWith('3 of')",
                              timeout=15000)
    assert watcher.locator("#s-bounds").inner_text() == "[0.05, 0.1]"
    frames_drawn(tablet)
    tablet.screenshot(path=str(artifacts / "tablet-session.png"), full_page=True)
    assert (artifacts / "tablet-session.png").stat().st_size > 30_000


#: Counts, in a page, the events each EventSource hears (its listener comes before the
#: page's own, so once a count is up the page has handled that event too).
COUNT_EVENTS = """(() => {
  const Native = window.EventSource;
  window.heardEvents = {};
  window.EventSource = class extends Native {
    constructor(...args) {
      super(...args);
      for (const kind of ["label", "state", "safety", "session"]) {
        this.addEventListener(kind, () => {
          window.heardEvents[kind] = (window.heardEvents[kind] || 0) + 1; });
      }
    }
  };
})();"""


@pytest.mark.parametrize("safety_check", ["off", "auto"])
def test_a_label_on_the_tablet_is_one_request(server, browser, safety_check: str) -> None:
    """Issue 33: the label's reply (samples=inline) is the session, its history and the
    next proposal's samples, so the tablet draws them without asking for the session
    and the proposal again (which cost the server twice the label), and its own label's
    event fetches nothing. A check's outcome (auto) fetches the session alone (the
    proposal's samples never change, and the rest of it is in the session's history),
    and the robot's driver, once: a safe proposal may run on it."""
    admin = server.admin()
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    sid = admin.post("/api/sessions", json={"demonstration_id": demo, "delta0": 0.1,
                                            "max_iterations": 6, "safety_check": safety_check,
                                            "name": "one request"}).json()["id"]
    link = admin.post(f"/api/sessions/{sid}/share").json()["url"]
    tablet = browser.new_page(viewport={"width": 1280, "height": 800}, has_touch=True)
    tablet.add_init_script(COUNT_EVENTS)
    tablet.goto(link)
    wait_js(tablet, "document.querySelector('#legend').children.length === 5")
    tablet.wait_for_selector("#live.on", timeout=15000)
    ready = "#safety.safe" if safety_check == "auto" else "#btn-success:not([disabled])"
    tablet.wait_for_selector(ready, timeout=30000)
    asked: list[str] = []
    tablet.on("request", lambda r: asked.append(f"{r.method} {r.url.split('/api', 1)[-1]}")
              if f"/api/sessions/{sid}" in r.url or "/api/robots" in r.url else None)
    checks = tablet.evaluate("window.heardEvents.safety || 0")
    for n, (button, label) in enumerate([("Failure", "failure"), ("Success", "success")]):
        tablet.get_by_role("button", name=button).click()
        wait_js(tablet, f"document.querySelector('#message').textContent.includes('{label}')")
        wait_js(tablet, f"document.querySelectorAll('#history li').length === {n + 2}")
        wait_js(tablet, f"(window.heardEvents.label || 0) === {n + 1}")
        tablet.wait_for_selector(ready, timeout=30000)  # (auto: the next one is checked)
    checks = tablet.evaluate("window.heardEvents.safety || 0") - checks
    tablet.evaluate("1")  # a round trip after the last event: its requests are in
    labels = [f"POST /sessions/{sid}/proposals/{n}/label?samples=inline" for n in range(2)]
    assert [a for a in asked if a.startswith("POST")] == labels, asked
    assert asked.count(f"GET /sessions/{sid}") == checks, asked  # (none when off)
    # The robot's driver (may the proposal run?) once a safe proposal, not every redraw.
    robot = admin.get(f"/api/sessions/{sid}").json()["robot"]
    assert asked.count(f"GET /robots/{robot}") == checks, asked
    assert len(asked) == len(labels) + 2 * checks, asked  # and no proposal fetched again
    assert checks == (2 if safety_check == "auto" else 0)
    state = admin.get(f"/api/sessions/{sid}").json()
    assert [p["label"] for p in state["history"]] == [False, True, None]
    assert tablet.locator("#s-iter").inner_text().startswith("3 of")
    assert tablet.locator("#s-delta").inner_text() == "0.075"
    drawn = tablet.evaluate("document.querySelector('#history').innerText")
    assert drawn.count("failure") >= 1 and drawn.count("success") >= 1, drawn
    tablet.close()


def test_session_list_links_to_sessions(server, browser, artifacts: Path) -> None:
    page = browser.new_page(viewport={"width": 1024, "height": 768})
    page.goto(server.base_url + "/")
    page.wait_for_selector("#sessions .card")
    cards = page.locator("#sessions .card")
    assert cards.count() == len(server.client().get("/api/sessions").json())
    page.screenshot(path=str(artifacts / "tablet-list.png"))
    cards.last.click()
    page.wait_for_selector("#session-view:not([hidden])")
    wait_js(page, "document.querySelector('#legend').children.length === 5")


def test_an_unsafe_proposal_is_shown_red_with_its_reason(server, browser, artifacts: Path) -> None:
    admin = server.admin()
    t = np.arange(200) / 50.0
    q = np.tile([1.2, 0.3, -1.2, -0.6, 0.0], (200, 1))
    q[:, 0] = 1.2 - 1.2 * np.clip((t - 1.0) / 0.3, 0, 1)  # far past 2 rad/s²
    demo = admin.post("/api/demonstrations", json={
        "robot": "pepper_left_arm", "times": t.tolist(), "positions": q.tolist(),
        "name": "too fast"}).json()["id"]
    sid = admin.post("/api/sessions", json={"demonstration_id": demo,
                                            "safety_check": "warn"}).json()["id"]
    link = admin.post(f"/api/sessions/{sid}/share").json()["url"]
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(link)
    page.wait_for_selector("#safety.unsafe", timeout=60000)
    banner = page.locator("#safety").inner_text()
    assert "Unsafe in simulation: LShoulderPitch exceeds 2.0 rad/s²" in banner
    item = page.locator("#history li.failure")
    assert item.count() == 1 and "exceeds" in item.inner_text()
    assert page.get_by_role("button", name="Failure").is_enabled()  # warn: the caretaker decides
    page.screenshot(path=str(artifacts / "tablet-unsafe.png"), full_page=True)


def test_the_big_stop_button_stops_a_moving_robot(server, browser, artifacts: Path) -> None:
    admin = server.admin()
    sid = ur5_wave_session(admin, 10.0, wait_for_check=True)
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        assert admin.post(f"/api/sessions/{sid}/proposals/0/execute",
                          json={"confirm": True}).status_code == 202
        page = browser.new_page(viewport={"width": 1024, "height": 768})
        page.goto(admin.post(f"/api/sessions/{sid}/share").json()["url"])
        page.get_by_role("button", name="STOP").click()
        wait_js(page,
            "document.querySelector('#stop-message').textContent.startsWith('STOPPED: ur5')")
        motion = admin.get("/api/robots/ur5").json()["driver"]["motion"]
        assert motion["state"] == "stopped" and "STOP button" in motion["reason"]
        page.screenshot(path=str(artifacts / "tablet-stop.png"))
    finally:
        admin.post("/api/robots/ur5/disconnect")


def test_run_on_the_robot_holds_while_the_page_is_open(server, browser) -> None:
    admin = server.admin()
    sid = ur5_wave_session(admin, 20.0, wait_for_check=False)  # the page waits for it
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        page = browser.new_page(viewport={"width": 1024, "height": 900})
        page.on("dialog", lambda dialog: dialog.accept())  # the explicit confirm
        page.goto(f"{server.base_url}/?session={sid}#token={server.admin_token}")
        page.wait_for_selector("#run-box:not([hidden])", timeout=60000)  # after the check
        page.get_by_role("button", name="Run on the robot").click()
        wait_js(page,
            "document.querySelector('#run-text').textContent.startsWith('Running')")
        time.sleep(1.0)
        driver = admin.get("/api/robots/ur5").json()["driver"]
        assert driver["motion"]["state"] == "running"  # kept alive by the page's heartbeats
        page.close()  # the tablet goes away mid-motion
        # The simulated arm's layer counts simulated seconds (the 20 s wave would end
        # "done"): the wait is a limit, which a busy machine only uses more of.
        motion = poll_json(admin, "/api/robots/ur5",
                           lambda r: r["driver"]["motion"]["state"] != "running"
                           )["driver"]["motion"]
        assert motion["state"] == "aborted" and "client sent no heartbeat" in motion["reason"]
    finally:
        admin.post("/api/robots/ur5/disconnect")


def test_teach_from_a_recording_on_the_tablet(server, browser, tmp_path: Path) -> None:
    """An admin uploads a recording (a pose file's arm, too) and lands on its session."""
    t = np.arange(60) / 10.0
    rows = [[ti, 0.3 * np.sin(0.3 * ti), -1.57, 1.57, -1.57, -1.57, 0.0] for ti in t]
    path = tmp_path / "wave.txt"
    path.write_text("\n".join(",".join(f"{v:.6f}" for v in r) for r in rows))
    page = browser.new_page(viewport={"width": 1024, "height": 900})
    page.goto(f"{server.base_url}/#token={server.admin_token}")
    page.wait_for_selector("#upload:not([hidden])", timeout=30000)
    page.set_input_files("#up-file", str(path))
    page.select_option("#up-robot", "ur5")
    page.get_by_role("button", name="Upload and start a session").click()
    page.wait_for_url("**/?session=*", timeout=30000)
    sid = int(page.url.split("session=")[1])
    session = server.client().get(f"/api/sessions/{sid}").json()
    demo = server.client().get(f"/api/demonstrations/{session['demonstration_id']}").json()
    assert demo["robot"] == "ur5" and demo["source"] == "kinesthetic" and demo["n"] == 60


def test_run_on_the_robot_is_offered_only_when_it_may_run(server, browser) -> None:
    admin = server.admin()
    sid = ur5_wave_session(admin, 10.0, wait_for_check=True)
    assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
    try:
        anonymous = browser.new_page()
        anonymous.goto(f"{server.base_url}/?session={sid}")
        # Live only after the session was drawn (refresh, then listen), and with no token
        # a drawing hides the run box at once: no request decides it.
        anonymous.wait_for_selector("#live.on", timeout=15000)
        assert not anonymous.locator("#run-box").is_visible()  # no token: nothing to offer
        admin_page = browser.new_page()
        admin_page.goto(f"{server.base_url}/?session={sid}#token={server.admin_token}")
        admin_page.wait_for_selector("#run-box", state="visible", timeout=30000)
    finally:
        admin.post("/api/robots/ur5/disconnect")


def _inside(box: dict, width: int, height: int) -> bool:
    return (box["x"] >= 0 and box["y"] >= 0 and box["x"] + box["width"] <= width
            and box["y"] + box["height"] <= height)


def test_stop_and_the_answers_stay_on_screen(server, browser, artifacts: Path) -> None:
    sid = server.client().get("/api/sessions").json()[-1]["id"]
    for width, height in ((320, 640), (390, 844), (820, 1180), (1280, 800)):
        page = browser.new_page(viewport={"width": width, "height": height})
        page.goto(f"{server.base_url}/?session={sid}#token={server.admin_token}")
        page.wait_for_selector("#live.on", timeout=15000)
        assert _inside(page.locator("#stop-all").bounding_box(), width, height), width
        for button in ("#btn-success", "#btn-failure"):  # without scrolling
            assert _inside(page.locator(button).bounding_box(), width, height), (width, button)
        page.mouse.wheel(0, 3000)  # and after scrolling to the plots below
        wait_js(page, "document.scrollingElement.scrollTop > 0")  # it did scroll
        frames_drawn(page, 2)
        assert _inside(page.locator("#stop-all").bounding_box(), width, height), width
        assert _inside(page.locator("#btn-success").bounding_box(), width, height), width
        page.screenshot(path=str(artifacts / f"tablet-{width}x{height}.png"))
        page.close()


def test_the_live_indicator_on_every_page(server, browser) -> None:
    """Issue 32, point 4: the list page's indicator follows its jobs stream (it said
    "offline" forever), and a skill page, which streams nothing, shows none."""
    page = browser.new_page(viewport={"width": 1024, "height": 768})
    page.goto(f"{server.base_url}/")
    page.wait_for_selector("#live.on", timeout=15000)
    assert page.locator("#live-text").inner_text() == "live"
    skill = server.client().get("/api/skills").json()[0]["id"]
    page.goto(f"{server.base_url}/?skill={skill}")
    wait_js(page, "document.querySelector('#k-current').textContent.startsWith('version')")
    assert page.locator("#live").is_hidden()
    assert "offline" not in page.locator("header").inner_text()
    page.close()


def test_plain_words_for_the_search(server, browser) -> None:
    """Issue 32, point 6: the facts a caretaker reads are plain words; δ, its bounds and
    "Algorithm 1" stay in one details line."""
    sid = min(s["id"] for s in server.client().get("/api/sessions").json())
    page = browser.new_page(viewport={"width": 1024, "height": 768})
    page.goto(f"{server.base_url}/?session={sid}")
    wait_js(page, "document.querySelector('#s-known').textContent !== '–'")
    facts = page.locator(".status .facts").first.inner_text()
    assert "δ" not in facts and "Algorithm" not in facts and "?" not in facts, facts
    assert page.locator("#s-known").inner_text() in ("nothing answered yet",) or \
        page.locator("#s-known").inner_text().startswith(("works up to", "fails from"))
    details = page.locator(".status .details").first.inner_text()
    assert "δ [" in details and ("Algorithm 1" in details or "noise-tolerant" in details)
    page.goto(f"{server.base_url}/")
    page.locator("#sessions .card").first.wait_for()
    cards = page.locator("#sessions").inner_text()
    assert "δ" not in cards and "answered" in cards, cards
    page.close()


def _upload_form(server, browser, file: Path, width: int = 390, height: int = 844) -> Any:
    """The list page, as an admin, with ``file`` chosen in the upload form."""
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(f"{server.base_url}/#token={server.admin_token}")
    page.wait_for_selector("#upload:not([hidden])", timeout=30000)
    page.set_input_files("#up-file", str(file))
    return page


def test_an_upload_whose_demonstration_fails_its_own_check_says_so(server, browser,
                                                                   shared_data: Path) -> None:
    """Issue 30, finding 4: a real recording sent without "the arm itself made it" fails
    the check itself; the tablet says why before it starts a session of failures."""
    page = _upload_form(server, browser, shared_data / "demonstrations/niryo_one/scoop_yogurt.txt")
    page.select_option("#up-robot", "niryo_one")
    page.locator("#up-kinesthetic").uncheck()
    page.get_by_role("button", name="Upload and start a session").click()
    wait_js(page, "document.querySelector('#up-message').textContent.includes("
                  "'the demonstration itself fails the simulation check')", 60000)
    assert "source=kinesthetic" in page.locator("#up-message").inner_text()
    page.get_by_role("button", name="Start the session anyway").click()
    page.wait_for_url("**/?session=*", timeout=30000)


def test_a_persons_fork_csv_is_uploaded_from_the_tablet(server, browser,
                                                        shared_data: Path) -> None:
    """Issue 30, finding 5: the form takes a person's fork recording, shows only the
    fields that apply to it (no joint/pose choice, no arm, no "the arm made it", a part to
    keep), and a session on the UR5 starts from it."""
    page = _upload_form(server, browser, shared_data / "demonstrations/human_fork/"
                        "subject11_potato_salad_1.csv", 820, 1180)
    page.select_option("#up-format", "human_fork")
    for hidden in ("#up-kind-label", "#up-arm-label", "#up-kinesthetic-label"):
        assert not page.locator(hidden).is_visible(), hidden
    assert page.locator("#up-cut-label").is_visible()
    page.select_option("#up-robot", "ur5")
    page.fill("#up-start", "1.0")
    page.fill("#up-end", "3.2")
    page.get_by_role("button", name="Upload and start a session").click()
    page.wait_for_url("**/?session=*", timeout=60000)
    sid = int(page.url.rsplit("=", 1)[1])
    session = server.admin().get(f"/api/sessions/{sid}").json()
    demo = server.admin().get(f"/api/demonstrations/{session['demonstration_id']}").json()
    assert demo["robot"] == "ur5" and 2.2 < demo["duration"] < 2.2 * 20
    page.close()
