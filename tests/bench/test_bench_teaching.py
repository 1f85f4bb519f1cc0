"""The multi-demonstration study of bench/teaching.py, at a few seeds."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import teaching


def test_combined_demonstrations_beat_each_alone_at_equal_delta() -> None:
    out = teaching.multi_demo(seeds=8)
    single, combined, plain = (out[k] for k in ("single", "combined", "combined_unweighted"))
    assert combined["success_rate"] > single["success_rate"] + 0.05
    assert combined["median_roughness"] < 0.85 * single["median_roughness"]
    assert combined["kept_success_rate"] == 1.0
    # the spread weights do it, not the averaging alone
    assert combined["success_rate"] > plain["success_rate"]
    assert set(combined["by_delta"]) == {f"{d:g}" for d in teaching.MULTI_DELTAS}
