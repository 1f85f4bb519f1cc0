"""Who is on the other end: the client's address and the page's origin.

- The address is the socket's peer. ``X-Forwarded-For`` is believed only when the
  peer is one of ``settings.trusted_proxies`` (the reverse proxies in front of this
  server); then the right-most address that is not itself a trusted proxy is the
  client. From anywhere else the header is ignored, so nobody can pick the address the
  rate limiter counts against.
- An ``Origin`` is allowed when it is this server's own (the ``Host`` the browser
  asked for, or ``settings.base_url()``) or listed in ``settings.allowed_origins``.
  A request without one is not from a web page (browsers always send it on a
  WebSocket upgrade), so it is allowed.
"""

from __future__ import annotations

from starlette.requests import HTTPConnection

from forkful.server.config import Settings


def client_address(conn: HTTPConnection, settings: Settings) -> str:
    """The client's IP address (see the module docstring for proxies)."""
    peer = conn.client.host if conn.client else "unknown"
    trusted = set(settings.trusted_proxies)
    if peer not in trusted:
        return peer
    forwarded = [a.strip() for a in conn.headers.get("x-forwarded-for", "").split(",")
                 if a.strip()]
    for address in reversed(forwarded):
        if address not in trusted:
            return address
    return peer


def origin_allowed(conn: HTTPConnection, settings: Settings) -> bool:
    """Whether the page that opened this connection may use this server."""
    origin = conn.headers.get("origin")
    if origin is None:
        return True
    origin = origin.rstrip("/").lower()
    host = conn.headers.get("host", "").lower()
    own = {f"http://{host}", f"https://{host}", settings.base_url().lower()}
    return origin in own or origin in {o.rstrip("/").lower() for o in settings.allowed_origins}
