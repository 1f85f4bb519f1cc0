"""The label and samples routes' lean way in (forkful/server/api/lean_route.py): a plain
request skips FastAPI's dependency solver, an odd one gets FastAPI's own answer, and
the two servers, lean and not, answer the same requests alike."""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from fastapi import routing
from fastapi.testclient import TestClient
from postgres_fixture import postgres_server
from server_process import LiveServer
from starlette.requests import Request

from forkful.server.api.lean_route import plain_int, plain_query
from forkful.server.api.routes import proposals
from forkful.server.app import create_app
from forkful.server.auth.tokens import create_token
from forkful.server.config import Settings


def _demo(n: int = 300) -> dict[str, Any]:
    t = np.arange(n) * 0.01
    q = np.column_stack([0.3 * np.sin(t), 0.2 + 0.05 * t, -1.0 + 0.1 * np.cos(t),
                         -0.5 + 0.0 * t, 0.1 * np.cos(2 * t)])
    q[::7, 0] += 0.01
    return {"robot": "pepper_left_arm", "times": t.tolist(), "positions": q.tolist(),
            "name": "lean"}


def _requests(sid: int, other: int) -> list[tuple[str, str, dict[str, Any]]]:
    """(who, method and path, httpx arguments): odd requests first, then plain labels,
    replays, refusals and samples. ``who``: admin, labeler (of ``other``), none, bad."""
    label = f"/api/sessions/{sid}/proposals"
    ok = {"json": {"success": True}}
    return [
        ("none", f"POST {label}/0/label", ok),  # no token
        ("bad", f"POST {label}/0/label", ok),  # an unknown token
        ("basic", f"POST {label}/0/label", ok),  # not a bearer token
        ("labeler", f"POST {label}/0/label", ok),  # another session's labeler
        ("none", "POST /api/sessions/0/proposals/0/label", ok),  # out of range, no token
        ("admin", "POST /api/sessions/0/proposals/0/label", ok),
        ("admin", f"POST {label}/10001/label", ok),
        ("admin", f"POST {label}/٣/label", ok),  # a digit, not an ASCII one
        ("admin", f"POST {label}/+0/label", ok),
        ("admin", f"POST {label}/0/label?samples=all", ok),
        ("admin", f"POST {label}/0/label?samples=url&samples=inline", ok),
        ("admin", f"POST {label}/0/label", {"content": b"{not json",
                                            "headers": {"content-type": "application/json"}}),
        ("admin", f"POST {label}/0/label", {"content": b'{"success": true}',
                                            "headers": {"content-type": "text/plain"}}),
        ("admin", f"POST {label}/0/label", {"content": b""}),
        ("admin", f"POST {label}/0/label", {"json": {"success": "yes"}}),  # strict
        ("admin", f"POST {label}/0/label", {"json": {"success": True, "extra": 1}}),
        ("admin", f"POST {label}/0/label", {"json": [True]}),
        ("admin", f"POST {label}/0/label", {"json": {"success": False, "note": "x" * 5000}}),
        ("admin", f"POST {label}/7/label", ok),  # no such proposal
        ("admin", "POST /api/sessions/999/proposals/0/label", ok),  # no such session
        ("admin", f"POST {label}/0/label", ok),  # plain
        ("admin", f"POST {label}/0/label", ok),  # the same again: a replay
        ("admin", f"POST {label}/0/label", {"json": {"success": False}}),  # 409
        ("admin", f"POST {label}/1/label?samples=inline",
         {"json": {"success": False, "failure_intervals": [[0.1, 0.2]], "note": "spill"}}),
        ("admin", f"POST {label}/2/label?samples=url&unknown=1", ok),
        ("none", f"GET {label}/3/samples", {}),
        ("none", f"GET {label}/3/samples?v=0123456789abcdef", {}),  # not its version
        ("none", f"GET {label}/3/samples?v=XYZ", {}),
        ("none", f"GET {label}/3/samples?v=a&v=b", {}),
        ("none", f"GET {label}/3/samples", {"headers": {"if-none-match": "x" * 201}}),
        ("none", f"GET {label}/3/samples", {"headers": {"if-none-match": "*"}}),
        ("none", f"GET {label}/99/samples", {}),
        ("none", f"GET /api/sessions/{other}/proposals/0/samples?x=1", {}),
    ]


_STAMP = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)?")
_VERSION = re.compile(r"(v=|\")[0-9a-f]{16}")


def _same(text: str) -> str:
    """A reply without what differs between two servers given the same requests: times,
    and the version tags made from them."""
    return _VERSION.sub(r"\1<version>", _STAMP.sub("<time>", text))


def _script(server: LiveServer) -> list[tuple[int, str, str]]:
    admin = server.admin()
    demo = admin.post("/api/demonstrations", json=_demo()).json()["id"]
    sids = [admin.post("/api/sessions", json={
        "demonstration_id": demo, "delta0": 0.05, "max_iterations": 12,
        "safety_check": "off"}).json()["id"] for _ in range(2)]
    labeler = admin.post(f"/api/sessions/{sids[1]}/share").json()["token"]
    auth = {"admin": f"Bearer {server.admin_token}", "labeler": f"Bearer {labeler}",
            "bad": "Bearer fk_" + "a" * 43, "basic": "Basic dXNlcjpwYXNz"}
    replies = []
    with httpx.Client(base_url=server.base_url, timeout=30) as client:
        for who, what, kwargs in _requests(*sids):
            method, path = what.split(" ", 1)
            headers = {**kwargs.get("headers", {}),
                       **({"authorization": auth[who]} if who in auth else {})}
            r = client.request(method, path, **{**kwargs, "headers": headers})
            etag = r.headers.get("etag", "")
            replies.append((r.status_code, _same(r.text), _same(etag) + " " +
                            r.headers.get("cache-control", "")))
    return replies


@pytest.fixture(scope="module")
def servers(tmp_path_factory: pytest.TempPathFactory) -> Iterator[list[LiveServer]]:
    live = [LiveServer(tmp_path_factory.mktemp(f"lean-{on}"),
                       env={"FORKFUL_LEAN_ROUTES": on}).start() for on in ("1", "0")]
    yield live
    for s in live:
        s.stop()


def test_the_lean_and_fastapi_handlers_answer_the_same_requests_alike(
        servers: list[LiveServer]) -> None:
    """Every reply (status, body, ETag, Cache-Control) is the same from a server with
    lean routes and one without, odd requests and plain ones, refusals and labels."""
    lean, full = (_script(s) for s in servers)
    assert len(lean) == len(_requests(1, 2))
    for k, (a, b) in enumerate(zip(lean, full, strict=True)):
        assert a == b, (k, _requests(1, 2)[k][:2], a, b)
    codes = [c for c, _, _ in lean]
    assert codes[:4] == [401, 401, 401, 403] and codes[4] == 401  # the token comes first
    assert 422 in codes and 200 in codes and 409 in codes and 304 in codes


@pytest.fixture(scope="module")
def pg_servers(tmp_path_factory: pytest.TempPathFactory) -> Iterator[list[LiveServer]]:
    """Two servers on PostgreSQL, each on a store of its own: one labelling plain
    requests on its event loop (services/loop_teaching.py), one in worker threads."""
    with ExitStack() as stack:
        try:
            urls = [stack.enter_context(postgres_server()) for _ in range(2)]
        except RuntimeError as exc:
            pytest.skip(f"PostgreSQL could not be started here: {exc}")
        live = [LiveServer(tmp_path_factory.mktemp(f"loop-{on}"), database_url=url,
                           env={"FORKFUL_LOOP_STATEMENTS": on}).start()
                for on, url in zip(("1", "0"), urls, strict=True)]
        stack.callback(lambda: [s.stop() for s in live])
        yield live


def test_on_postgresql_the_loop_and_the_threads_answer_the_same_requests_alike(
        pg_servers: list[LiveServer]) -> None:
    """Two paths to one result: every reply of the script, odd and plain, refusals,
    replays and labels, is the same whether the statements ran on the loop or not."""
    on_loop, in_threads = (_script(s) for s in pg_servers)
    for k, (a, b) in enumerate(zip(on_loop, in_threads, strict=True)):
        assert a == b, (k, _requests(1, 2)[k][:2], a, b)


def test_on_postgresql_plain_requests_run_on_the_loop(monkeypatch: pytest.MonkeyPatch,
                                                      tmp_path: Path) -> None:
    """A plain label (either reply) and its samples GET are answered on the event loop,
    a replay by the service in a thread; with ``loop_statements`` off, none on the loop."""
    taken: list[str] = []
    for name in ("label_on_loop", "samples_on_loop"):
        real = getattr(proposals, name)

        async def spied(*args: Any, _real: Any = real, _name: str = name) -> Any:
            result = await _real(*args)
            answer = result[0] if _name == "label_on_loop" else result  # (and its token)
            taken.append(_name if answer is not None else "thread")
            return result

        monkeypatch.setattr(proposals, name, spied)
    try:
        cm = postgres_server()
        url = cm.__enter__()
    except RuntimeError as exc:
        pytest.skip(f"PostgreSQL could not be started here: {exc}")
    try:
        app = create_app(Settings(data_dir=tmp_path, database_url=url, seed=False))
        token, _ = create_token(app.state.service.db, "admin")
        with TestClient(app, headers={"Authorization": f"Bearer {token}"}) as client:
            demo = client.post("/api/demonstrations", json=_demo()).json()["id"]
            sid = client.post("/api/sessions", json={
                "demonstration_id": demo, "delta0": 0.05, "max_iterations": 12,
                "safety_check": "off"}).json()["id"]
            base = f"/api/sessions/{sid}/proposals"
            first = client.post(f"{base}/0/label", json={"success": True})
            assert first.status_code == 200, first.text
            # Without its version (or on another replica) they are read from the store.
            assert client.get(f"{base}/1/samples").status_code == 200
            inline = client.post(f"{base}/1/label?samples=inline", json={"success": False})
            assert inline.status_code == 200 and inline.json()["next_proposal"]["positions"]
            again = client.post(f"{base}/1/label", json={"success": False})
            assert again.status_code == 200 and again.json()["replayed"]
            assert taken == ["label_on_loop", "samples_on_loop", "label_on_loop", "thread"]
        assert app.state.loop_connections is None  # closed with the app
        off = create_app(Settings(data_dir=tmp_path / "off", database_url=url, seed=False,
                                  loop_statements=False))
        with TestClient(off, headers={"Authorization": f"Bearer {token}"}) as client:
            assert off.state.loop_connections is None
            assert client.post(f"{base}/2/label", json={"success": True}).status_code == 200
        assert len(taken) == 4
    finally:
        cm.__exit__(None, None, None)


def test_plain_requests_skip_the_dependency_solver_and_odd_ones_do_not(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The lean way in is taken: a plain label and samples GET solve no dependencies,
    while a request with a bad body is answered by FastAPI's handler."""
    app = create_app(Settings(data_dir=tmp_path))
    token, _ = create_token(app.state.service.db, "admin")
    solved: list[str] = []
    solve = routing.solve_dependencies

    async def counted(*, request: Request | None, **kwargs: Any) -> Any:
        if request is not None:  # (None: the app's lifespan dependencies)
            solved.append(request.url.path)
        return await solve(request=request, **kwargs)

    monkeypatch.setattr(routing, "solve_dependencies", counted)
    with TestClient(app, headers={"Authorization": f"Bearer {token}"}) as client:
        demo = client.post("/api/demonstrations", json=_demo()).json()["id"]
        sid = client.post("/api/sessions", json={
            "demonstration_id": demo, "delta0": 0.05, "max_iterations": 12,
            "safety_check": "off"}).json()["id"]
        solved.clear()
        reply = client.post(f"/api/sessions/{sid}/proposals/0/label", json={"success": True})
        assert reply.status_code == 200, reply.text
        assert client.get(reply.json()["next_proposal"]["samples_url"]).status_code == 200
        assert solved == []
        bad = client.post(f"/api/sessions/{sid}/proposals/1/label", json={"success": 1})
        assert bad.status_code == 422 and "success" in bad.json()["detail"]
        assert solved == [f"/api/sessions/{sid}/proposals/1/label"]
        app.state.settings.lean_routes = False  # off: every request through FastAPI
        assert client.get(f"/api/sessions/{sid}/proposals/1/samples").status_code == 200
        assert solved[-1] == f"/api/sessions/{sid}/proposals/1/samples"


def test_plain_numbers_and_queries() -> None:
    assert plain_int("42", 1, 100) == 42 and plain_int("007", 1, 100) == 7
    for odd in ("0", "101", "-1", "+1", " 1", "1.0", "٣", "", "9" * 30):
        assert plain_int(odd, 1, 100) is None, odd

    def request(query: str) -> Request:
        return Request({"type": "http", "query_string": query.encode(), "headers": []})

    known = {"v": lambda v: v == "ok"}
    assert plain_query(request(""), known) == {}
    assert plain_query(request("v=ok"), known) == {"v": "ok"}
    for odd in ("v=no", "v=ok&v=ok", "w=ok", "v=ok&w=1"):
        assert plain_query(request(odd), known) is None, odd
