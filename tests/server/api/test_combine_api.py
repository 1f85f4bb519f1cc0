"""Several demonstrations made one reference through the REST API, and a session on it."""

from __future__ import annotations

import numpy as np

from forkful.teaching.worlds.synthetic import kinesthetic_demo


def _upload(admin, seed: int, warp: float = 1.0, n: int = 300) -> int:
    demo = kinesthetic_demo(n=n, dof=6, seed=0, robot="niryo_one", amplitude=0.3)
    s = np.linspace(0, 1, demo.n) ** warp
    rng = np.random.default_rng(seed)
    q = np.array([np.interp(s * (demo.n - 1), np.arange(demo.n), col)
                  for col in demo.positions.T]).T + rng.normal(0, 0.003, demo.positions.shape)
    r = admin.post("/api/demonstrations", json={
        "robot": "niryo_one", "times": demo.times.tolist(), "positions": q.tolist(),
        "name": f"person {seed}", "source": "kinesthetic"})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def test_combine_then_teach_on_the_reference(server) -> None:
    admin = server.admin()
    ids = [_upload(admin, k, warp=1.0 + 0.15 * k) for k in range(3)]
    other = admin.post("/api/demonstrations", json={  # a different motion altogether
        "robot": "niryo_one", "times": (np.arange(300) / 20.0).tolist(),
        "positions": np.column_stack([np.linspace(0, -0.6, 300)] * 6).tolist(),
        "name": "something else"}).json()["id"]
    r = admin.post("/api/demonstrations/combine",
                   json={"demonstration_ids": [*ids, other], "name": "scoop, 3 people"})
    assert r.status_code == 201, r.text
    combined = r.json()
    assert combined["source"] == "combined" and combined["name"] == "scoop, 3 people"
    info = combined["combination"]
    assert info["members"] == ids and [f["id"] for f in info["flagged"]] == [other]
    assert "weights" not in info and len(combined["spread"]) == combined["n"]
    listed = {d["id"]: d for d in admin.get("/api/demonstrations").json()}
    assert listed[combined["id"]]["combination"]["members"] == ids
    session = admin.post("/api/sessions", json={"demonstration_id": combined["id"],
                                                "delta0": 0.01})
    assert session.status_code == 201, session.text
    first = admin.get(f"/api/sessions/{session.json()['id']}/proposals/0").json()
    assert first["delta"] == 0.01 and len(first["positions"]) == combined["n"]


def test_bad_combinations_are_clear(server) -> None:
    admin = server.admin()
    one = _upload(admin, 7)
    for body, code in (({"demonstration_ids": [one]}, 422),
                       ({"demonstration_ids": [one, one]}, 409),
                       ({"demonstration_ids": [one, 999_999]}, 404),
                       ({"demonstration_ids": [one, "2"]}, 422),
                       ({"demonstration_ids": list(range(1, 30))}, 422)):
        r = admin.post("/api/demonstrations/combine", json=body)
        assert r.status_code == code, (body, r.text)
    assert server.client().post("/api/demonstrations/combine",
                                json={"demonstration_ids": [one, one]}).status_code == 401
    pepper = admin.post("/api/demonstrations", json={
        "robot": "pepper_left_arm", "times": (np.arange(50) / 20.0).tolist(),
        "positions": [[1.2, 0.3, -1.2, -0.6, 0.0]] * 50}).json()["id"]
    mixed = admin.post("/api/demonstrations/combine", json={"demonstration_ids": [one, pepper]})
    assert mixed.status_code == 422 and "one task on one robot" in mixed.json()["detail"]
