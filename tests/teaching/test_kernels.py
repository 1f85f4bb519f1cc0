"""A PSPS step's kernels, loaded before the first label: after ``load_psps_kernels`` a
session's start and its labels, on a real recording, load none."""

from __future__ import annotations

from pathlib import Path

from numba_kernels import new_loads, run_fresh

RUN = """
import json
from forkful.teaching.formats.trajectory_io import load_trajectory
from forkful.teaching.kernels import load_psps_kernels
from forkful.teaching.psps import PSPS
demo = load_trajectory(sys.argv[1], fmt="text", robot="niryo_one")
fresh = loaded()
load_psps_kernels()
ready = loaded()
run = PSPS(demo, 0.05)  # a session's start: the demonstration's roughness, proposal 0
run.current()
run.label(False, [[demo.times[10], demo.times[40]]])  # raised weights, λ from before
run.current()
run.label(True)
run.current()
print(json.dumps({"fresh": fresh, "ready": ready, "taught": loaded()}))
"""


def test_a_session_and_its_labels_load_no_kernel_after_the_start(shared_data: Path) -> None:
    counts = run_fresh(RUN, str(shared_data / "demonstrations/niryo_one/scoop_yogurt.txt"))
    loads = new_loads(counts["fresh"], counts["ready"])
    assert {"forkful.teaching.banded.spline_residual", "forkful.teaching.costs._roughness",
            "forkful.teaching.smoothing._line_fit"} <= set(loads), loads
    assert new_loads(counts["ready"], counts["taught"]) == {}
