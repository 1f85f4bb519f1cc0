"""The thesis's real recordings through the whole teaching loop, over the API.

Each joint recording is uploaded as it is; each pose recording becomes joints of the
robot it was recorded on, through the transfer pipeline (replayed where it was
recorded). A session starts; its first proposal must pass the simulation check, or
fail for a reason that is true of the real motion (a speed the recording itself
exceeds), never for a collision the real arm cannot have made. Then it is labelled and
the next proposal comes. Skips cleanly without ``../shared``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from server_process import LiveServer, label, poll_json

from forkful.robots.models.registry import load_robot

SHARED = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "demonstrations"
RESULTS = Path(__file__).resolve().parents[3] / "artifacts" / "real-recordings.jsonl"

JOINTS = [("niryo_one/scoop_yogurt.txt", "niryo_one"),
          ("niryo_one/deposit_yogurt.txt", "niryo_one"),
          ("niryo_one/wash_spoon.txt", "niryo_one")]
POSES = [("niryo_one/scoop_yogurt_poses.txt", "niryo_one", None),
         ("niryo_one/deposit_yogurt_poses.txt", "niryo_one", None),
         ("niryo_one/wash_spoon_poses.txt", "niryo_one", None),
         ("niryo_one/draw_circle.txt", "niryo_one", None),
         ("niryo_one/short_fork_stab.txt", "niryo_one", None),
         ("niryo_one/acquire_tomato.txt", "niryo_one", 0),
         ("niryo_one/acquire_tomato.txt", "niryo_one", 1),
         ("niryo_one/deposit_tomato.txt", "niryo_one", 0),
         ("niryo_one/deposit_tomato.txt", "niryo_one", 1),
         ("ur5/ur5_translated_pose_data.txt", "ur5", None)]


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    if not SHARED.is_dir():
        pytest.skip(f"shared data not present at {SHARED} (a fresh clone has none)")
    server = LiveServer(tmp_path_factory.mktemp("real")).start()
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text("")
    yield server
    server.stop()


def _true_of_the_motion(robot: str, times: np.ndarray, q: np.ndarray, kind: str) -> bool:
    """Whether the demonstration itself breaks the limit the proposal was failed for."""
    model = load_robot(robot)
    v = np.diff(q, axis=0) / np.diff(times)[:, None]
    if kind == "velocity":
        return bool(np.any(np.abs(v) > model.velocity_limits))
    if kind == "acceleration":
        a = np.diff(v, axis=0) / np.diff(times)[1:, None]
        return bool(np.any(np.abs(a) > model.acceleration_limits))
    return False


def _teach(live: LiveServer, demo: dict, file: str) -> None:
    admin = live.admin()
    assert demo["time_origin"] > 1e9 and demo["duration"] < 100, demo  # rebased to 0
    full = admin.get(f"/api/demonstrations/{demo['id']}").json()
    assert full["times"][0] == 0.0
    created = admin.post("/api/sessions", json={"demonstration_id": demo["id"],
                                                "delta0": 0.05, "name": file})
    assert created.status_code == 201, created.text
    sid = created.json()["id"]
    first = poll_json(admin, f"/api/sessions/{sid}/proposals/0",
                      lambda p: p["safety"] != "checking")
    session = admin.get(f"/api/sessions/{sid}").json()
    assert "hits" not in first["safety_reason"], first["safety_reason"]  # no false collision
    if first["safety"] == "unsafe":
        kind = "velocity" if "rad/s " in first["safety_reason"] + " " else "acceleration"
        kind = "acceleration" if "rad/s²" in first["safety_reason"] else kind
        assert _true_of_the_motion(demo["robot"], np.array(full["times"]),
                                   np.array(full["positions"]), kind), first["safety_reason"]
    else:
        assert first["safety"] == "safe", first
    demo_rough = session["demo_roughness"]
    # In auto mode an unsafe proposal is failed by the check itself; answer a safe one.
    session = poll_json(admin, f"/api/sessions/{sid}", lambda s: s["state"] == "done" or (
        s["current_proposal"]["safety"] == "safe"))
    assert session["state"] == "active", session["history"]
    n = session["current_proposal"]["n"]
    answered = label(admin, sid, n, {"success": True})
    assert answered.status_code == 200, answered.text
    nxt = answered.json()["next_proposal"]
    assert nxt is not None and nxt["n"] == n + 1
    with RESULTS.open("a") as out:
        out.write(json.dumps({"file": file, "robot": demo["robot"], "n": demo["n"],
                              "model_note": session["model_note"], "first": first["safety"],
                              "first_reason": first["safety_reason"],
                              "roughness_ratio": first["roughness"] / demo_rough}) + "\n")


@pytest.mark.parametrize(("file", "robot"), JOINTS)
def test_a_joint_recording_is_taught(live: LiveServer, file: str, robot: str) -> None:
    r = live.admin().post("/api/demonstrations", files={"file": (
        Path(file).name, (SHARED / file).read_bytes())},
        data={"format": "text", "robot": robot, "source": "kinesthetic"})
    assert r.status_code == 201, r.text
    _teach(live, r.json(), file)


@pytest.mark.parametrize(("file", "robot", "arm"), POSES)
def test_a_pose_recording_is_taught_on_its_robot(live: LiveServer, file: str, robot: str,
                                                 arm: int | None) -> None:
    # Motions the arms made: the Niryo's moved by hand; the UR5 file is the pickup the
    # thesis's UR5 replayed (its fork goes 4 cm below the base's plane: that table stood
    # lower than the simulated one, which the session then says once).
    data = {"format": "text", "robot": robot, "kind": "pose", "source": "kinesthetic"}
    if robot == "ur5":  # the chapter-5 pickup: its fork's tip, not a spoon's
        data["utensil"] = "fork"
    if arm is not None:
        data["arm"] = str(arm)
    r = live.admin().post("/api/demonstrations", files={"file": (
        Path(file).name, (SHARED / file).read_bytes())}, data=data)
    assert r.status_code == 201, r.text
    _teach(live, r.json(), f"{file}" + ("" if arm is None else f" arm {arm}"))


def test_the_sample_data_is_taught(live: LiveServer) -> None:
    admin = live.admin()
    seeded = admin.get("/api/sessions").json()[-1]
    first = poll_json(admin, f"/api/sessions/{seeded['id']}/proposals/0",
                      lambda p: p["safety"] != "checking")
    assert first["safety"] == "safe", first["safety_reason"]
    answered = label(admin, seeded["id"], 0, {"success": True})
    assert answered.status_code == 200 and answered.json()["next_proposal"]["n"] == 1


def test_two_arm_files_need_the_arm_and_bad_uploads_say_why(live: LiveServer) -> None:
    admin = live.admin()
    two = (SHARED / "niryo_one/acquire_tomato.txt").read_bytes()
    r = admin.post("/api/demonstrations", files={"file": ("a.txt", two)},
                   data={"format": "text", "robot": "niryo_one", "kind": "pose"})
    assert r.status_code == 422 and "arm=0 or arm=1" in r.json()["detail"]
    r = admin.post("/api/demonstrations", files={"file": ("a.txt", two)},
                   data={"format": "text", "robot": "niryo_one", "kind": "pose", "arm": "2"})
    assert r.status_code == 422 and "choose arm in 0..1" in r.json()["detail"]
    scoop = (SHARED / "niryo_one/scoop_yogurt.txt").read_text().splitlines()
    row = scoop[5].split(",")
    row[3] = "99"
    scoop[5] = ",".join(row)
    r = admin.post("/api/demonstrations", files={"file": ("bad.txt", "\n".join(scoop))},
                   data={"format": "text", "robot": "niryo_one"})
    assert r.status_code == 422
    assert "joint_3 is 99 rad at sample 5" in r.json()["detail"]
    assert "range [-1.401, 0.9948]" in r.json()["detail"]
    backwards = "\n".join(["0,0,0,0,0,0,0", "1,0,0,0,0,0,0", "0.5,0,0,0,0,0,0",
                           "2,0,0,0,0,0,0"])
    r = admin.post("/api/demonstrations", files={"file": ("b.txt", backwards)},
                   data={"format": "text", "robot": "niryo_one"})
    assert r.status_code == 422 and "np.float64" not in r.json()["detail"]
    assert "times[2] = 0.5 follows times[1] = 1" in r.json()["detail"]
    sid = admin.get("/api/sessions").json()[-1]["id"]
    r = admin.post(f"/api/sessions/{sid}/proposals/0/label", json={"success": "yes"})
    assert r.status_code == 422


@pytest.mark.parametrize(("file", "robot"), JOINTS)
def test_a_real_recording_sent_without_its_origin_says_why_everything_fails(
        live: LiveServer, file: str, robot: str) -> None:
    """Issue 30, finding 4: uploaded without ``source`` (the default, upload), a real
    recording gave a session whose every proposal failed, and nothing hinted why. The
    upload's reply says whether the demonstration itself passes the check; when it does
    not, so does the session, once, with what to do."""
    admin = live.admin()
    r = admin.post("/api/demonstrations", files={"file": (
        Path(file).name, (SHARED / file).read_bytes())},
        data={"format": "text", "robot": robot})
    assert r.status_code == 201, r.text
    own = r.json()["own_check"]
    sid = admin.post("/api/sessions", json={"demonstration_id": r.json()["id"]}).json()["id"]
    poll_json(admin, f"/api/sessions/{sid}/proposals/0", lambda p: p["safety"] != "checking")
    note = admin.get(f"/api/sessions/{sid}").json()["model_note"]
    if own["safe"]:
        assert own["advice"] == "" and "demonstration itself" not in note
        return
    assert "upload it with source=kinesthetic" in own["advice"]
    assert own["reason"] and own["reason"] in own["advice"]
    assert note.startswith("the demonstration itself fails the simulation check: ")
    assert "source=kinesthetic" in note
    kinesthetic = admin.post("/api/demonstrations", files={"file": (
        Path(file).name, (SHARED / file).read_bytes())},
        data={"format": "text", "robot": robot, "source": "kinesthetic"}).json()
    assert kinesthetic["own_check"] is None  # what the arm did is not held against it


def _folded_scoop_poses(fold_to: float = -1.25) -> bytes:
    """The real scoop's spoon poses, with the elbow folded (joint_3 to ``fold_to`` rad
    and back over 5 s): where the model's hulls touch themselves, as the held-out
    ``scoop_cheerios_poses.txt`` did ("1 self_collision") though the arm performed it."""
    from forkful.robots.models.registry import skill_robot
    from forkful.robots.transforms import matrix_to_pose
    from forkful.teaching.formats.trajectory_io import dump_trajectory, load_trajectory
    from forkful.teaching.pose_trajectory import PoseTrajectory

    joints = load_trajectory(SHARED / "niryo_one/scoop_yogurt.txt", robot="niryo_one")
    q = joints.positions.copy()
    window = np.zeros(len(q))
    window[15:66] = (1 - np.cos(np.linspace(0.0, 2 * np.pi, 51))) / 2
    q[:, 2] += window * (fold_to - q[:, 2])
    spoon = skill_robot("niryo_one")
    position, quaternion = matrix_to_pose(np.array([spoon.fk(row) for row in q]))
    poses = PoseTrajectory(times=joints.times, positions=position, quaternions=quaternion,
                           robot="niryo_one", name="folded scoop")
    return dump_trajectory(poses, "text").encode()


def test_a_kinesthetic_pose_recording_is_held_to_what_the_arm_did(live: LiveServer) -> None:
    """A pose recording the arm made is treated as its joint recording would be: no
    refusal for a contact the model invents, a model note, proposals allowed it."""
    admin = live.admin()
    data = {"format": "text", "robot": "niryo_one", "kind": "pose"}
    files = {"file": ("folded_poses.txt", _folded_scoop_poses())}
    refused = admin.post("/api/demonstrations", files=files, data=data)  # source=upload
    assert refused.status_code == 422
    assert "self_collision" in refused.json()["detail"]
    assert "source=kinesthetic" in refused.json()["detail"]  # says what would do
    taken = admin.post("/api/demonstrations", files=files,
                       data={**data, "source": "kinesthetic"})
    assert taken.status_code == 201, taken.text
    demo = taken.json()
    created = admin.post("/api/sessions", json={"demonstration_id": demo["id"],
                                                "delta0": 0.05})
    assert created.status_code == 201, created.text
    sid = created.json()["id"]
    first = poll_json(admin, f"/api/sessions/{sid}/proposals/0",
                      lambda p: p["safety"] != "checking")
    session = admin.get(f"/api/sessions/{sid}").json()
    assert "the demonstration itself touches" in session["model_note"]
    assert "hits" not in first["safety_reason"], first["safety_reason"]


HUMAN = SHARED / "human_fork" / "subject11_potato_salad_1.csv"


def test_a_persons_fork_recording_becomes_a_session_on_the_ur5(live: LiveServer) -> None:
    """Detected from its header (format=csv) or named (format=human_fork): placed at the
    UR5's plate, slowed for its limits, and a session whose first proposal passes."""
    admin = live.admin()
    for fmt in ("csv", "human_fork"):
        up = admin.post("/api/demonstrations", files={"file": (HUMAN.name, HUMAN.read_bytes())},
                        data={"format": fmt, "robot": "ur5", "start": "1.0", "end": "3.2"})
        assert up.status_code == 201, up.text
        demo = up.json()
        assert demo["robot"] == "ur5" and demo["source"] == "upload"
        assert "at food (0.45, 0.25) m" in demo["placed"] and "ur5's plate" in demo["placed"]
        assert "slower than the person" in demo["placed"]
        assert demo["own_check"]["safe"], demo["own_check"]
    created = admin.post("/api/sessions", json={"demonstration_id": demo["id"],
                                                "delta0": 0.05})
    assert created.status_code == 201, created.text
    first = poll_json(admin, f"/api/sessions/{created.json()['id']}/proposals/0",
                      lambda p: p["safety"] != "checking")
    assert first["safety"] == "safe", first["safety_reason"]


def test_a_persons_fork_recording_on_the_niryo_says_why_not(live: LiveServer) -> None:
    r = live.admin().post("/api/demonstrations", files={"file": (HUMAN.name, HUMAN.read_bytes())},
                          data={"format": "human_fork", "robot": "niryo_one", "start": "1.0",
                                "end": "3.2"})
    assert r.status_code == 422
    assert "cannot be followed by niryo_one at food (0.22, 0.14) m: " in r.json()["detail"]


@pytest.mark.parametrize(("extra", "says"), [
    ({"kind": "joint"}, "kind is pose"),
    ({"source": "kinesthetic"}, "a person's fork"),
    ({"arm": "0"}, "'arm' field"),
    ({"topic": "/x"}, "format=bag only"),
    ({}, "'robot' field")])
def test_an_option_that_does_not_apply_to_a_fork_file_is_a_422(
        live: LiveServer, extra: dict, says: str) -> None:
    data = {"format": "human_fork", **({"robot": "ur5"} if extra else {}), **extra}
    r = live.admin().post("/api/demonstrations", files={"file": (HUMAN.name, HUMAN.read_bytes())},
                          data=data)
    assert r.status_code == 422 and says in r.json()["detail"], r.text


def test_a_forks_recording_too_long_to_place_is_a_422(live: LiveServer) -> None:
    """Two samples a billion seconds apart would be 10^10 samples once resampled."""
    csv = (b"Time(s),P_x(m),P_y(m),P_z(m),O_x(rad),O_y(rad),O_z(rad)\n"
           + b"".join(f"{t},0.2,0.0,0.3,0,0,0\n".encode() for t in (0, 1, 2, 1e9)))
    r = live.admin().post("/api/demonstrations", files={"file": ("long.csv", csv)},
                          data={"format": "csv", "robot": "ur5"})
    assert r.status_code == 422 and "at most 120 s" in r.json()["detail"], r.text


def test_kind_pose_on_a_joint_csv_is_a_422_not_ignored(live: LiveServer) -> None:
    csv = b"t,joint_1,joint_2,joint_3,joint_4,joint_5,joint_6\n" + b"".join(
        f"{k / 10},0,0,0,0,0,0\n".encode() for k in range(5))
    r = live.admin().post("/api/demonstrations", files={"file": ("j.csv", csv)},
                          data={"format": "csv", "robot": "niryo_one", "kind": "pose"})
    assert r.status_code == 422 and "holds joint columns" in r.json()["detail"]
    cut = live.admin().post("/api/demonstrations", files={"file": ("j.csv", csv)},
                            data={"format": "csv", "robot": "niryo_one", "start": "1"})
    assert cut.status_code == 422 and "taken whole" in cut.json()["detail"]
