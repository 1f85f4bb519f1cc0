"""Roles over a live server (issue 30, finding 2): a task uses the skill in its robot's
role; transferring, promoting and assigning put a skill there, the old one stays in
the history and can be put back; a skill is renamed, and deleted once no role holds it."""

from __future__ import annotations

from pathlib import Path

from server_process import LiveServer, label, poll_json, ur5_wave_session


def _ur5_skill(admin, name: str) -> tuple[dict, int]:
    sid = ur5_wave_session(admin, 4.0, wait_for_check=True)
    demo_id = admin.get(f"/api/sessions/{sid}").json()["demonstration_id"]
    made = admin.post("/api/skills", json={"name": name, "demonstration_id": demo_id})
    assert made.status_code == 201, made.text
    return made.json(), sid


def _role(admin, robot: str, role: str) -> dict:
    roles = admin.get(f"/api/robots/{robot}/roles").json()
    return next(r for r in roles if r["role"] == role)


def _fed_with(admin, robot: str) -> str:
    """The skill a feeding run on ``robot`` starts with (the run is stopped again)."""
    started = admin.post("/api/feeding/start", json={"robot": robot, "bites": 1})
    assert started.status_code == 201, started.text
    skill = started.json()["skill"]
    assert admin.post("/api/feeding/stop").status_code == 200
    poll_json(admin, "/api/feeding", lambda s: not s["running"])
    return skill


def test_feeding_uses_the_skill_in_the_scoop_role_and_the_old_one_can_be_put_back(
        server: LiveServer) -> None:
    admin = server.admin()
    before = _role(admin, "ur5", "scoop")  # the seeded sample, adopted by its name
    assert before["skill_name"] == "scoop" and before["history"][0]["action"] == "adopt"
    sample_id = before["skill_id"]
    assert admin.get(f"/api/skills/{sample_id}").json()["roles"] == ["scoop"]
    sweep, _ = _ur5_skill(admin, "sweep")
    assert sweep["roles"] == []
    put = admin.put("/api/robots/ur5/roles/scoop", json={"skill_id": sweep["id"]})
    assert put.status_code == 200, put.text
    assert put.json()["skill_id"] == sweep["id"] and put.json()["version"] == 1
    assert [h["skill_id"] for h in put.json()["history"]] == [sweep["id"], sample_id]
    assert _fed_with(admin, "ur5") == f"sweep v1 (skill {sweep['id']}, role scoop)"
    # Renamed, it keeps its role, and feeding goes on using it.
    renamed = admin.patch(f"/api/skills/{sweep['id']}", json={"name": "gentle sweep"})
    assert renamed.status_code == 200 and renamed.json()["roles"] == ["scoop"]
    assert renamed.json()["log"][-1]["action"] == "rename"
    assert _fed_with(admin, "ur5").startswith("gentle sweep v1 ")
    clash = admin.patch(f"/api/skills/{sweep['id']}", json={"name": "scoop"})
    assert clash.status_code == 409 and "already has a skill named 'scoop'" in clash.text
    # A skill in a role is not deleted; put the old one back, and then it is.
    held = admin.delete(f"/api/skills/{sweep['id']}")
    assert held.status_code == 409 and "ur5's scoop skill" in held.json()["detail"]
    back = admin.put("/api/robots/ur5/roles/scoop", json={"skill_id": sample_id})
    assert back.json()["skill_id"] == sample_id
    assert _fed_with(admin, "ur5").startswith(f"scoop v1 (skill {sample_id}, ")
    assert admin.delete(f"/api/skills/{sweep['id']}").status_code == 204
    assert admin.get(f"/api/skills/{sweep['id']}").status_code == 404
    assert sweep["id"] not in {h["skill_id"] for h in _role(admin, "ur5", "scoop")["history"]}


def test_promoting_with_a_role_puts_the_skill_there(server: LiveServer) -> None:
    admin = server.admin()
    skill, sid = _ur5_skill(admin, "sweep promoted")
    assert label(admin, sid, 0, {"success": True}).status_code == 200
    promoted = admin.post(f"/api/sessions/{sid}/promote",
                          json={"skill_id": skill["id"], "role": "scoop"})
    assert promoted.status_code == 200, promoted.text
    assert promoted.json()["roles"] == ["scoop"] and promoted.json()["current_version"] == 2
    now = _role(admin, "ur5", "scoop")
    assert now["skill_id"] == skill["id"] and now["version"] == 2
    assert now["history"][0]["action"] == "promote"


def test_bad_role_requests_are_clear_4xx(server: LiveServer) -> None:
    admin = server.admin()
    skill, _ = _ur5_skill(admin, "sweep for errors")
    unknown = admin.put("/api/robots/ur5/roles/serve", json={"skill_id": skill["id"]})
    assert unknown.status_code == 422
    assert "scoop: feeding" in unknown.text and "pickup: plating" in unknown.text
    other = admin.put("/api/robots/niryo_one/roles/scoop", json={"skill_id": skill["id"]})
    assert other.status_code == 409 and "transfer it first" in other.json()["detail"]
    pickup = admin.put("/api/robots/ur5/roles/pickup", json={"skill_id": skill["id"]})
    assert pickup.status_code == 422 and "niryo_one's pickup" in pickup.text
    roles = admin.get("/api/robots/niryo_one/roles").json()
    assert [r["role"] for r in roles] == ["scoop", "pickup"]
    assert roles[1]["skill_name"] == "pickup"  # the seeded sample plating uses
    missing = admin.put("/api/robots/ur5/roles/scoop", json={"skill_id": 999999})
    assert missing.status_code == 404
    robot = admin.get("/api/robots/nope/roles")
    assert robot.status_code in (404, 422) and "ur5" in robot.text  # names the robots
    bad = admin.post(f"/api/sessions/{1}/promote", json={"skill_id": skill["id"],
                                                         "role": "serve"})
    assert bad.status_code == 422 and "no role 'serve'" in bad.text
    assert admin.delete("/api/skills/999999").status_code == 404
    assert admin.patch(f"/api/skills/{skill['id']}", json={"name": ""}).status_code == 422


def test_a_transferred_skill_takes_its_role_on_the_other_arm_and_feeding_uses_it(
        server: LiveServer, shared_data: Path) -> None:
    """The issue: feeding on niryo_one_v2 kept using "scoop v1" after a transfer,
    because the transfer could not take the name "scoop"."""
    admin = server.admin()
    file = shared_data / "demonstrations/niryo_one/scoop_yogurt.txt"
    demo = admin.post("/api/demonstrations", files={"file": (file.name, file.read_bytes())},
                      data={"format": "text", "robot": "niryo_one", "source": "kinesthetic"}
                      ).json()["id"]
    source = admin.post("/api/skills", json={"name": "scoop", "demonstration_id": demo})
    assert source.status_code == 409  # the sample holds the name: choose another
    source = admin.post("/api/skills", json={"name": "yogurt scoop",
                                             "demonstration_id": demo}).json()
    assert admin.put("/api/robots/niryo_one/roles/scoop",
                     json={"skill_id": source["id"]}).status_code == 200
    moved = admin.post(f"/api/skills/{source['id']}/transfer", json={"robot": "niryo_one_v2"})
    assert moved.status_code == 201, moved.text
    derived = moved.json()
    assert derived["name"] == "yogurt scoop" and derived["roles"] == ["scoop"]
    assert _role(admin, "niryo_one_v2", "scoop")["skill_id"] == derived["id"]
    assert _fed_with(admin, "niryo_one_v2").startswith(
        f"yogurt scoop v1 (skill {derived['id']}, role scoop)")
    again = admin.post(f"/api/skills/{source['id']}/transfer",
                       json={"robot": "niryo_one_v2", "role": "none"})
    assert again.status_code == 201
    assert again.json()["name"] == "yogurt scoop from niryo_one"  # the name was taken
    assert again.json()["roles"] == []
    assert _role(admin, "niryo_one_v2", "scoop")["skill_id"] == derived["id"]
