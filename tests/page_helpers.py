"""Helpers for Playwright pages that send a Content-Security-Policy.

Playwright's ``wait_for_function`` polls with ``new Function`` inside the page, which a
CSP without ``'unsafe-eval'`` refuses (as it should). :func:`wait_js` polls the same
expression through ``page.evaluate`` instead, which the browser runs for the driver.
"""

from __future__ import annotations

import time
from typing import Any


def wait_js(page: Any, expression: str, timeout: float = 30000) -> Any:
    """Poll ``expression`` until it is truthy, at most ``timeout`` [ms]; its value."""
    deadline = time.monotonic() + timeout / 1000
    while True:
        value = page.evaluate(expression)
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"still false after {timeout / 1000:g} s: {expression}")
        page.wait_for_timeout(50)


def frames_drawn(page, frames: int = 10) -> None:
    """Return once the page has drawn ``frames`` more animation frames: what it was last
    sent is then on screen (a screenshot has it, a scroll has moved it). A count of
    frames, not a time."""
    page.evaluate("""n => new Promise(done => {
        const step = () => (--n <= 0 ? done(true) : requestAnimationFrame(step));
        requestAnimationFrame(step);
    })""", frames)
