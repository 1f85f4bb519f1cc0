"""Finding 2: STOP gets through a flood of bad tokens and a decompression bomb; the
limiter never locks out good tokens and believes X-Forwarded-For only from proxies."""

from __future__ import annotations

import io
import statistics
import struct
import threading
import time
import zlib
from pathlib import Path

import httpx
import numpy as np
from PIL import Image
from server_process import LiveServer, poll_json, ur5_wave_session

BOMB_SIDE = 20000  # [px] 400 megapixels declared, a few hundred KB on the wire


def png_bomb(side: int = BOMB_SIDE) -> bytes:
    """A valid grey PNG of side × side black pixels: tiny compressed, huge decoded."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    packer = zlib.compressobj(9)
    row = b"\x00" * (side + 1)  # filter byte + pixels
    idat = b"".join(packer.compress(row) for _ in range(side)) + packer.flush()
    header = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", idat)
            + chunk(b"IEND", b""))


def _small_png() -> bytes:
    out = io.BytesIO()
    Image.fromarray(np.full((4, 4, 3), 200, np.uint8)).save(out, "PNG")
    return out.getvalue()


def _peak_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmHWM")


def test_stop_answers_during_a_flood_and_an_image_bomb(tmp_path: Path, artifacts: Path) -> None:
    live = LiveServer(tmp_path / "data", env={"FORKFUL_AUTH_FAILURES_PER_MINUTE": "5"}).start()
    try:
        admin = live.admin()
        sid = ur5_wave_session(admin, 30.0, wait_for_check=True)
        labeler = live.client(admin.post(f"/api/sessions/{sid}/share").json()["token"])
        assert admin.post("/api/robots/ur5/connect", json={"type": "sim"}).status_code == 201
        assert admin.post(f"/api/sessions/{sid}/proposals/0/execute",
                          json={"confirm": True}).status_code == 202
        bomb, small = png_bomb(), _small_png()
        assert len(bomb) < 1_000_000
        done = threading.Event()
        codes: dict[str, list[int]] = {"bad_token": [], "bomb": []}

        def flood_tokens() -> None:
            with live.client("fk_wrong") as c:
                while not done.is_set():
                    codes["bad_token"].append(c.post("/api/sessions", json={}).status_code)

        def flood_bombs() -> None:
            with live.admin() as c:
                while not done.is_set():
                    for path, files in (
                            ("/api/perception/spoon", [("empty", small), ("image", bomb)]),
                            ("/api/perception/detect", [("image", bomb), ("sample_t", small),
                                                        ("background", small)])):
                        r = c.post(path, files=[(k, ("x.png", v, "image/png"))
                                                for k, v in files])
                        codes["bomb"].append(r.status_code)

        threads = [threading.Thread(target=flood_tokens) for _ in range(4)]
        threads += [threading.Thread(target=flood_bombs) for _ in range(2)]
        for t in threads:
            t.start()
        try:
            time.sleep(1.0)  # let the flood build up
            latencies, server_ms = [], []
            for i in range(10):
                client = labeler if i % 2 else admin  # valid tokens from the flooded address
                start = time.perf_counter()
                r = client.post("/api/stop", json={"emergency": False})
                latencies.append((time.perf_counter() - start) * 1e3)
                assert r.status_code == 200, r.text
                server_ms.append(float(r.headers["server-timing"].split("dur=")[1]))
            share = admin.post(f"/api/sessions/{sid}/share")  # a good token is never locked out
            assert share.status_code == 201, share.text
        finally:
            done.set()
            for t in threads:
                t.join(60)
        motion = admin.get("/api/robots/ur5").json()["driver"]["motion"]
        assert motion["state"] == "stopped" and "STOP button" in motion["reason"]
        assert set(codes["bomb"]) == {413}, set(codes["bomb"])
        assert 429 in codes["bad_token"] and set(codes["bad_token"]) <= {401, 429}
        peak = _peak_rss_mb(live.proc.pid)  # type: ignore[union-attr]
        report = (f"STOP under flood: client median {statistics.median(latencies):.1f} ms, "
                  f"max {max(latencies):.1f} ms; server median {statistics.median(server_ms):.2f}"
                  f" ms, max {max(server_ms):.2f} ms; {len(codes['bad_token'])} bad-token and "
                  f"{len(codes['bomb'])} bomb requests; server RSS peak {peak:.0f} MB\n")
        (artifacts / "stop-under-flood.txt").write_text(report)
        print(report)
        assert statistics.median(latencies) < 100, report
        assert peak < 1500, report  # 400 megapixels were never decoded
    finally:
        live.stop()


def test_forwarded_for_is_believed_only_from_configured_proxies(tmp_path: Path) -> None:
    live = LiveServer(tmp_path / "direct", env={"FORKFUL_AUTH_FAILURES_PER_MINUTE": "3"}).start()
    try:
        spoof = live.client("fk_wrong")
        for i in range(3):  # each claims another address: all count against the peer
            r = spoof.post("/api/sessions", json={}, headers={"X-Forwarded-For": f"10.0.0.{i}"})
            assert r.status_code == 401
        assert spoof.post("/api/sessions", json={}).status_code == 429
    finally:
        live.stop()
    proxied = LiveServer(tmp_path / "proxied", env={"FORKFUL_AUTH_FAILURES_PER_MINUTE": "3",
                                                     "FORKFUL_TRUSTED_PROXIES": '["127.0.0.1"]'})
    proxied.start()
    try:
        bad = proxied.client("fk_wrong")
        a, b = {"X-Forwarded-For": "198.51.100.7"}, {"X-Forwarded-For": "198.51.100.8"}
        assert [bad.post("/api/sessions", json={}, headers=a).status_code
                for _ in range(4)] == [401, 401, 401, 429]
        assert bad.post("/api/sessions", json={}, headers=b).status_code == 401  # not b's fault
        assert httpx.post(f"{proxied.base_url}/api/sessions", json={}, headers={
            **a, "Authorization": f"Bearer {proxied.admin_token}"}).status_code == 422
    finally:
        proxied.stop()


def test_the_feeding_stop_is_never_rate_limited(tmp_path: Path) -> None:
    live = LiveServer(tmp_path / "data", env={"FORKFUL_AUTH_FAILURES_PER_MINUTE": "2"}).start()
    try:
        bad = live.client("fk_wrong")
        assert [bad.post("/api/stop").status_code for _ in range(4)] == [401] * 4
        assert [bad.post("/api/feeding/stop").status_code for _ in range(4)] == [401] * 4
        assert bad.post("/api/sessions", json={}).status_code == 401
        assert bad.post("/api/sessions", json={}).status_code == 401
        assert bad.post("/api/sessions", json={}).status_code == 429
        assert live.admin().post("/api/feeding/stop").status_code == 200
        state = poll_json(live.client(), "/api/feeding", lambda s: not s["running"])
        assert state["running"] is False
    finally:
        live.stop()
