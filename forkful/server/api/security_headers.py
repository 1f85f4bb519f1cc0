"""Security headers on every response: the pages, the studio and the API.

- ``Content-Security-Policy``: scripts and styles from this server only, no inline
  script, nothing may frame a page (``frame-ancestors 'none'``: STOP and Success must
  not be clickjacked). The studio's page is viser's single-file build, which unpacks
  its code with WebAssembly and inserts it as a script: it gets a per-response nonce
  that its loader hands on, and inline styles. ``/docs`` (Swagger UI) keeps its
  inline start-up script; its files come from this server, no CDN.
- ``X-Frame-Options: DENY`` for older browsers, ``X-Content-Type-Options: nosniff``
  and ``Referrer-Policy: no-referrer`` (a share link's token never leaves in a Referer).
"""

from __future__ import annotations

import secrets
from collections.abc import Callable

from starlette.types import Scope

from forkful.server.api.response_headers import Headers, ResponseHeaders

_COMMON = "base-uri 'none'; object-src 'none'; frame-ancestors 'none'; form-action 'self'"
PAGE_CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
            f"connect-src 'self'; {_COMMON}")
# Everything from this server (routes/docs.py serves Swagger UI's and ReDoc's files).
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline'; "
            "style-src 'self' 'unsafe-inline'; img-src 'self' data:; worker-src 'self' blob:; "
            f"{_COMMON}")


def studio_csp(nonce: str) -> str:
    return (f"default-src 'self'; script-src 'self' 'nonce-{nonce}' 'wasm-unsafe-eval'; "
            "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
            "font-src 'self' data:; worker-src 'self' blob:; connect-src 'self' data: blob:; "
            f"{_COMMON}")


def new_nonce() -> str:
    return secrets.token_urlsafe(18)


class SecurityHeaders(ResponseHeaders):
    """Adds the headers above to every HTTP response (a route may set its own CSP)."""

    def headers_for(self, scope: Scope) -> Callable[[], Headers]:
        path = scope.get("path", "")
        csp = DOCS_CSP if path in ("/docs", "/redoc", "/docs/oauth2-redirect") else PAGE_CSP
        headers = [(b"content-security-policy", csp.encode()), (b"x-frame-options", b"DENY"),
                   (b"x-content-type-options", b"nosniff"),
                   (b"referrer-policy", b"no-referrer")]
        return lambda: headers
