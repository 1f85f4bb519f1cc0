"""``forkful skill ...`` run as a user would, on a store with the seeded sample."""

from __future__ import annotations

import json
from pathlib import Path

from server_process import run_cli as _run

from forkful.server.bootstrap import bootstrap, open_database
from forkful.server.config import Settings


def _store(tmp_path: Path) -> str:
    settings = Settings(data_dir=tmp_path / "data")
    bootstrap(open_database(settings), settings)
    return str(tmp_path / "data")


def _json(out) -> dict:
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_teach_promote_show_feed_and_roll_back_from_the_command_line(tmp_path: Path) -> None:
    data = _store(tmp_path)
    skills = _json(_run("skill", "list", "--robot", "pepper_left_arm", "--json",
                        "--data-dir", data, cwd=tmp_path))
    (scoop,) = skills
    assert scoop["name"] == "scoop" and scoop["current"]["origin"] == "sample"
    taught = _json(_run("skill", "teach", "--demonstration", "1", "--skill", str(scoop["id"]),
                        "--iterations", "5", "--promote", "--json", "--data-dir", data,
                        cwd=tmp_path))
    assert taught["skill"] == scoop["id"] and taught["version"] == 2
    assert taught["best_roughness"] < taught["demo_roughness"]
    shown = _run("skill", "show", str(scoop["id"]), "--data-dir", data, cwd=tmp_path)
    assert shown.returncode == 0 and "2* proposal" in shown.stdout, shown.stdout
    fed = _json(_run("skill", "feed", "--robot", "pepper_left_arm", "--bites", "2", "--json",
                     "--data-dir", data, cwd=tmp_path))
    assert fed["state"] == "done" and fed["grams_fed"] > 3.0
    assert {s["skill"] for s in fed["scoops"]} == {f"scoop v2 (skill {scoop['id']}, role scoop)"}
    back = _json(_run("skill", "rollback", str(scoop["id"]), "--json", "--data-dir", data,
                      cwd=tmp_path))
    assert back["current_version"] == 1
    bad = _run("skill", "promote", "--session", "99", "--data-dir", data, cwd=tmp_path)
    assert bad.returncode == 2 and "no teaching session 99" in bad.stderr


def test_roles_rename_and_delete_from_the_command_line(tmp_path: Path) -> None:
    data = _store(tmp_path)

    def run(*args: str):
        return _run("skill", *args, "--data-dir", data, cwd=tmp_path)

    (sample,) = _json(run("list", "--robot", "pepper_left_arm", "--json"))
    made = _json(run("create", "--name", "wave", "--demonstration", "1", "--json"))
    (role,) = _json(run("assign", str(made["id"]), "scoop", "--json"))
    assert role["skill_id"] == made["id"] and role["history"][1]["skill_id"] == sample["id"]
    shown = run("roles", "pepper_left_arm")
    assert f"scoop   skill {made['id']} 'wave' v1; before: {sample['id']} (adopt)" in shown.stdout
    assert _json(run("rename", str(made["id"]), "gentle wave", "--json"))["roles"] == ["scoop"]
    held = run("delete", str(made["id"]))
    assert held.returncode == 2 and "pepper_left_arm's scoop skill" in held.stderr
    assert run("assign", str(sample["id"]), "scoop").returncode == 0
    gone = run("delete", str(made["id"]))
    assert gone.returncode == 0 and "'gentle wave') deleted" in gone.stdout
    bad = run("assign", str(sample["id"]), "serve")
    assert bad.returncode == 2 and "no role 'serve'" in bad.stderr
