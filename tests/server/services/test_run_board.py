"""The run board on a real SQLite store: two processes' boards (two origins) over one
store and one broker, which delivers their calls as a relay would."""

from __future__ import annotations

import math
import threading
from concurrent.futures import ThreadPoolExecutor
from datetime import timedelta
from pathlib import Path

import pytest

from forkful.errors import ConflictError, ForkfulError, ServerBusyError
from forkful.server.events.broker import EventBroker
from forkful.server.services import run_board, task_service
from forkful.server.services.feeding_service import FeedingService
from forkful.server.services.run_board import STALE_S, RunBoard
from forkful.server.storage.database import Database
from forkful.server.storage.models import TaskRunRow, utcnow


@pytest.fixture
def boards(tmp_path: Path) -> tuple[RunBoard, RunBoard]:
    db = Database(f"sqlite:///{tmp_path / 'runs.db'}")
    db.create_all()
    broker = EventBroker()
    return RunBoard(db, broker, "process-a"), RunBoard(db, broker, "process-b")


def test_a_run_claimed_by_one_process_is_refused_to_another_and_read_by_both(boards) -> None:
    a, b = boards
    assert a.read("feeding") is None and b.elsewhere("feeding") is None
    a.claim("feeding", {"state": "starting"})
    with pytest.raises(ConflictError, match="another server process"):
        b.claim("feeding", {"state": "starting"})
    a.post("feeding", {"state": "scoop", "bite": 2}, running=True)
    b.post("feeding", {"state": "forged"}, running=False)  # not b's run: ignored
    record = b.elsewhere("feeding")
    assert record is not None and record.owner == "process-a" and record.live
    assert record.status == {"state": "scoop", "bite": 2}
    assert a.elsewhere("feeding") is None  # its own run is not elsewhere
    a.claim("feeding", {"state": "starting"})  # its own again: allowed
    a.post("feeding", {"state": "done"}, running=False)
    assert b.elsewhere("feeding") is None and not b.read("feeding").live
    b.claim("feeding", {"state": "starting"})  # the run ended: anyone may start


def test_an_owner_that_stopped_beating_holds_nothing(boards) -> None:
    a, b = boards
    a.claim("plating", {"state": "look"})
    with a.db.write() as s:
        s.get(TaskRunRow, "plating").updated_at = utcnow() - timedelta(seconds=STALE_S + 1)
    record = b.read("plating")
    assert record.running and not record.live  # it said running, and went silent
    assert b.elsewhere("plating") is None
    b.claim("plating", {"state": "starting"})
    assert b.read("plating").owner == "process-b"


def test_a_call_is_answered_by_the_owner_and_its_errors_come_back_as_theirs(boards) -> None:
    a, b = boards
    heard: list[tuple[str, dict]] = []

    def handler(call: str, args: dict) -> dict:
        heard.append((call, args))
        if call == "busy":
            raise ConflictError("the run here has ended")
        if call == "bad":
            raise ForkfulError("the mouth is beyond reach")
        if call == "broken":
            raise KeyError("position")  # a fault of the owner, not of the request
        return {"mouth": args["position"]}

    a.answer("feeding", handler)
    with pytest.raises(ConflictError, match="no feeding run"):
        b.call("feeding", "mouth", {"position": [0.1, 0.2, 0.3]})  # nobody runs one
    a.claim("feeding", {"state": "scoop"})
    assert b.call("feeding", "mouth", {"position": [0.1, 0.2, 0.3]}) == {
        "mouth": [0.1, 0.2, 0.3]}
    with pytest.raises(ConflictError, match="has ended"):
        b.call("feeding", "busy", {})
    with pytest.raises(ForkfulError, match="beyond reach") as bad:
        b.call("feeding", "bad", {})
    assert type(bad.value) is ForkfulError  # 422, not a conflict
    with pytest.raises(ServerBusyError, match="could not answer"):
        b.call("feeding", "broken", {})  # answered at once, not after the wait
    assert [call for call, _ in heard] == ["mouth", "busy", "bad", "broken"]


def test_an_owner_that_does_not_answer_is_a_503_not_a_hang(boards, monkeypatch) -> None:
    a, b = boards
    monkeypatch.setattr(run_board, "CALL_S", 0.2)
    a.claim("feeding", {"state": "scoop"})  # a runs it, but answers no calls
    with pytest.raises(ServerBusyError, match="did not answer"):
        b.call("feeding", "mouth", {"position": [0.1, 0.2, 0.3]})
    assert b._waiting == {}  # nothing left waiting


def test_a_flood_of_shared_calls_reaches_the_owner_once(boards) -> None:
    """An open read forwarded to the owner (the camera frame): however many requests
    come at once, one call goes out per reuse period, and they all get its answer."""
    a, b = boards
    calls: list[str] = []
    a.answer("plating", lambda call, args: calls.append(call) or {"png": "x"})
    a.claim("plating", {"state": "look"})
    with ThreadPoolExecutor(8) as pool:
        answers = list(pool.map(lambda _: b.call_shared("plating", "frame", math.inf), range(16)))
    assert answers == [{"png": "x"}] * 16 and calls == ["frame"]
    assert b.call_shared("plating", "frame", 0.0) == {"png": "x"}  # kept no longer
    assert calls == ["frame", "frame"]


def test_first_claims_racing_on_postgresql_give_one_owner_and_no_error() -> None:
    """Two replicas starting the first run of a channel at once both find no row and
    insert one: the loser must get a conflict (409), never the insert's error (500)."""
    from postgres_fixture import postgres_store

    with postgres_store() as db:
        broker = EventBroker()
        boards = [RunBoard(db, broker, f"process-{k}") for k in range(2)]
        for round_ in range(5):  # a fresh channel each round: the race is on the insert
            channel = f"race-{round_}"
            start = threading.Barrier(8)

            def claim(i: int, channel: str = channel, start: threading.Barrier = start) -> str:
                board = boards[i % 2]
                start.wait()
                try:
                    board.claim(channel, {"state": "starting"})
                except ConflictError:
                    return "conflict"
                return board.origin

            with ThreadPoolExecutor(8) as pool:
                outcomes = list(pool.map(claim, range(8)))
            winners = {o for o in outcomes if o != "conflict"}
            assert len(winners) == 1, outcomes
            assert boards[0].read(channel).owner in winners


def test_a_service_reads_the_board_for_its_status_once_per_beat(boards, monkeypatch) -> None:
    """The studio asks a service for its status 40 times a second: the board is read as
    often as an owner writes it, not once per question."""
    a, b = boards
    a.claim("feeding", {"state": "scoop", "bite": 1})
    feeding = FeedingService(b.broker, board=b)  # b's process runs nothing itself
    reads: list[str] = []
    real_read = b.read
    monkeypatch.setattr(b, "read", lambda channel: reads.append(channel) or real_read(channel))
    monkeypatch.setattr(task_service, "BEAT_S", math.inf)
    assert [feeding.status()["state"] for _ in range(40)] == ["scoop"] * 40
    assert reads == ["feeding"]
    monkeypatch.setattr(task_service, "BEAT_S", 0.0)  # kept no longer: read again
    a.post("feeding", {"state": "lift", "bite": 1}, running=True)
    assert feeding.status()["state"] == "lift" and reads == ["feeding", "feeding"]
