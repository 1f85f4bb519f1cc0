"""The tablet's skills in headless Chromium: "Use this motion", a skill's versions, and
choosing an earlier version again."""

from __future__ import annotations

from pathlib import Path

from page_helpers import wait_js
from server_process import label, ur5_wave_session


def test_use_this_motion_then_pick_a_version_on_the_skill_page(server, browser,
                                                               artifacts: Path) -> None:
    admin = server.admin()
    sid = ur5_wave_session(admin, 4.0, wait_for_check=True)
    page = browser.new_page(viewport={"width": 820, "height": 1180}, has_touch=True)
    page.goto(f"{server.base_url}/?session={sid}#token={server.admin_token}")
    wait_js(page, "document.querySelector('#s-delta').textContent !== '–'")
    assert page.locator("#use-box").is_hidden()  # nothing has worked yet
    assert label(admin, sid, 0, {"success": True}).status_code == 200
    wait_js(page, "!document.querySelector('#use-box').hidden")  # live, over SSE
    session = admin.get(f"/api/sessions/{sid}").json()
    text = page.locator("#use-text").inner_text()
    assert "Best success: proposal 1" in text and "smoother" in text
    page.locator("#use-name").fill("wave for the tablet")
    page.get_by_role("button", name="Use this motion").click()
    wait_js(page, "document.querySelector('#use-message').textContent.includes('version 2')")
    skill = next(s for s in admin.get("/api/skills", params={"robot": "ur5"}).json()
                 if s["name"] == "wave for the tablet")
    assert skill["current"]["session_id"] == sid
    assert skill["current"]["roughness"] == session["best_roughness"]
    wait_js(page, "document.querySelector('#btn-use').textContent === 'In use'")

    page.get_by_role("link", name="See its versions").click()
    wait_js(page, "document.querySelectorAll('#k-versions tbody tr').length === 2")
    assert page.locator("#k-current").inner_text() == "version 2 of 2"
    rows = page.locator("#k-versions tbody tr")
    assert "in use" in rows.nth(0).inner_text() and "passed" in rows.nth(0).inner_text()
    saved = round(100 * skill["current"]["saved"])
    assert f"{saved} %" in rows.nth(0).inner_text()  # 100 reads 100, not 1
    assert "passed" in rows.nth(1).inner_text()  # version 1, the demonstration, was checked
    page.on("dialog", lambda dialog: dialog.accept())
    page.get_by_role("button", name="Use version 1 again").click()
    wait_js(page, "document.querySelector('#k-current').textContent === 'version 1 of 2'")
    assert admin.get(f"/api/skills/{skill['id']}").json()["current_version"] == 1
    assert "back from version 2 to 1" in page.locator("#k-log").inner_text()
    page.screenshot(path=str(artifacts / "tablet-skill.png"), full_page=True)

    home = browser.new_page(viewport={"width": 390, "height": 844})
    home.goto(server.base_url + "/")
    wait_js(home, "[...document.querySelectorAll('#skills .card')].some("
                  "c => c.textContent.includes('wave for the tablet'))")
    width = home.evaluate("document.documentElement.scrollWidth")
    assert width <= 390  # no sideways scrolling on a phone
