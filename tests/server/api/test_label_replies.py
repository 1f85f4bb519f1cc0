"""Small label replies: the next proposal's metadata and the URL of its samples, which
never change and are served with an ETag to cache; inline on request."""

from __future__ import annotations

import numpy as np
import orjson
from server_process import label


def _session(server, n: int = 2000) -> int:
    t = np.arange(n) * 0.01
    q = np.column_stack([0.3 * np.sin(t), 0.2 + 0.05 * t, -1.0 + 0.1 * np.cos(t),
                         -0.5 + 0.0 * t, 0.1 * np.cos(2 * t)])
    q[::7, 0] += 0.01  # kinesthetic roughness
    demo = server.admin().post("/api/demonstrations", json={
        "robot": "pepper_left_arm", "times": t.tolist(), "positions": q.tolist(),
        "name": "long"}).json()
    created = server.admin().post("/api/sessions", json={
        "demonstration_id": demo["id"], "delta0": 0.05, "max_iterations": 12,
        "safety_check": "off"})
    assert created.status_code == 201, created.text
    return created.json()["id"]


def test_the_reply_is_small_and_its_samples_are_cached(server) -> None:
    admin = server.admin()
    sid = _session(server)
    for n in range(4):  # a history grows; the reply does not
        reply = label(admin, sid, n, {"success": n % 2 == 0})
        assert reply.status_code == 200, reply.text
        assert len(reply.content) <= 5000, len(reply.content)
        body = reply.json()
        nxt = body["next_proposal"]
        assert nxt["n"] == n + 1 and "positions" not in nxt
        assert body["session"]["history"] == [] and body["session"]["iteration"] == n + 1
    samples = admin.get(nxt["samples_url"])  # rendered with the label, from memory
    assert samples.status_code == 200
    stored = admin.get(nxt["samples_url"].split("?")[0])  # read from the store
    assert stored.content == samples.content and stored.headers["etag"] == samples.headers[
        "etag"]
    assert admin.get(nxt["samples_url"].split("?")[0] + "?v=nothex").status_code == 422
    assert samples.headers["cache-control"] == "public, max-age=31536000, immutable"
    full = admin.get(f"/api/sessions/{sid}/proposals/{nxt['n']}").json()
    assert samples.json()["positions"] == full["positions"]
    assert samples.json()["times"] == full["times"] and len(full["times"]) == 2000
    etag = samples.headers["etag"]
    again = admin.get(nxt["samples_url"], headers={"If-None-Match": etag})
    assert again.status_code == 304 and again.content == b"" and again.headers["etag"] == etag
    other = admin.get(nxt["samples_url"], headers={"If-None-Match": '"stale"'})
    assert other.status_code == 200
    # RFC 9110: a weak tag matches by weak comparison, and * matches any (round two, 9)
    for given in (f"W/{etag}", "*", f'"stale", W/{etag}'):
        assert admin.get(nxt["samples_url"], headers={"If-None-Match": given}
                         ).status_code == 304, given
    # only the URL naming the samples' version is cached for good; the bare one revalidates
    assert stored.headers["cache-control"] == "no-cache"
    wrong = admin.get(nxt["samples_url"].split("?")[0] + "?v=" + "0" * 16)
    assert wrong.status_code == 200 and wrong.headers["cache-control"] == "no-cache"
    earlier = admin.get(f"/api/sessions/{sid}/proposals/0/samples")
    assert earlier.headers["etag"] != etag  # one tag per proposal
    # A replay answers the same small reply.
    replay = label(admin, sid, 3, {"success": False})
    assert replay.json()["replayed"] is True and replay.json()["next_proposal"] == nxt


def test_inline_on_request_and_bad_modes_refused(server) -> None:
    admin = server.admin()
    sid = _session(server, n=200)
    inline = admin.post(f"/api/sessions/{sid}/proposals/0/label",
                        params={"samples": "inline"}, json={"success": True})
    assert inline.status_code == 200, inline.text
    nxt = inline.json()["next_proposal"]
    assert len(nxt["positions"]) == 200 and len(inline.json()["session"]["history"]) == 2
    # Rendered from the arrays; the same as the proposal and the session read back
    # (safety off: neither changes after the label).
    assert nxt == admin.get(f"/api/sessions/{sid}/proposals/1").json()
    assert inline.json()["session"] == admin.get(f"/api/sessions/{sid}").json()
    bad = admin.post(f"/api/sessions/{sid}/proposals/1/label", params={"samples": "all"},
                     json={"success": True})
    assert bad.status_code == 422 and "inline" in bad.text
    assert admin.get(f"/api/sessions/{sid}/proposals/7/samples").status_code == 404
    assert admin.get(f"/api/sessions/{sid}/proposals/1/samples",
                     headers={"If-None-Match": "x" * 300}).status_code == 422


def test_the_cache_answers_as_the_store_does() -> None:
    from forkful.server.api.samples_cache import Samples, SamplesCache

    def samples(count: int) -> Samples:  # ``count`` float64 samples in all, 8 bytes each
        return Samples(["j"], np.arange(1.0), np.arange(count - 1.0).reshape(-1, 1))

    cache = SamplesCache(max_bytes=80)
    first = samples(5)
    cache.put((1, 0, "a"), first)
    cache.put((1, 1, "b"), samples(3))
    assert cache.get((1, 0, "a")) is first  # now the most recently used
    cache.put((1, 2, "c"), samples(3))  # 88 bytes: (1, 1) goes, the least recently used
    assert cache.get((1, 1, "b")) is None and cache.get((1, 0, "a")) is first
    cache.put((2, 0, "d"), samples(11))  # larger than the whole cache: not kept
    assert cache.get((2, 0, "d")) is None and len(cache) == 2
    assert orjson.loads(first.json()) == {"joint_names": ["j"], "times": [0.0],
                                          "positions": [[0.0], [1.0], [2.0], [3.0]]}
