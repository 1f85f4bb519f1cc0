"""The 3D studio through the API: its page, its WebSocket, and signing a browser in.

The studio's viser server listens on loopback only (inside ``forkful serve``), or on
an internal address as its own process (``forkful studio``, ``FORKFUL_STUDIO_UPSTREAM``
here). Browsers reach it here, on the API's own port and origin, so one set of rules
covers both:

- ``GET /studio/`` serves viser's page with the API's security headers (no framing).
- ``WS /studio`` checks the ``Origin`` (this server's own, or a configured one) and
  the token in the ``forkful_studio`` cookie at the upgrade, then relays the
  connection to viser with a one-time ticket. The studio looks the ticket up and
  enforces the token's role on every control (:mod:`forkful.web.studio.access`).
  Without a cookie the studio is view-only.
- ``POST /api/studio/login`` (any token, as a Bearer header) sets that cookie:
  HttpOnly, SameSite=Strict, path ``/studio``. ``POST /api/studio/logout`` clears it.
"""

from __future__ import annotations

import asyncio
import contextlib
from functools import cache
from pathlib import Path
from typing import Protocol

import viser
import websockets
from fastapi import APIRouter, Request, Response, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse
from websockets.asyncio.client import connect

from forkful.errors import AuthenticationError, NotFoundError, RateLimitedError
from forkful.server.api.client_address import client_address, origin_allowed
from forkful.server.api.deps import SettingsDep, TokenDep
from forkful.server.api.security_headers import new_nonce, studio_csp
from forkful.server.auth.tokens import TokenInfo
from forkful.server.storage.models import utcnow
from forkful.server.web_files import STUDIO_ASSETS_DIR

COOKIE = "forkful_studio"
MAX_MESSAGE = 50 * 1024 * 1024  # [bytes] as viser's own server allows

api_router = APIRouter(prefix="/studio", tags=["studio"])  # under /api
page_router = APIRouter(tags=["studio"])  # at the top level, beside the tablet page


class StudioGate(Protocol):
    """What the studio offers the route (:class:`forkful.web.studio.access.StudioAccess`)."""

    def issue_ticket(self, token: TokenInfo | None) -> str: ...

    def upstream(self, ticket: str) -> str:
        """The studio's WebSocket URL for a connection holding ``ticket``."""


@cache
def _page() -> bytes:
    return (Path(viser.__file__).parent / "client" / "build" / "index.html").read_bytes()


def _gate(app: object) -> StudioGate | None:
    return getattr(getattr(app, "state", None), "studio_gate", None)


@api_router.get("")
def studio(request: Request) -> dict[str, str | None]:
    """The 3D studio's address (``url`` is null when it is not running)."""
    return {"url": request.app.state.settings.studio_url() if _gate(request.app) else None}


@api_router.post("/login")
def login(request: Request, token: TokenDep, settings: SettingsDep) -> Response:
    """Sign this browser into the studio with the token of the request (any role)."""
    header = request.headers.get("authorization", "")
    response = Response(status_code=204)
    lifetime = (None if token.expires_at is None  # the cookie lives no longer than the token
                else max(0, int((token.expires_at - utcnow()).total_seconds())))
    response.set_cookie(COOKIE, header.partition(" ")[2].strip(), httponly=True,
                        samesite="strict", path="/studio",
                        secure=settings.base_url().startswith("https://"), max_age=lifetime)
    return response


@api_router.post("/logout", status_code=204)
def logout(_token: TokenDep) -> Response:
    """Sign this browser out of the studio (with any valid token, as every change)."""
    response = Response(status_code=204)
    response.delete_cookie(COOKIE, path="/studio")
    return response


@page_router.get("/studio", include_in_schema=False)
def studio_redirect() -> RedirectResponse:
    return RedirectResponse("/studio/")


#: Forkful's accessibility additions to viser's page (names, 44 px targets, contrast).
#: ``known-refusals.js``: the refusals its CSP makes on purpose, said as information.
ADDITIONS = {"a11y.js": "text/javascript", "a11y.css": "text/css",
             "known-refusals.js": "text/javascript"}
_ADDITIONS_DIR = STUDIO_ASSETS_DIR


def _with_nonce(page: bytes, nonce: str) -> bytes:
    """viser's page with ``nonce`` on its loader script and on the script it inserts, and
    Forkful's additions linked in its head."""
    page = page.replace(b"<script data-p=", f'<script nonce="{nonce}" data-p='.encode(), 1)
    page = page.replace(b'e.type="module";', f'e.type="module";e.nonce="{nonce}";'.encode(), 1)
    head = (b'<link rel="stylesheet" href="/studio/a11y.css">'
            b'<script src="/studio/a11y.js" defer></script></head>')
    first = b'<head><script src="/studio/known-refusals.js"></script>'  # before viser's
    return page.replace(b"</head>", head, 1).replace(b"<head>", first, 1)


@page_router.get("/studio/{name}", include_in_schema=False)
def studio_addition(name: str) -> Response:
    if name not in ADDITIONS:
        raise NotFoundError(f"no studio file {name!r}; there are {', '.join(ADDITIONS)}")
    return Response((_ADDITIONS_DIR / name).read_bytes(), media_type=ADDITIONS[name],
                    headers={"Cache-Control": "no-cache"})


@page_router.get("/studio/", include_in_schema=False)
def studio_page(request: Request) -> HTMLResponse:
    if _gate(request.app) is None:
        raise NotFoundError("the 3D studio is not running (forkful serve --viser-port 0)")
    nonce = new_nonce()
    return HTMLResponse(_with_nonce(_page(), nonce), headers={
        "Cache-Control": "no-store", "Content-Security-Policy": studio_csp(nonce)})


def _token(websocket: WebSocket) -> TokenInfo | None:
    """The cookie's token, or None (view only) when there is none or it is not valid."""
    cookie = websocket.cookies.get(COOKIE)
    if not cookie:
        return None
    app = websocket.app
    try:
        return app.state.auth.authenticate(
            f"Bearer {cookie}", client_address(websocket, app.state.settings))
    except (AuthenticationError, RateLimitedError):
        return None


@page_router.websocket("/studio")
async def studio_socket(websocket: WebSocket) -> None:
    gate = _gate(websocket.app)
    settings = websocket.app.state.settings
    if gate is None or not origin_allowed(websocket, settings):
        await websocket.close(code=1008)  # before accept: the upgrade gets HTTP 403
        return
    token = await asyncio.to_thread(_token, websocket)
    ticket = await asyncio.to_thread(gate.issue_ticket, token)  # may write to the store
    offered = [p.strip() for p in websocket.headers.get("sec-websocket-protocol", "").split(",")
               if p.strip()]
    try:
        upstream = await connect(gate.upstream(ticket),
                                 subprotocols=offered or None,  # type: ignore[arg-type]
                                 max_size=MAX_MESSAGE, compression=None, open_timeout=10)
    except (OSError, websockets.WebSocketException, TimeoutError):
        await websocket.close(code=1011)
        return
    await websocket.accept(subprotocol=upstream.subprotocol)

    async def to_studio() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text") or "")

    async def to_browser() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await websocket.send_bytes(data)
            else:
                await websocket.send_text(data)

    tasks = [asyncio.create_task(to_studio()), asyncio.create_task(to_browser())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(BaseException):
                await task
        await upstream.close()
        with contextlib.suppress(Exception):
            await websocket.close()
