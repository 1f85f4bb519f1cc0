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


def test_the_skill_page_puts_a_skill_in_a_role_renames_and_deletes_it(server, browser,
                                                                      artifacts: Path) -> None:
    """Issue 30, finding 2: roles, rename and delete on the tablet."""
    admin = server.admin()
    sid = ur5_wave_session(admin, 4.0, wait_for_check=True)
    demo = admin.get(f"/api/sessions/{sid}").json()["demonstration_id"]
    skill = admin.post("/api/skills", json={"name": "tablet sweep",
                                            "demonstration_id": demo}).json()
    sample = next(r for r in admin.get("/api/robots/ur5/roles").json()
                  if r["role"] == "scoop")["skill_id"]
    page = browser.new_page(viewport={"width": 390, "height": 844}, has_touch=True)
    page.on("dialog", lambda dialog: dialog.accept())
    page.goto(f"{server.base_url}/?skill={skill['id']}#token={server.admin_token}")
    wait_js(page, "document.querySelector('#k-roles').textContent === 'no task'")
    assert page.get_by_role("button", name="Use for plating (pickup)").count() == 0  # not ur5's
    page.get_by_role("button", name="Use for feeding (scoop)").click()
    wait_js(page, "document.querySelector('#k-roles').textContent === 'feeding (scoop)'")
    scoop = next(r for r in admin.get("/api/robots/ur5/roles").json() if r["role"] == "scoop")
    assert scoop["skill_id"] == skill["id"] and scoop["history"][1]["skill_id"] == sample
    assert page.locator("#k-delete").is_disabled()  # a task uses it
    page.locator("#k-new-name").fill("gentle sweep")
    page.get_by_role("button", name="Rename").click()
    wait_js(page, "document.querySelector('#k-name').textContent === 'gentle sweep'")
    assert "renamed from “tablet sweep” to “gentle sweep”" in page.locator("#k-log").inner_text()
    width = page.evaluate("document.documentElement.scrollWidth")
    assert width <= 390
    page.screenshot(path=str(artifacts / "tablet-skill-roles.png"), full_page=True)
    admin.put("/api/robots/ur5/roles/scoop", json={"skill_id": sample})  # put the sample back
    page.reload()
    wait_js(page, "document.querySelector('#k-roles').textContent === 'no task'")
    page.get_by_role("button", name="Delete skill").click()
    wait_js(page, "document.body.textContent.includes('Skill deleted.')")
    assert admin.get(f"/api/skills/{skill['id']}").status_code == 404


def test_use_this_motion_lists_every_success_with_the_grams_it_kept(server, browser) -> None:
    """Issue 30, finding 8: the smoothest success may keep just enough food; the tablet
    lists every success with its roughness and the grams the teacher saw it keep, and
    uses the one chosen."""
    from server_process import poll_json

    admin = server.admin()
    demo = next(d for d in admin.get("/api/demonstrations").json()
                if d["robot"] == "pepper_left_arm")
    created = admin.post("/api/sessions", json={"demonstration_id": demo["id"], "delta0": 0.05,
                                                "max_iterations": 5,
                                                "teacher": {"food": "rice"}})
    assert created.status_code == 201, created.text
    sid = created.json()["id"]
    done = poll_json(admin, f"/api/sessions/{sid}", lambda s: s["state"] == "done",
                     limit_s=600)
    successes = [p for p in done["history"] if p["label"]]
    assert len(successes) >= 2, done["history"]
    page = browser.new_page(viewport={"width": 820, "height": 1180})
    page.goto(f"{server.base_url}/?session={sid}#token={server.admin_token}")
    wait_js(page, "!document.querySelector('#use-box').hidden")
    options = page.locator("#use-pick option")
    assert options.count() == len(successes)
    needs = done["teacher"]["required_grams"]
    texts = [options.nth(k).inner_text() for k in range(options.count())]
    for p in successes:
        assert any(t.startswith(f"proposal {p['n'] + 1}: roughness") and
                   "g of" in t and "needed" in t for t in texts), (p, texts)
    assert texts[0].endswith("(smoothest)") and f"{needs:.3g}" in texts[0]
    other = max(successes, key=lambda p: p["roughness"])
    page.select_option("#use-pick", str(other["n"]))
    page.locator("#use-name").fill("serving, chosen")
    page.get_by_role("button", name="Use this motion").click()
    wait_js(page, "/now uses|Not/.test(document.querySelector('#use-message').textContent)")
    assert "now uses" in page.locator("#use-message").inner_text(), \
        page.locator("#use-message").inner_text()
    skill = next(s for s in admin.get("/api/skills", params={"robot": "pepper_left_arm"}
                                      ).json() if s["name"] == "serving, chosen")
    assert skill["current"]["proposal"] == other["n"]
    wait_js(page, "document.querySelector('#btn-use').textContent === 'In use'")
    page.close()
