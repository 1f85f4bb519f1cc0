"""Where the proposals' hot routes sit (forkful/server/api/routes/proposals.py): on the app
itself, found before FastAPI walks any included router, and alone in matching their
paths (but for the tablet's pages, mounted last at ``/``), so their place changes no
answer."""

from __future__ import annotations

from pathlib import Path

from fastapi.routing import APIRoute
from starlette.routing import Match, Mount

from forkful.server.api.routes.proposals import get_samples, label_proposal
from forkful.server.app import create_app
from forkful.server.config import Settings

HOT = [("POST", "/api/sessions/12/proposals/3/label", label_proposal),
       ("GET", "/api/sessions/12/proposals/3/samples", get_samples)]


def _scope(method: str, path: str) -> dict:
    return {"type": "http", "method": method, "path": path, "root_path": "",
            "headers": [], "query_string": b""}


def test_the_hot_routes_are_the_apps_own_and_the_only_ones_for_their_paths(
        tmp_path: Path) -> None:
    app = create_app(Settings(data_dir=tmp_path, seed=False))
    routes = app.router.routes
    for method, path, endpoint in HOT:
        matches = [k for k, route in enumerate(routes)
                   if route.matches(_scope(method, path))[0] == Match.FULL
                   and not (isinstance(route, Mount) and route.path == "")]  # the tablet's
        assert len(matches) == 1, (path, matches)  # no included router answers it too
        found = routes[matches[0]]
        assert isinstance(found, APIRoute) and found.endpoint is endpoint
        # Ahead of every included router: reached by one pattern match, no tree walk.
        assert all(isinstance(route, APIRoute) or getattr(route, "path", "") == "/openapi.json"
                   for route in routes[:matches[0]]), routes[:matches[0]]
    assert isinstance(routes[-1], Mount) and routes[-1].path == ""  # the catch-all comes last
    spec = app.openapi()["paths"]
    for method, path, _ in HOT:
        operation = spec[path.replace("12", "{session_id}").replace("/3/", "/{n}/")]
        assert operation[method.lower()]["tags"] == ["proposals"]
