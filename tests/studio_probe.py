"""Probing the studio's WebSocket the way an attacker or a browser would."""

from __future__ import annotations

import asyncio
import re
from concurrent.futures import ThreadPoolExecutor

import viser
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

PROTOCOL = f"viser-v{viser.__version__}"
#: A studio page's browser context in tests. Software WebGL draws it: at half the device
#: pixels a frame costs a quarter, and Playwright's clicks, which wait for the page's
#: frames, come twice as soon. The layout, in CSS pixels, is a 1200 x 900 screen's.
STUDIO_CONTEXT = {"viewport": {"width": 1200, "height": 900}, "device_scale_factor": 0.5}


def run(coro) -> str:
    """``asyncio.run`` in a thread of its own (Playwright's loop owns this one)."""
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


async def open_socket(url: str, origin: str | None, hold_s: float = 5.0) -> str:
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
    studio shows who it is and the first proposal (``server.studio_url``). Its controls
    may be pressed at once: a view draws its proposal last, once every control of it and
    its callback are made, and viser sends a browser what a view makes in order."""
    context = browser.new_context(**STUDIO_CONTEXT)
    if token is not None:
        r = context.request.post(f"{server.base_url}/api/studio/login",
                                 headers={"Authorization": f"Bearer {token}"})
        assert r.status == 204, r.text()
    page = context.new_page()
    page.goto(server.studio_url)
    page.get_by_text("Studio access:").wait_for(timeout=60000)
    page.get_by_text(re.compile(r"proposal \d+ of")).wait_for(timeout=60000)
    return page


def press(page, name: str) -> None:
    """Click the studio button labelled ``name``, without Playwright's wait for navigations
    after it: a studio control navigates nowhere, and that wait is a round trip to a
    renderer that software WebGL drawing the replay at 40 Hz can hold up for over 30 s on
    a loaded 2-core machine (a CI run: the click done, its wait timed out). What the
    press did is asserted after it, on the page or through the API."""
    page.get_by_role("button", name=name).click(no_wait_after=True)


def pick_session(page, session_id: int) -> None:
    """Choose session ``session_id`` in a studio page's own session picker, and wait until
    the page shows it."""
    picker = page.get_by_label("Session", exact=True)
    picker.click(no_wait_after=True)  # (as press: a studio control navigates nowhere)
    page.get_by_role("option", name=f"{session_id}: ").first.click(no_wait_after=True)
    page.wait_for_function(
        "([el, id]) => el.value.startsWith(id + ': ')",
        arg=[picker.element_handle(), session_id], timeout=30000)


class RawStudio:
    """A studio WebSocket spoken to directly, as a script (not a browser) would: it reads
    viser's frames and sends any message it likes."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.seen: list[dict] = []

    @classmethod
    async def open(cls, server, cookie: str | None = None):
        import msgspec  # viser's own wire format: msgpack, zstd-compressed from the server

        url = server.base_url.replace("http://", "ws://") + "/studio"
        headers = {"Origin": server.base_url}
        if cookie:
            headers["Cookie"] = cookie
        ws = await connect(url, subprotocols=[PROTOCOL],  # type: ignore[list-item]
                           additional_headers=headers, open_timeout=10, max_size=None)
        raw = cls(ws)
        raw._encode = msgspec.msgpack.encode
        await raw.send({"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0),
                        "position": (1.0, 1.0, 1.0), "image_height": 600,
                        "image_width": 800, "fov": 1.0, "near": 0.01, "far": 100.0,
                        "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 0.0, 1.0)})
        return raw

    async def send(self, message: dict) -> None:
        await self.ws.send(self._encode(message))

    async def _read(self) -> list[dict]:
        import msgspec
        import zstandard

        frame = await self.ws.recv()
        size = int.from_bytes(frame[:8], "little")
        packed = int.from_bytes(frame[8:16], "little")
        inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + packed],
                                                        max_output_size=size)
        messages = msgspec.msgpack.decode(inner)["messages"]
        self.seen.extend(messages)
        return messages

    async def wait_for(self, test, timeout_s: float = 60.0) -> dict:
        """The first message (seen or still to come) that passes ``test``."""
        for m in self.seen:
            if test(m):
                return m
        async with asyncio.timeout(timeout_s):
            while True:
                for m in await self._read():
                    if test(m):
                        return m

    async def button(self, label: str) -> str:
        """The uuid of the button labelled ``label``."""
        m = await self.wait_for(lambda m: m.get("type") == "GuiButtonMessage"
                                and m.get("props", {}).get("label") == label)
        return m["uuid"]

    async def close(self) -> None:
        await self.ws.close()
