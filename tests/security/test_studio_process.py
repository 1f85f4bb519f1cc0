"""The studio as its own process (``forkful studio``) keeps the API's login.

The deployment of the compose file, without docker: PostgreSQL, one ``forkful serve``
relaying ``/studio/`` to a ``forkful studio`` process (``FORKFUL_STUDIO_UPSTREAM``),
one ``forkful worker``. Browsers (headless Chromium) and raw WebSockets come in
through the API only; the tickets the API gives are in the store; the studio closes
any connection without one it can redeem, once.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from postgres_fixture import postgres_server
from server_process import LiveCommand, LiveServer, free_port, live_worker, poll_json
from sqlalchemy import create_engine, text
from studio_probe import open_socket, press
from studio_probe import run as _run


@pytest.fixture(scope="module")
def deployment(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[LiveServer, int, str]]:
    try:
        cm = postgres_server()
        url = cm.__enter__()
    except RuntimeError as exc:
        pytest.skip(f"PostgreSQL could not be started here: {exc}")
    root = tmp_path_factory.mktemp("studio-process")
    studio_port = free_port()
    api = LiveServer(root / "api", database_url=url,
                     env={"FORKFUL_STUDIO_UPSTREAM": f"ws://127.0.0.1:{studio_port}"}).start()
    api.studio_url = f"{api.base_url}/studio/"
    worker = live_worker(url, root / "worker.log").start()
    studio = LiveCommand(["studio", "--database-url", url, "--viser-port", str(studio_port)],
                         root / "studio.log", "forkful studio:").start(timeout=120)
    try:
        yield api, studio_port, url
    finally:
        studio.stop()
        worker.stop()
        api.stop()
        cm.__exit__(None, None, None)


def _open(url: str, origin: str | None) -> object:
    """The probe with a 5 s watch: the studio closes what it refuses at once."""
    return open_socket(url, origin, hold_s=5.0)


def _labels(url: str) -> list[tuple[int, int | None, str | None]]:
    engine = create_engine(url.replace("postgresql://", "postgresql+psycopg://"))
    with engine.connect() as conn:
        rows = conn.execute(text("SELECT l.proposal_id, l.token_id, t.role FROM labels l "
                                 "LEFT JOIN tokens t ON t.id = l.token_id")).all()
    engine.dispose()
    return [tuple(r) for r in rows]


def test_the_api_relays_to_the_studio_process_and_runs_none_itself(deployment) -> None:
    api, studio_port, _ = deployment
    assert api.client().get("/api/studio").json()["url"] == api.studio_url
    ws = api.base_url.replace("http://", "ws://") + "/studio"
    assert _run(_open(ws, "http://evil.example")) == "refused 403"
    assert _run(_open(ws, api.base_url)) == "open"  # view only, relayed to the process
    # Dialled directly, without a ticket or with a made-up one, the studio closes it.
    assert _run(_open(f"ws://127.0.0.1:{studio_port}/", None)).startswith("closed")
    assert _run(_open(f"ws://127.0.0.1:{studio_port}/?ticket=forged", None)).startswith(
        "closed")
    assert "relayed to ws://127.0.0.1" in api.log.read_text()  # no studio of its own


def test_without_a_token_the_studio_process_is_view_only(deployment, studio_pages) -> None:
    api, _, url = deployment
    sid = min(s["id"] for s in api.client().get("/api/sessions").json())
    poll_json(api.client(), f"/api/sessions/{sid}",
              lambda s: s["current_proposal"]["safety"] != "checking")
    page = studio_pages(api, None)
    page.get_by_text("view only").wait_for()
    press(page, "Success")
    page.get_by_text("the studio is view-only without a token").wait_for(timeout=60000)
    assert api.client().get(f"/api/sessions/{sid}").json()["iteration"] == 0
    assert _labels(url) == []


def test_an_admin_label_in_the_studio_process_carries_its_token(deployment,
                                                                studio_pages) -> None:
    api, _, url = deployment
    sid = min(s["id"] for s in api.client().get("/api/sessions").json())
    page = studio_pages(api, api.admin_token)
    page.get_by_text("signed in as admin").wait_for()
    press(page, "Success")
    page.get_by_text("Recorded success").wait_for(timeout=60000)
    session = api.client().get(f"/api/sessions/{sid}").json()
    assert session["iteration"] == 1
    ((_, token_id, role),) = _labels(url)
    assert token_id is not None and role == "admin"
    # The next proposal the studio made is checked by the worker, as any other.
    checked = poll_json(api.client(), f"/api/sessions/{sid}",
                        lambda s: s["current_proposal"]["safety"] != "checking")
    assert checked["current_proposal"]["safety"] in ("safe", "unsafe")


def test_a_ticket_works_once(deployment) -> None:
    _, studio_port, url = deployment
    from forkful.server.auth.studio_tickets import StoreTickets
    from forkful.server.storage.database import Database

    db = Database(url)
    ticket = StoreTickets(db).issue(None)
    first = _run(_open(f"ws://127.0.0.1:{studio_port}/?ticket={ticket}", None))
    again = _run(_open(f"ws://127.0.0.1:{studio_port}/?ticket={ticket}", None))
    db.dispose()
    assert first == "open" and again.startswith("closed")
