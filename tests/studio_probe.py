"""Probing the studio's WebSocket the way an attacker or a browser would."""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor

import viser
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

PROTOCOL = f"viser-v{viser.__version__}"


def run(coro) -> str:
    """``asyncio.run`` in a thread of its own (Playwright's loop owns this one)."""
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


async def open_socket(url: str, origin: str | None, hold_s: float = 15.0) -> str:
    """How a WebSocket to ``url`` fares: refused at the upgrade, open (it keeps sending),
    or closed by the server within ``hold_s``."""
    headers = {"Origin": origin} if origin else {}
    try:
        async with connect(url, subprotocols=[PROTOCOL],  # type: ignore[list-item]
                           additional_headers=headers, open_timeout=10) as ws:
            async with asyncio.timeout(hold_s):
                while True:
                    await ws.recv()
    except InvalidStatus as exc:
        return f"refused {exc.response.status_code}"
    except ConnectionClosed as exc:
        return f"closed {exc.rcvd.code if exc.rcvd else ''}"
    except TimeoutError:
        return "open"


def studio_page(browser, server, token: str | None):
    """A new browser signed in with ``token`` (None: none) on ``server``'s studio, once the
    studio shows who it is and the first proposal (``server.studio_url``)."""
    context = browser.new_context(viewport={"width": 1200, "height": 900})
    if token is not None:
        r = context.request.post(f"{server.base_url}/api/studio/login",
                                 headers={"Authorization": f"Bearer {token}"})
        assert r.status == 204, r.text()
    page = context.new_page()
    page.goto(server.studio_url)
    page.get_by_text("Studio access:").wait_for(timeout=60000)
    page.get_by_text("proposal 1 of").wait_for(timeout=60000)
    return page
