"""Perception endpoints on the real server."""

from __future__ import annotations

import cv2
import numpy as np


def _png(image: np.ndarray) -> bytes:
    ok, data = cv2.imencode(".png", image)
    assert ok
    return data.tobytes()


def test_detect_finds_a_disc(server) -> None:
    scene = np.full((120, 160, 3), (170, 60, 20), np.uint8)
    cv2.circle(scene, (50, 60), 18, (40, 40, 200), -1)
    files = [("image", ("scene.png", _png(scene))),
             ("sample_tomato", ("t.png", _png(np.full((4, 4, 3), (40, 40, 200), np.uint8)))),
             ("background", ("b.png", _png(np.full((4, 4, 3), (170, 60, 20), np.uint8))))]
    r = server.admin().post("/api/perception/detect", files=files)
    assert r.status_code == 200, r.text
    target = r.json()["targets"]["tomato"]
    assert abs(target["center"][0] - 50) < 1 and abs(target["center"][1] - 60) < 1
    roi = server.admin().post("/api/perception/detect", files=files,
                              data={"roi": "100,0;159,0;159,119;100,119"})
    assert roi.json()["instances"] == []
    assert server.client().post("/api/perception/detect", files=files).status_code == 401
    bad = server.admin().post("/api/perception/detect",
                              files=[("image", ("x.png", b"not an image")), files[1], files[2]])
    assert bad.status_code == 422 and "not an image" in bad.json()["detail"]
    none = server.admin().post("/api/perception/detect", files=[files[0], files[2]])
    assert none.status_code == 422 and "sample_<class>" in none.json()["detail"]


def test_locate_pixels_on_the_table(server) -> None:
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
    T[2, 3] = 0.5
    body = {"camera": {"K": [[500, 0, 319.5], [0, 500, 239.5], [0, 0, 1]], "width": 640,
                       "height": 480},
            "T_world_camera": T.tolist(), "pixels": [[319.5, 239.5], [419.5, 239.5]],
            "height": 0.03}
    r = server.admin().post("/api/perception/locate", json=body)
    assert r.status_code == 200, r.text
    (a, b) = r.json()["points"]
    np.testing.assert_allclose(a, [0, 0, 0.03], atol=1e-9)
    np.testing.assert_allclose(b, [100 / 500 * 0.47, 0, 0.03], atol=1e-9)
    sky = np.eye(4)
    sky[2, 3] = 0.5  # half a metre up, looking at the ceiling
    up = {**body, "T_world_camera": sky.tolist()}
    assert server.admin().post("/api/perception/locate", json=up).status_code == 422
