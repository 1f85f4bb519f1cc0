"""Probing the studio's WebSocket the way an attacker or a browser would."""

from __future__ import annotations

import asyncio
import re
from concurrent.futures import ThreadPoolExecutor

import viser
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

PROTOCOL = f"viser-v{viser.__version__}"
#: A studio page's browser context in tests, a 1200 x 900 screen's layout in CSS pixels.
#: Half the device pixels make the page's own drawing cheaper; the 3D view's canvas is
#: not among them (react-three-fiber draws it at one pixel per CSS pixel at least): that
#: is what :func:`studio_address` is for.
STUDIO_CONTEXT = {"viewport": {"width": 1200, "height": 900}, "device_scale_factor": 0.5}


def studio_address(server) -> str:
    """``server``'s studio page with its 3D view drawn at a quarter of a pixel per CSS
    pixel (viser's own ``fixedDpr`` parameter), for pages a test presses and reads but
    does not look at. In the tests' software WebGL each frame of the replay holds up the
    page's main thread: at one pixel per CSS pixel a round trip to the page took 0.8-1.5 s
    on an idle machine with a feeding run going, and a click 6-8 s; at a quarter, about
    half of that."""
    return f"{server.studio_url}?fixedDpr=0.25"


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


#: What a studio view draws last (see :func:`studio_page`).
PROPOSAL = re.compile(r"proposal \d+ of")


def studio_page(browser, server, token: str | None, shown: str | re.Pattern = PROPOSAL):
    """A new browser signed in with ``token`` (None: none) on ``server``'s studio, once the
    studio shows who it is and then ``shown``: by default the first proposal (a view with
    a feeding run going shows the run instead: "signed in as admin", say). Its controls
    may be pressed at once: a view draws its proposal last, once every control of it and
    its callback are made, and viser sends a browser what a view makes in order. A page
    that does not get there is closed (an open one keeps drawing). The ``studio_pages``
    fixture (tests/conftest.py) closes the pages it opens after the test."""
    context = browser.new_context(**STUDIO_CONTEXT)
    try:
        if token is not None:
            r = context.request.post(f"{server.base_url}/api/studio/login",
                                     headers={"Authorization": f"Bearer {token}"})
            assert r.status == 204, r.text()
        page = context.new_page()
        page.goto(studio_address(server))
        page.get_by_text("Studio access:").wait_for(timeout=60000)
        page.get_by_text(shown).wait_for(timeout=60000)
    except BaseException:
        context.close()
        raise
    return page


def press(page, name: str, timeout: float = 60000) -> None:
    """Press the studio button labelled ``name`` as a person would, in one call into the
    page: the button must be enabled and be what a finger at its centre touches (nothing
    covers it), and then it is clicked. Playwright's own click waits for animation frames
    several times over (the button steady, the input delivered), and software WebGL
    drawing the replay gives few: a click took 6-8 s on an idle machine with a feeding run
    going, and over 30 s on a loaded CI machine (twice: once its wait after the click,
    once the click itself). What the press did is asserted after it, on the page or
    through the API."""
    button = page.get_by_role("button", name=name)
    said = button.evaluate("""b => {
        b.scrollIntoView({block: "center"});
        const r = b.getBoundingClientRect();
        const top = document.elementFromPoint(r.x + r.width / 2, r.y + r.height / 2);
        if (b.disabled) return "it is disabled";
        const what = top ? top.outerHTML.slice(0, 120) : "nothing";
        if (!b.contains(top)) return "it is covered by " + what;
        b.click();
        return "pressed";
    }""", timeout=timeout)
    assert said == "pressed", f"could not press {name}: {said}"


def pick_session(page, session_id: int) -> None:
    """Choose session ``session_id`` in a studio page's own session picker, and wait until
    the page shows it."""
    picker = page.get_by_label("Session", exact=True)
    picker.click(no_wait_after=True)  # a studio control navigates nowhere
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
