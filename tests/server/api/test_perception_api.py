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


def test_detect_never_targets_a_blob_many_times_the_other_items(server) -> None:
    """Three discs and a board-sized slab of the same colour: the slab is rejected."""
    scene = np.full((200, 300, 3), (170, 60, 20), np.uint8)
    for x in (40, 90, 140):
        cv2.circle(scene, (x, 40), 15, (40, 40, 200), -1)
    cv2.rectangle(scene, (20, 90), (280, 190), (40, 40, 200), -1)  # 26,000 px
    files = [("image", ("scene.png", _png(scene))),
             ("sample_tomato", ("t.png", _png(np.full((4, 4, 3), (40, 40, 200), np.uint8)))),
             ("background", ("b.png", _png(np.full((4, 4, 3), (170, 60, 20), np.uint8))))]
    body = server.admin().post("/api/perception/detect", files=files).json()
    assert len(body["instances"]) == 3 and body["targets"]["tomato"]["area"] < 1000
    (slab,) = body["rejected"]
    assert slab["area"] > 20_000 and "not a food item" in slab["why"]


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


def test_mouth_endpoint(server) -> None:
    from scipy.spatial.transform import Rotation

    from forkful.perception.registration import facing_points, make_head_model

    model = make_head_model(60)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", np.pi).as_matrix()
    T[:3, 3] = [0.6, 0.0, 0.35]
    seen = facing_points(model, T, np.array([0.0, 0.0, 0.35]))
    guess = T.copy()
    guess[:3, 3] += [0.03, 0.02, -0.02]
    r = server.admin().post("/api/perception/mouth", json={
        "points": seen.tolist(), "guess": guess.tolist(), "viewpoint": [0, 0, 0.35]})
    assert r.status_code == 200, r.text
    truth = T[:3, :3] @ model.mouth + T[:3, 3]
    assert np.linalg.norm(np.array(r.json()["mouth"]) - truth) < 0.01
    few = server.admin().post("/api/perception/mouth", json={
        "points": [[0, 0, 0]] * 10, "guess": guess.tolist(), "viewpoint": [0, 0, 0]})
    assert few.status_code == 422


def test_proxy_classes_endpoint(server) -> None:
    rng = np.random.default_rng(0)
    names = ["cup", "bottle", "toothbrush", "remote"]

    def obs(strong: dict[str, float]) -> list[list[float]]:
        x = rng.uniform(0, 0.1, (20, 4))
        for k, v in strong.items():
            x[:, names.index(k)] = rng.normal(v, 0.04, 20)
        return x.tolist()

    body = {"class_names": names,
            "objects": {"mug": obs({"cup": 0.8}), "marker": obs({"toothbrush": 0.4}),
                        "can": obs({"bottle": 0.5, "cup": 0.5}), "bottle": obs({"bottle": 0.8})},
            "detections": [[0.5, 0.5, 0.05, 0.05]]}
    r = server.admin().post("/api/perception/proxy-classes", json=body)
    assert r.status_code == 200, r.text
    data = r.json()
    assert data["signatures"]["marker"]["classes"] == ["toothbrush"]
    assert sorted(data["signatures"]["can"]["classes"]) == ["bottle", "cup"]
    assert data["identified"][0]["object"] == "can"


def test_spoon_endpoint(server) -> None:
    from forkful.perception.spoon_images import spoon_image

    rng = np.random.default_rng(0)
    empty = [("empty", (f"e{i}.png", _png(spoon_image(rng)[0]))) for i in range(3)]
    full = ("image", ("full.png", _png(spoon_image(rng, "rice", 30)[0])))
    r = server.admin().post("/api/perception/spoon", files=[*empty, full],
                            data={"threshold": "0.05"})
    assert r.status_code == 200, r.text
    assert r.json()["score"] > 0.05 and r.json()["enough"] is True
    bare = ("image", ("bare.png", _png(spoon_image(rng)[0])))
    r = server.admin().post("/api/perception/spoon", files=[*empty, bare])
    assert r.json()["score"] < 0.01 and r.json()["enough"] is None
    assert server.admin().post("/api/perception/spoon", files=[bare]).status_code == 422


def test_a_request_is_bounded_in_pixels_before_anything_is_decoded(server) -> None:
    """Security round two, finding 4: the images of one request together stay within
    max_request_pixels (30 Mpx), read from their headers, so a request of many images
    that are each within the per-image limit is a 413 before any is decoded; and
    perception is admin-only, as docs/security.md says (finding 4, its last sentence)."""
    big = _png(np.full((4000, 4000, 3), 128, np.uint8))  # 16 Mpx each, under 25 Mpx
    tiny = _png(np.full((4, 4, 3), 90, np.uint8))
    files = [("image", ("a.png", big)), ("sample_grey", ("b.png", big)),
             ("background", ("c.png", tiny))]
    admin = server.admin()
    refused = admin.post("/api/perception/detect", files=files)
    assert refused.status_code == 413, refused.text
    assert "more than 30000000 pixels" in refused.json()["detail"]
    sid = min(s["id"] for s in server.client().get("/api/sessions").json())
    labeler = server.client(admin.post(f"/api/sessions/{sid}/share").json()["token"])
    assert labeler.post("/api/perception/detect", files=files).status_code == 403
    too_many = [("image", ("a.png", tiny))] + [("background", (f"{k}.png", tiny))
                                                for k in range(70)]
    many = admin.post("/api/perception/detect", files=too_many)
    assert many.status_code == 422 and "at most 64" in many.json()["detail"]
