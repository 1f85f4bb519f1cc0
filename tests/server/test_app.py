"""The app's start: it loads a PSPS step's kernels before it takes a request, so its
first label, on a real recording, loads none (and waits behind no compiler lock)."""

from __future__ import annotations

from pathlib import Path

from numba_kernels import new_loads, run_fresh

RUN = """
import json, tempfile
from pathlib import Path
from fastapi.testclient import TestClient
from forkful.server.app import create_app
from forkful.server.auth.tokens import create_token
from forkful.server.config import Settings
recording = Path(sys.argv[1])
app = create_app(Settings(data_dir=Path(tempfile.mkdtemp()), seed=False))
created = loaded()
with TestClient(app) as client:
    started = loaded()
    token, _ = create_token(app.state.service.db, "admin")
    client.headers["Authorization"] = f"Bearer {token}"
    demo = client.post("/api/demonstrations", files={"file": (recording.name,
                       recording.read_bytes())}, data={"format": "text", "robot": "niryo_one",
                       "source": "kinesthetic"}).json()
    sid = client.post("/api/sessions", json={"demonstration_id": demo["id"], "delta0": 0.05,
                      "safety_check": "off"}).json()["id"]
    times = client.get(f"/api/demonstrations/{demo['id']}").json()["times"]
    replies = [client.post(f"/api/sessions/{sid}/proposals/{n}/label", json=body).status_code
               for n, body in enumerate([{"success": False, "failure_intervals": [
                   [times[10], times[40]]]}, {"success": True}])]
    replies.append(client.get(f"/api/sessions/{sid}/proposals/2/samples").status_code)
print(json.dumps({"created": created, "started": started, "taught": loaded(),
                  "replies": replies}))
"""


def test_the_first_label_loads_no_kernel(shared_data: Path) -> None:
    counts = run_fresh(RUN, str(shared_data / "demonstrations/niryo_one/scoop_yogurt.txt"))
    assert counts["replies"] == [200, 200, 200]
    loads = new_loads(counts["created"], counts["started"])  # by the start itself
    assert "forkful.teaching.banded.spline_residual" in loads, loads
    assert new_loads(counts["started"], counts["taught"]) == {}
