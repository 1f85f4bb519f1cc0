"""The tablet's Jobs list in headless Chromium: a workspace map submitted over the API
appears, its progress bar fills live over SSE, and its figures show once done."""

from __future__ import annotations

from pathlib import Path

from page_helpers import wait_js


def test_a_job_shows_its_progress_and_result_on_the_list_page(server, browser,
                                                              artifacts: Path) -> None:
    page = browser.new_page(viewport={"width": 390, "height": 844})
    page.goto(server.base_url + "/")
    wait_js(page, "document.querySelector('#jobs').textContent.length > 0")
    made = server.admin().post("/api/jobs/workspace-maps", json={
        "robot": "ur5", "resolution": 0.1, "rotations": 4})
    assert made.status_code == 202, made.text
    job = made.json()["id"]
    wait_js(page, f"[...document.querySelectorAll('#jobs .card')].some(c => "
                  f"c.textContent.includes('job {job}'))")
    wait_js(page, "document.querySelector('#jobs-status').textContent.includes('done')",
            timeout=300_000)
    card = page.locator("#jobs .card", has_text=f"job {job}")
    text = card.inner_text()
    assert "Workspace map · ur5 · 10 cm cells" in text and "m² feasible" in text
    bar = card.locator("progress")
    assert bar.get_attribute("value") == "100"
    assert "100%" in bar.get_attribute("aria-label")
    assert page.evaluate("document.documentElement.scrollWidth") <= 390  # a phone
    page.screenshot(path=str(artifacts / "tablet-jobs.png"), full_page=True)
