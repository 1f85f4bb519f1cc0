"""Shared fixtures. Tests that read ``../shared/data`` skip cleanly when it is absent."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

# Imported before tests/ joins sys.path: its forkful/ folder (the tests of the package as a
# whole) would otherwise be imported as a namespace package of that name.
import forkful  # noqa: F401

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture
def shared_data() -> Path:
    """The thesis recordings beside the checkout; skips the test when they are not there."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data not present at {SHARED_DATA} (a fresh clone has none)")
    return SHARED_DATA


# -- a real server for API, reliability and browser tests ----------------------------------
import sys  # noqa: E402
from collections.abc import Iterator  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from server_process import LiveServer  # noqa: E402

ARTIFACTS = REPO / "artifacts"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """A real ``forkful serve`` on loopback over a fresh SQLite data dir (one per module)."""
    live = LiveServer(tmp_path_factory.mktemp("forkful-data")).start()
    yield live
    live.stop()


@pytest.fixture(scope="module")
def studio_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """A real ``forkful serve`` with its 3D studio on (one per module)."""
    live = LiveServer(tmp_path_factory.mktemp("studio-data"), studio=True).start()
    yield live
    live.stop()


@pytest.fixture
def fresh_server(tmp_path: Path) -> Iterator[LiveServer]:
    """A server of the test's own (not started), for tests that restart or kill it."""
    live = LiveServer(tmp_path / "data")
    yield live
    live.stop()


@pytest.fixture
def artifacts() -> Path:
    """Where tests save screenshots for people to look at (``artifacts/``, git-ignored)."""
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS


@pytest.fixture
def studio_pages(browser) -> Iterator[object]:
    """``open(server, token[, shown])``: a studio page signed in with ``token``, as
    ``studio_probe.studio_page`` opens it; each is closed after the test, passed or not:
    an open page keeps drawing in software WebGL and its view keeps stepping, which
    slowed the next tests' pages."""
    from studio_probe import PROPOSAL, studio_page

    pages: list = []

    def open_(server: LiveServer, token: str | None, shown: str | re.Pattern = PROPOSAL):
        pages.append(studio_page(browser, server, token, shown))
        return pages[-1]

    yield open_
    for page in pages:
        page.context.close()


CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--headless", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    """Debian's headless Chromium driven by Playwright (never ``playwright install``)."""
    if not CHROMIUM.exists():
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()
