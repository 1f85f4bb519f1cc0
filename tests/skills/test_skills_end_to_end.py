"""Skills, end to end over the API: what is taught and improved is what the robot feeds with.

The real Niryo One recording ``scoop_yogurt.txt`` is uploaded, made the "scoop" skill,
improved by PSPS with the automatic teacher (simulated food judges each proposal),
promoted, and three bites are fed with the promoted version in simulation. The same
runs on the seeded Pepper sample. Skips cleanly without ``../shared``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from server_process import LiveServer, poll_json

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "demonstrations"
RESULTS = Path(__file__).resolve().parents[2] / "artifacts" / "skills-end-to-end.jsonl"


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    server = LiveServer(tmp_path_factory.mktemp("skills")).start()
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text("")
    yield server
    server.stop()


def _improve_promote(live: LiveServer, demo_id: int, robot: str) -> dict:
    """An unattended session improving the robot's "scoop" skill, promoted into it."""
    admin = live.admin()
    scoop = next(s for s in admin.get("/api/skills", params={"robot": robot}).json()
                 if s["name"] == "scoop")
    assert scoop["current"]["origin"] == "sample"  # the seeded built-in stroke
    session = admin.post("/api/sessions", json={
        "demonstration_id": demo_id, "delta0": 0.05, "max_iterations": 8,
        "skill_id": scoop["id"], "teacher": {"food": "rice"}})
    assert session.status_code == 201, session.text
    sid = session.json()["id"]
    assert session.json()["teacher"]["demonstration_grams"] > 1.0
    done = poll_json(admin, f"/api/sessions/{sid}", lambda s: s["state"] == "done",
                     limit_s=600)
    assert done["state"] == "done", done
    history = done["history"]
    assert all(p["reason"] in ("simulated teacher", "simulation") for p in history)
    assert any(p["label"] for p in history), [p["note"] for p in history]
    assert any(p["label"] is False for p in history)  # the search found where it breaks
    assert done["best_roughness"] < done["demo_roughness"]
    promoted = admin.post(f"/api/sessions/{sid}/promote", json={})
    assert promoted.status_code == 200, promoted.text
    skill = promoted.json()
    assert skill["id"] == scoop["id"] and skill["current_version"] == 2
    current = skill["current"]
    assert current["origin"] == "proposal" and current["session_id"] == sid
    assert current["kind"] == "joint" and current["frame"] == done["teacher"]["frame"]
    assert current["proposal"] == done["best_proposal_id"]
    assert current["roughness"] == pytest.approx(done["best_roughness"])
    assert current["saved"] > 0.5
    assert skill["log"][-1]["action"] == "promote" and skill["log"][-1]["by"] is not None
    assert sid in skill["sessions"] and demo_id in skill["demonstrations"]
    return {"skill": skill, "session": done}


def _upload_real_scoop(live: LiveServer) -> int:
    """The real Niryo One scoop, uploaded as the arm recorded it; its demonstration id."""
    if not SHARED.is_dir():
        pytest.skip(f"shared data not present at {SHARED} (a fresh clone has none)")
    file = SHARED / "niryo_one" / "scoop_yogurt.txt"
    up = live.admin().post("/api/demonstrations",
                           files={"file": (file.name, file.read_bytes())},
                           data={"format": "text", "robot": "niryo_one",
                                 "source": "kinesthetic"})
    assert up.status_code == 201, up.text
    return int(up.json()["id"])


def _feed(live: LiveServer, robot: str) -> dict:
    """Three bites with the robot's "scoop" skill at its current version."""
    admin = live.admin()
    start = admin.post("/api/feeding/start", json={"robot": robot, "bites": 3,
                                                    "realtime": False})
    assert start.status_code == 201, start.text
    status = poll_json(admin, "/api/feeding", lambda s: not s["running"], limit_s=600)
    assert status["state"] == "done", status["log"][-3:]
    return status


def _feed_with_the_promoted(live: LiveServer, robot: str, out: dict, source: str) -> None:
    """Three bites, every one with the promoted version; the figures go to artifacts/."""
    skill = out["skill"]
    status = _feed(live, robot)
    label = f"{skill['name']} v{skill['current_version']} (skill {skill['id']}, role scoop)"
    assert status["skill"] == label
    assert {s["skill"] for s in status["scoop_log"]} == {label}  # every bite, promoted
    assert sorted({s["bite"] for s in status["scoop_log"]}) == [1, 2, 3]
    assert status["grams_fed"] > 3 * out["session"]["teacher"]["required_grams"]
    with RESULTS.open("a") as fh:
        fh.write(json.dumps({"robot": robot, "demonstration": source,
                             "demo_roughness": out["session"]["demo_roughness"],
                             "promoted_roughness": skill["current"]["roughness"],
                             "grams_fed": status["grams_fed"],
                             "scoops": status["scoop_log"]}) + "\n")


@pytest.fixture(scope="module")
def niryo_promoted(live: LiveServer) -> dict:
    """The real Niryo scoop, improved unattended and promoted into niryo_one's "scoop"."""
    return _improve_promote(live, _upload_real_scoop(live), "niryo_one")


def test_the_real_niryo_scoop_is_taught_improved_promoted_and_fed_with(
        live: LiveServer, niryo_promoted: dict) -> None:
    _feed_with_the_promoted(live, "niryo_one", niryo_promoted, "scoop_yogurt.txt")


def test_the_promoted_real_scoop_moves_to_the_ur5_and_feeds_three_bites_there(
        live: LiveServer, niryo_promoted: dict) -> None:
    """Thesis chapter 5's promise: taught on the Niryo One, used by the UR5. The
    transfer puts the UR5's spoon on, takes the scoop role there, and feeding on the
    UR5 scoops with it, every bite logged with its version and role."""
    admin = live.admin()
    skill = niryo_promoted["skill"]
    moved = admin.post(f"/api/skills/{skill['id']}/transfer", json={"robot": "ur5"})
    assert moved.status_code == 201, moved.text
    derived = moved.json()
    assert derived["roles"] == ["scoop"] and derived["current"]["safety"] == "safe"
    note = derived["current"]["note"]
    assert f"skill {skill['id']} v{skill['current_version']} on niryo_one" in note
    assert "at food (0.45, 0.25) m (ur5's plate, the default)" in note
    status = _feed(live, "ur5")
    label = f"{derived['name']} v1 (skill {derived['id']}, role scoop)"
    assert status["skill"] == label
    assert {s["skill"] for s in status["scoop_log"]} == {label}
    assert sorted({s["bite"] for s in status["scoop_log"]}) == [1, 2, 3]
    assert status["grams_fed"] > 3 * niryo_promoted["session"]["teacher"]["required_grams"]
    with RESULTS.open("a") as fh:
        fh.write(json.dumps({"robot": "ur5", "transferred_from": skill["id"], "note": note,
                             "grams_fed": status["grams_fed"],
                             "scoops": status["scoop_log"]}) + "\n")


ROBOTS = ["niryo_one", "niryo_one_v2", "ur5", "kinova_mico", "pepper_left_arm"]
#: Every real recording in ../shared/data/demonstrations/ made by an arm: (file, its
#: robot, the upload's fields). The human fork's is a person's (test_real_recordings).
RECORDINGS = [(f"niryo_one/{name}", "niryo_one", {}) for name in (
    "scoop_yogurt.txt", "deposit_yogurt.txt", "wash_spoon.txt")] + [
    (f"niryo_one/{name}", "niryo_one", {"kind": "pose", **arm}) for name, arm in (
        ("scoop_yogurt_poses.txt", {}), ("deposit_yogurt_poses.txt", {}),
        ("wash_spoon_poses.txt", {}), ("draw_circle.txt", {}), ("short_fork_stab.txt", {}),
        ("acquire_tomato.txt", {"arm": "0"}), ("acquire_tomato.txt", {"arm": "1"}),
        ("deposit_tomato.txt", {"arm": "0"}), ("deposit_tomato.txt", {"arm": "1"}))] + [
    ("ur5/ur5_translated_pose_data.txt", "ur5", {"kind": "pose", "utensil": "fork"})]


def _session_promoted(admin, demo: dict, label: str) -> dict:
    """A session on the demonstration, its first safe proposal answered a success by a
    person, promoted into a new skill; the skill."""
    created = admin.post("/api/sessions", json={"demonstration_id": demo["id"],
                                                "delta0": 0.05, "name": label})
    assert created.status_code == 201, created.text
    sid = created.json()["id"]
    # In the auto mode an unsafe proposal is failed by the check itself; answer a safe one.
    session = poll_json(admin, f"/api/sessions/{sid}", lambda s: s["state"] == "done" or (
        s["current_proposal"]["safety"] == "safe"))
    assert session["state"] == "active", (label, session["history"])
    n = session["current_proposal"]["n"]
    answered = admin.post(f"/api/sessions/{sid}/proposals/{n}/label", json={"success": True})
    assert answered.status_code == 200, answered.text
    promoted = admin.post(f"/api/sessions/{sid}/promote", json={"skill_name": label[:200]})
    assert promoted.status_code == 200, promoted.text
    return promoted.json()


def test_every_real_recording_transfers_to_every_arm_or_says_where_and_why(
        live: LiveServer) -> None:
    """Each real recording of an arm, uploaded as its own kinesthetic recording, taught
    in a session, promoted and carried to every other arm: a safe version there in the
    scoop role (so feeding there uses it), or a 409 naming the place and the checks. The
    roles are put back afterwards; the table goes to artifacts/."""
    if not SHARED.is_dir():
        pytest.skip(f"shared data not present at {SHARED} (a fresh clone has none)")
    admin = live.admin()

    def in_role(robot: str) -> int | None:
        roles = admin.get(f"/api/robots/{robot}/roles").json()
        return next(r["skill_id"] for r in roles if r["role"] == "scoop")

    before = {robot: in_role(robot) for robot in ROBOTS}
    table = []
    for file, robot, fields in RECORDINGS:
        path = SHARED / file
        label = f"{path.name}" + (f" arm {fields['arm']}" if "arm" in fields else "")
        demo = admin.post("/api/demonstrations", files={"file": (path.name, path.read_bytes())},
                          data={"format": "text", "robot": robot, "source": "kinesthetic",
                                **fields})
        assert demo.status_code == 201, (label, demo.text)
        skill = _session_promoted(admin, demo.json(), label)
        assert skill["current"]["safety"] != "unsafe", skill["current"]
        source_path = np.array(admin.get(
            f"/api/skills/{skill['id']}/versions/{skill['current_version']}").json()["tool_path"])
        for target in (r for r in ROBOTS if r != robot):
            moved = admin.post(f"/api/skills/{skill['id']}/transfer",
                               json={"robot": target, "role": "scoop"})
            row = {"recording": label, "robot": target, "status": moved.status_code}
            if moved.status_code == 409:
                detail = moved.json()["detail"]
                assert " at food (" in detail and " m (" in detail, detail
                row["reason"] = detail
            else:
                assert moved.status_code == 201, moved.text
                derived = moved.json()
                assert derived["current"]["safety"] == "safe", derived["current"]
                assert in_role(target) == derived["id"]  # the task there uses it
                path_b = np.array(admin.get(
                    f"/api/skills/{derived['id']}/versions/1").json()["tool_path"])
                row["path_error_mm"] = float(np.abs(path_b - source_path).max() * 1000)
                assert row["path_error_mm"] < 2.0
                row["note"] = derived["current"]["note"]
            table.append(row)
    assert any(r["robot"] == "ur5" and r["status"] == 201 for r in table)
    for robot, skill_id in before.items():  # as they were, for the tests after this one
        if skill_id is not None:
            put = admin.put(f"/api/robots/{robot}/roles/scoop", json={"skill_id": skill_id})
            assert put.status_code == 200, put.text
    with RESULTS.open("a") as fh:
        for row in table:
            fh.write(json.dumps({"transfer_table": row}) + "\n")


def test_the_seeded_pepper_sample_is_improved_promoted_and_fed_with(live: LiveServer) -> None:
    sample = next(d for d in live.admin().get("/api/demonstrations").json()
                  if d["robot"] == "pepper_left_arm")
    out = _improve_promote(live, sample["id"], "pepper_left_arm")
    _feed_with_the_promoted(live, "pepper_left_arm", out, sample["name"])


def test_a_real_scoop_transfers_to_another_arm_as_a_linked_skill(live: LiveServer) -> None:
    admin = live.admin()
    source = admin.post("/api/skills", json={"name": "scoop yogurt",
                                             "demonstration_id": _upload_real_scoop(live)}).json()
    assert source["current"]["safety"] == "safe"  # the arm did it
    moved = admin.post(f"/api/skills/{source['id']}/transfer", json={"robot": "niryo_one_v2"})
    assert moved.status_code == 201, moved.text
    derived = moved.json()
    assert derived["robot"] == "niryo_one_v2" and derived["source_skill_id"] == source["id"]
    assert derived["current"]["origin"] == "transfer" and derived["kind"] == "joint"
    assert f"skill {source['id']} v1" in derived["current"]["note"]
    a = admin.get(f"/api/skills/{source['id']}/versions/1").json()
    b = admin.get(f"/api/skills/{derived['id']}/versions/1").json()
    # The same motion relative to the food, wherever the food now is.
    assert np.allclose(a["tool_path"], b["tool_path"], atol=1e-3)
    unreachable = admin.post(f"/api/skills/{source['id']}/transfer",
                             json={"robot": "niryo_one_v2", "frame": [3, 3, 0, 1, 0, 0, 0]})
    assert unreachable.status_code == 409 and "unreachable" in unreachable.json()["detail"]
    sample = next(s for s in admin.get("/api/skills", params={"robot": "ur5"}).json()
                  if s["name"] == "scoop" and s["current"]["origin"] == "sample")
    pose = admin.post(f"/api/skills/{sample['id']}/transfer", json={"robot": "kinova_mico"})
    assert pose.status_code == 409 and "joint version" in pose.json()["detail"]


def test_the_teacher_can_ask_for_a_margin_and_every_success_shows_its_grams(
        live: LiveServer) -> None:
    """The thesis's 50 % rule keeps the smoothest success even when it scoops just
    enough. Each labelled proposal now carries the grams the teacher saw it keep, so the
    caretaker can choose; the teacher can ask for 80 % of the demonstration's grams. The
    two choices are fed three bites each and the grams per bite recorded."""
    admin = live.admin()
    demo_id = _upload_real_scoop(live)
    session = admin.post("/api/sessions", json={
        "demonstration_id": demo_id, "delta0": 0.05, "max_iterations": 8,
        "teacher": {"food": "rice", "required_share": 0.8}})
    assert session.status_code == 201, session.text
    teacher = session.json()["teacher"]
    assert teacher["required_grams"] == pytest.approx(0.8 * teacher["demonstration_grams"])
    both = admin.post("/api/sessions", json={"demonstration_id": demo_id, "teacher": {
        "required_share": 0.8, "required_grams": 2.0}})
    assert both.status_code == 422 and "not both" in both.text
    sid = session.json()["id"]
    done = poll_json(admin, f"/api/sessions/{sid}", lambda s: s["state"] == "done",
                     limit_s=600)
    judged = [p for p in done["history"] if p["reason"] == "simulated teacher"]
    assert judged and all(p["grams"] is not None for p in judged)
    for p in judged:  # the figure is the teacher's own, the one its note gives
        assert (f"scooped {p['grams']:.2f} g" in p["note"]
                or f"kept {p['grams']:.2f} g" in p["note"])
        assert p["label"] == (p["grams"] >= teacher["required_grams"] and
                              p["safety"] != "unsafe")
    successes = sorted((p for p in done["history"] if p["label"]), key=lambda p: p["roughness"])
    assert successes
    smoothest, fullest = successes[0], max(successes, key=lambda p: p["grams"])
    fed = {}
    for which, proposal in (("smoothest", smoothest), ("most grams", fullest)):
        promoted = admin.post(f"/api/sessions/{sid}/promote", json={
            "proposal": proposal["n"], "skill_name": f"scoop, {which}", "role": "scoop"})
        assert promoted.status_code == 200, promoted.text
        assert promoted.json()["current"]["proposal"] == proposal["n"]
        status = _feed(live, "niryo_one")
        fed[which] = {"proposal": proposal["n"], "roughness": proposal["roughness"],
                      "teacher_grams": proposal["grams"],
                      "bites": [s["grams"] for s in status["scoop_log"]],
                      "grams_fed": status["grams_fed"]}
    with RESULTS.open("a") as fh:
        fh.write(json.dumps({"margin": 0.8, "required_grams": teacher["required_grams"],
                             "fed": fed}) + "\n")
