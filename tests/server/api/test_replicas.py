"""Two ``forkful serve`` replicas over one PostgreSQL, as the compose deployment runs them.

Nothing correct may depend on which replica a request lands on: labels taken on
alternate replicas keep one δ sequence, an event stream on one replica hears the
other's labels in commit order, and racing labels on both give one answer.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from postgres_fixture import postgres_server
from server_process import LiveServer, label, listen_events


@pytest.fixture(scope="module")
def replicas(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[LiveServer, ...]]:
    try:
        cm = postgres_server()
        url = cm.__enter__()
    except RuntimeError as exc:
        pytest.skip(f"PostgreSQL could not be started here: {exc}")
    first = LiveServer(tmp_path_factory.mktemp("replica-a"), database_url=url).start()
    second = LiveServer(tmp_path_factory.mktemp("replica-b"), database_url=url)
    second.admin_token = first.admin_token  # one store, one set of tokens
    second.start()
    try:
        yield first, second
    finally:
        second.stop()
        first.stop()
        cm.__exit__(None, None, None)


def _session(admin, **extra) -> int:
    demo = admin.get("/api/demonstrations").json()[0]["id"]
    made = admin.post("/api/sessions", json={"demonstration_id": demo, "delta0": 0.1,
                                             "max_iterations": 6, **extra})
    assert made.status_code == 201, made.text
    return made.json()["id"]


def test_both_replicas_listen(replicas) -> None:
    for replica in replicas:
        health = replica.client().get("/api/health").json()
        assert (health["database"], health["events"]) == ("postgresql", "listening")


def test_alternate_labels_keep_one_delta_sequence_and_stream_everywhere(replicas) -> None:
    a, b = replicas
    sid = _session(a.admin())
    # A tablet on replica B, watching; it must hear every label, the ones taken on A too.
    events, ready, thread = listen_events(
        b, f"/api/sessions/{sid}/events",
        lambda kind, data: kind == "label" and data["session"]["state"] == "done")
    assert ready.wait(20)
    deltas, taken_on = [], []
    for i in range(6):
        replica = replicas[i % 2]
        with replica.admin() as c:
            cur = c.get(f"/api/sessions/{sid}").json()["current_proposal"]
            deltas.append(cur["delta"])
            r = label(c, sid, cur["n"], {"success": cur["delta"] <= 0.155})
            assert r.status_code == 200, r.text
            taken_on.append(replica.port)
    thread.join(30)
    assert deltas == [0.1, 0.2, 0.15, 0.175, 0.1625, 0.15625]  # what one process gives
    state = b.client().get(f"/api/sessions/{sid}").json()
    assert (state["delta_min"], state["delta_max"], state["state"]) == (0.15, 0.15625, "done")
    assert a.client().get(f"/api/sessions/{sid}").json() == state
    heard = [data["labelled"] for kind, data in events if kind == "label"]
    assert heard == [0, 1, 2, 3, 4, 5]  # in commit order, half of them taken on A
    assert len(set(taken_on)) == 2


def test_racing_labels_on_both_replicas_give_one_answer(replicas) -> None:
    a, b = replicas
    sid = _session(a.admin())

    def one(i: int) -> tuple[int, bool]:
        with replicas[i % 2].admin() as c:
            r = label(c, sid, 0, {"success": True})
            return r.status_code, r.json()["replayed"]

    with ThreadPoolExecutor(12) as pool:
        results = list(pool.map(one, range(12)))
    assert all(code == 200 for code, _ in results)
    assert sum(not replayed for _, replayed in results) == 1
    history = b.client().get(f"/api/sessions/{sid}").json()["history"]
    assert [p["label"] for p in history] == [True, None]


def test_a_safety_verdict_reaches_the_other_replica(replicas) -> None:
    a, b = replicas
    sid = _session(a.admin(), safety_check="auto")
    events, ready, thread = listen_events(
        b, f"/api/sessions/{sid}/events", lambda kind, data: kind == "label")
    assert ready.wait(20)
    with a.admin() as c:
        r = label(c, sid, 0, {"success": True})  # waits for A's check of proposal 0
        assert r.status_code == 200, r.text
    thread.join(60)
    kinds = [kind for kind, _ in events]
    assert kinds[0] == "state" and kinds[-1] == "label"
    assert set(kinds[1:-1]) <= {"safety"}
