"""The studio's viser port answers WebSockets only: it serves no page.

Browsers open the studio through the API's ``/studio/``, which serves viser's client with
Forkful's Content-Security-Policy and relays the WebSocket to this port with a one-time
ticket (:mod:`forkful.web.studio.access`). viser itself would also serve its page here,
without any CSP, to whoever reaches the port (loopback for ``forkful serve``,
``--viser-host`` for ``forkful studio``), and that page leads to an empty panel, since a
connection without a ticket is closed. So every plain HTTP request to the port is
answered 404 with ``default-src 'none'``, and the WebSocket upgrade goes on as before.

viser 1.x builds its websockets server inside its background thread and keeps no handle on
it; the running ``start_server`` coroutine holds it as a local (``serve_future``, what
``async with websockets.serve(...)`` gives), and
websockets reads ``Server.process_request`` afresh for each connection. If a later viser
moves that, :func:`serve_no_pages` raises rather than leave the page served.
"""

from __future__ import annotations

import asyncio
import contextlib
import http
import io
from typing import Any

import viser

from forkful.errors import ForkfulError

REFUSAL = "Open the 3D studio from Forkful's tablet page (/studio/), not this port.\n"

#: The headers of the refusal: nothing may load, frame or sniff it.
HEADERS = {
    "Content-Security-Policy": "default-src 'none'; frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "Cache-Control": "no-store",
}


def start_viser(host: str, port: int) -> viser.ViserServer:
    """viser's server on ``host:port``, without the banner it prints whatever ``verbose``
    says: it advertises an HTTP page this port does not serve (the studio's address is
    the API's ``/studio/``, which ``forkful serve`` prints)."""
    with contextlib.redirect_stdout(io.StringIO()):  # at start-up, before any thread
        return viser.ViserServer(host=host, port=port, verbose=False)


def refuse_pages(connection: Any, request: Any) -> Any:
    """websockets' ``process_request``: None (go on) for an upgrade, else a 404."""
    if "websocket" in request.headers.get("Upgrade", "").lower():
        return None
    response = connection.respond(http.HTTPStatus.NOT_FOUND, REFUSAL)
    for name, value in HEADERS.items():
        response.headers[name] = value
    return response


async def _websockets_server() -> Any:
    """The websockets ``Server`` that viser's ``start_server`` coroutine is serving."""
    for task in asyncio.all_tasks():
        coro: Any = task.get_coro()
        frame = getattr(coro, "cr_frame", None)
        if getattr(coro, "__name__", "") != "start_server" or frame is None:
            continue
        serving = frame.f_locals.get("serve_future")  # ``async with serve(...)`` gives the Server
        if hasattr(serving, "process_request") and hasattr(serving, "handler"):
            return serving
    return None


def serve_no_pages(server: viser.ViserServer) -> None:
    """Make ``server``'s port answer WebSockets only (see the module's docstring)."""
    infra: Any = server._websock_server
    loop = getattr(infra, "_background_event_loop", None)
    found = None
    if loop is not None:
        found = asyncio.run_coroutine_threadsafe(_websockets_server(), loop).result()
    if found is None:
        raise ForkfulError(f"viser {viser.__version__}: its websockets server was not found, "
                           "so its port would serve viser's page without Forkful's CSP; "
                           "forkful.web.studio.viser_port needs updating for this viser")
    found.process_request = refuse_pages
