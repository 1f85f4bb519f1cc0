"""Routes that FastAPI declares, documents and validates as usual, with a lean way in for
plain requests: the label and its samples, the two hot routes (issue 33).

For each request FastAPI's handler solves the route's dependency tree, validates every
parameter and hops to a worker thread once for each blocking dependency and once more
for the endpoint. Measured in-process, that cost a label 0.3 ms of CPU beyond its
work, and a samples GET 0.25 ms. A route made by :func:`lean_route` keeps everything
FastAPI declares (its OpenAPI, its validation, its errors), and first gives the request
to a ``plain`` handler:

- ``plain`` answers only a request whose every part is plainly valid (path numbers in
  ASCII digits and in range, known query parameters with allowed values, a JSON body).
  It resolves the same arguments the dependencies would (with the same functions:
  the bearer scheme, the token's look-up) and calls the same endpoint, in one
  worker-thread hop (on PostgreSQL, the label and its samples first try the event loop
  itself, ``services/loop_teaching.py``);
- for anything else it returns None, before or after the token check, and FastAPI's
  own handler answers from the start.

So an odd request gets FastAPI's answer, and a plain one the endpoint's, with the token
checked first either way. ``Settings.lean_routes = False`` sends every request through
FastAPI's handler; the tests compare the two on the same requests.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Any

from fastapi.routing import APIRoute
from starlette.requests import Request
from starlette.responses import Response

#: A route's plain handler: its response, or None to leave the request to FastAPI.
PlainHandler = Callable[[Request], Awaitable[Response | None]]


def plain_int(text: str, low: int, high: int) -> int | None:
    """``text`` as an int when it is ASCII digits in ``[low, high]``, else None (FastAPI
    then answers, with its own message for whatever it is)."""
    if not (text.isascii() and text.isdigit()) or len(text) > 20:
        return None
    value = int(text)
    return value if low <= value <= high else None


def plain_query(request: Request, known: dict[str, Callable[[str], bool]]
                ) -> dict[str, str] | None:
    """The query parameters when each is ``known``, given once and allowed by its check;
    else None."""
    params = request.query_params
    found: dict[str, str] = {}
    for key in params:
        check = known.get(key)
        values = params.getlist(key)
        if check is None or len(values) != 1 or not check(values[0]):
            return None
        found[key] = values[0]
    return found


def lean_route(plain: PlainHandler) -> type[APIRoute]:
    """An :class:`APIRoute` class whose requests go to ``plain`` first (see the module's
    docstring); pass it as ``route_class_override`` to ``add_api_route``."""

    class LeanRoute(APIRoute):
        def get_route_handler(self) -> Callable[[Request], Any]:
            full = super().get_route_handler()

            async def handler(request: Request) -> Response:
                if request.app.state.settings.lean_routes:
                    response = await plain(request)
                    if response is not None:
                        return response
                return await full(request)

            return handler

    LeanRoute.__name__ = LeanRoute.__qualname__ = f"LeanRoute[{plain.__name__}]"
    return LeanRoute
