"""Where the proposals' hot routes sit (forkful/server/api/routes/proposals.py): on the app
itself, found before FastAPI walks any included router, and alone in matching their
paths (but for the tablet's pages, mounted last at ``/``), so their place changes no
answer; and a proposal rendered from its arrays, as pydantic renders it."""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import orjson
from fastapi.routing import APIRoute
from starlette.routing import Match, Mount

from forkful.server.api.routes.proposals import _proposal_json, get_samples, label_proposal
from forkful.server.app import create_app
from forkful.server.config import Settings
from forkful.server.schemas.core import ProposalPublic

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


def test_a_proposal_renders_from_its_arrays_as_pydantic_renders_its_lists() -> None:
    """Two paths to one reply: GET of a proposal and the tablet's inline label render a
    proposal's samples from their arrays with orjson (columns in any memory order); the
    JSON is the same as pydantic's from lists, and valid for the schema."""
    rng = np.random.default_rng(3)
    times = np.arange(60) * 0.01
    positions = np.asfortranarray(rng.normal(size=(60, 5)) * np.logspace(-300, 8, 5))
    fields = {"n": 3, "delta": 0.0125, "roughness": 1.5e-7, "distance": 0.01,
              "label": False, "failure_intervals": [[0.1, 0.25]], "note": "spilled",
              "reason": "teacher", "labelled_at": datetime(2026, 12, 24, 9, 30, tzinfo=UTC),
              "safety": "safe", "safety_reason": "", "grams": None,
              "joint_names": [f"j{k}" for k in range(5)]}
    arrays = ProposalPublic.model_construct(**fields, times=times, positions=positions)
    lists = ProposalPublic(**fields, times=times.tolist(), positions=positions.tolist())
    ours = orjson.loads(bytes(_proposal_json(arrays).body))
    assert ours == json.loads(lists.model_dump_json())
    assert ProposalPublic.model_validate(ours) == lists
