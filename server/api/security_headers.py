"""Security headers on every response: the pages, the studio and the API.

- ``Content-Security-Policy``: scripts and styles from this server only, no inline
  script, nothing may frame a page (``frame-ancestors 'none'``: STOP and Success must
  not be clickjacked). The studio's page is viser's single-file build, which unpacks
  its code with WebAssembly and inserts it as a script: it gets a per-response nonce
  that its loader hands on, and inline styles. ``/docs`` (Swagger UI) keeps its
  inline start-up script.
- ``X-Frame-Options: DENY`` for older browsers, ``X-Content-Type-Options: nosniff``
  and ``Referrer-Policy: no-referrer`` (a share link's token never leaves in a Referer).
"""

from __future__ import annotations

import secrets

from starlette.types import ASGIApp, Message, Receive, Scope, Send

_COMMON = "base-uri 'none'; object-src 'none'; frame-ancestors 'none'; form-action 'self'"
PAGE_CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
            f"connect-src 'self'; {_COMMON}")
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
            "style-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
            f"img-src 'self' data: https://fastapi.tiangolo.com; {_COMMON}")


def studio_csp(nonce: str) -> str:
    return (f"default-src 'self'; script-src 'self' 'nonce-{nonce}' 'wasm-unsafe-eval'; "
            "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
            "font-src 'self' data:; worker-src 'self' blob:; connect-src 'self' data: blob:; "
            f"{_COMMON}")


def new_nonce() -> str:
    return secrets.token_urlsafe(18)


class SecurityHeaders:
    """Adds the headers above to every HTTP response (a route may set its own CSP)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = scope.get("path", "")
        csp = DOCS_CSP if path in ("/docs", "/redoc", "/docs/oauth2-redirect") else PAGE_CSP

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                names = {k.lower() for k, _ in headers}
                extra = [(b"content-security-policy", csp.encode()),
                         (b"x-frame-options", b"DENY"),
                         (b"x-content-type-options", b"nosniff"),
                         (b"referrer-policy", b"no-referrer")]
                headers += [(k, v) for k, v in extra if k not in names]
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, with_headers)
