"""Who may call each route: docs/security.md's table is what a live server does.

Every operation of the OpenAPI document is called on a real server four ways: without a
token, without a token but with a Forkful page's stop header, with a labeler's share
token (of session 1; robots are the Niryo One) and with an admin token (only where the
labeler was refused, to tell "admin" from "only the motion's owner"). A refusal is 401
or 403; anything else
means the token got past the gate (bodies are empty, so most then answer 422). The
table this gives must be the one in docs/security.md, between its route-table marks.
"""

from __future__ import annotations

import re
from pathlib import Path

import httpx
import pytest
from server_process import LiveServer

DOC = Path(__file__).resolve().parents[2] / "docs" / "security.md"
BEGIN, END = "<!-- route-table:begin -->", "<!-- route-table:end -->"
REFUSED = (401, 403)


def _call(client: httpx.Client, method: str, path: str, headers: dict[str, str]) -> int:
    url = re.sub(r"\{[^}]+\}", "1", path.replace("{name}", "niryo_one"))
    body = {} if method in ("POST", "PUT", "PATCH") else None
    with client.stream(method, url, json=body, headers=headers) as reply:  # streams: status
        assert reply.status_code != 429, "rate limited: the probe would measure nothing"
        return reply.status_code


def _without_admin(client: httpx.Client, method: str, path: str, labeler: str
                   ) -> str | None:
    if _call(client, method, path, {}) not in REFUSED:
        return "anyone"
    if _call(client, method, path, {"X-Forkful-Stop": "1"}) not in REFUSED:
        return "anyone on a Forkful page (STOP rule)"
    if _call(client, method, path, {"Authorization": f"Bearer {labeler}"}) not in REFUSED:
        return "any valid token"
    return None


def measured_table(server) -> str:
    """The table, measured. The admin's calls come last (they may delete session 1,
    whose labeler the others use)."""
    admin = server.admin()
    labeler = admin.post("/api/sessions/1/share").json()["token"]
    spec = admin.get("/openapi.json").json()
    operations = [(method.upper(), path) for path, ops in sorted(spec["paths"].items())
                  for method in sorted(ops)]
    with httpx.Client(base_url=server.base_url, timeout=60) as client:
        who = {op: _without_admin(client, *op, labeler) for op in operations}
        as_admin = {"Authorization": f"Bearer {server.admin_token}"}
        for op in operations:
            if who[op] is None:
                who[op] = ("admin" if _call(client, *op, as_admin) not in REFUSED
                           else "only the token that started the motion")
    rows = [f"| `{method}` | `{path}` | {who[method, path]} |" for method, path in operations]
    return "\n".join(["| method | route | who may call it |", "|---|---|---|", *rows])


@pytest.fixture
def server(tmp_path: Path):
    """A live server whose failed-token limit the probe's refusals cannot reach."""
    live = LiveServer(tmp_path / "data",
                      env={"FORKFUL_AUTH_FAILURES_PER_MINUTE": "100000"}).start()
    yield live
    live.stop()


def test_the_route_table_in_the_security_document_is_what_the_server_does(
        server, artifacts: Path) -> None:
    text = DOC.read_text()
    assert BEGIN in text and END in text, f"{DOC} has no route table between its marks"
    documented = text.split(BEGIN, 1)[1].split(END, 1)[0].strip()
    measured = measured_table(server)
    if documented != measured:
        (artifacts / "route-table.md").write_text(measured + "\n")
    assert documented == measured, (
        "docs/security.md's route table is not what the server does; the measured one is "
        "in artifacts/route-table.md, to put between the marks")
