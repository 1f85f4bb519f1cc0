"""The perception commands, run as a user would."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from forkful.perception.registration import facing_points, make_head_model
from forkful.perception.spoon_images import spoon_image

FORKFUL = Path(sys.executable).with_name("forkful")


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(FORKFUL), *args], capture_output=True, text=True, timeout=120)


def test_spoon_command(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    empties = []
    for i in range(3):
        empties.append(str(tmp_path / f"empty{i}.png"))
        cv2.imwrite(empties[-1], spoon_image(rng)[0])
    full = str(tmp_path / "full.png")
    cv2.imwrite(full, spoon_image(rng, "peanut", 25)[0])
    out = _run("spoon", full, empties[0], "--empty", *empties, "--threshold", "0.05", "--json")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)["images"]
    assert rows[0]["enough"] is True and rows[1]["enough"] is False


def test_proxy_classes_command(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    names = ["cup", "bottle", "toothbrush"]

    def obs(col: int, level: float) -> list[list[float]]:
        x = rng.uniform(0, 0.1, (12, 3))
        x[:, col] = rng.normal(level, 0.03, 12)
        return x.tolist()

    spec = {"class_names": names, "objects": {"mug": obs(0, 0.8), "marker": obs(2, 0.4)},
            "detections": [[0.05, 0.05, 0.42]]}
    (tmp_path / "o.json").write_text(json.dumps(spec))
    out = _run("proxy-classes", str(tmp_path / "o.json"))
    assert out.returncode == 0, out.stderr
    assert "marker" in out.stdout and "toothbrush" in out.stdout
    assert "detection 0: marker" in out.stdout
    (tmp_path / "bad.json").write_text("{}")
    bad = _run("proxy-classes", str(tmp_path / "bad.json"))
    assert bad.returncode == 2 and "class_names" in bad.stderr


def test_mouth_command(tmp_path: Path) -> None:
    model = make_head_model(60)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", np.pi).as_matrix()
    T[:3, 3] = [0.6, 0.0, 0.35]
    seen = facing_points(model, T, np.array([0.0, 0.0, 0.35]))
    np.save(tmp_path / "cloud.npy", seen)
    out = _run("mouth", str(tmp_path / "cloud.npy"), "--guess", "0.63", "0.02", "0.33", "3.3",
               "--viewpoint", "0", "0", "0.35", "--json")
    assert out.returncode == 0, out.stderr
    truth = T[:3, :3] @ model.mouth + T[:3, 3]
    assert np.linalg.norm(np.array(json.loads(out.stdout)["mouth"]) - truth) < 0.01
