"""Finding 5 of the second security round: bags that inflate, and counts that lie."""

from __future__ import annotations

import bz2
import json
import subprocess
import sys
from pathlib import Path

import pytest
from bag_writer import lie_about_counts, write_bag, write_mcap_bomb

from forkful.errors import BagTooLargeError
from forkful.teaching.formats import bag_import, bag_limits
from forkful.teaching.formats.bag_import import bag_topics, import_joint_states
from forkful.teaching.formats.trajectory_io import load_trajectory

_MEASURE = """
import json, sys
from pathlib import Path
from forkful.teaching.formats.bag_import import bag_topics
try:
    bag_topics(Path(sys.argv[1]))
    said = "read"
except Exception as exc:
    said = f"{type(exc).__name__}: {exc}"
# VmHWM, not ru_maxrss: that one keeps the forking parent's high-water mark across exec
peak = next(int(line.split()[1]) for line in open("/proc/self/status")
            if line.startswith("VmHWM:")) / 1024
print(json.dumps({"said": said, "peak_mb": peak}))
"""


def test_rosbags_reads_every_chunk_through_the_bounds() -> None:
    bag_limits.install()
    assert bag_limits.installed()


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_an_mcap_chunk_that_inflates_past_what_it_declares_is_refused_before_it_does(
        compression: str, tmp_path: Path) -> None:
    """The issue's bomb: a 33 KB MCAP whose chunk declares 1 KiB and inflates to 1 GiB
    grew the server by 1.1 GB. Read in a fresh process, its peak stays near an idle one."""
    size = 1 << 30 if compression == "zstd" else 1 << 28  # lz4 is 4 MB at 256 MiB
    bomb = write_mcap_bomb(tmp_path / "bomb.mcap", declared=1024, inflated=size,
                           compression=compression)
    assert bomb.stat().st_size < 5_000_000
    out = subprocess.run([sys.executable, "-c", _MEASURE, str(bomb)], capture_output=True,
                         text=True, timeout=120, check=True)
    result = json.loads(out.stdout)
    assert result["said"].startswith("BagTooLargeError")
    assert "inflates past 1024 bytes" in result["said"]
    assert result["peak_mb"] < 400, result  # inflated, it would be over 1000


def test_a_chunk_is_bounded_even_when_it_declares_its_true_size(monkeypatch) -> None:
    monkeypatch.setattr(bag_limits, "MAX_CHUNK", 4096)
    with pytest.raises(BagTooLargeError, match="bz2 chunk inflates past 4096"):
        bag_limits.ros1_bz2_chunk(bz2.compress(bytes(10_000)))
    assert bag_limits.ros1_bz2_chunk(bz2.compress(b"ab" * 1000)) == b"ab" * 1000
    zstd = bag_limits._zstd()
    two_frames = zstd.compress(b"a" * 1000) + zstd.compress(b"b" * 1000)
    assert bag_limits.zstd_chunk(two_frames, 2000) == b"a" * 1000 + b"b" * 1000
    with pytest.raises(BagTooLargeError):
        bag_limits.zstd_chunk(two_frames, 1999)


@pytest.mark.parametrize("kind", ["mcap_file", "ros2_sqlite3", "ros2_mcap"])
def test_a_bag_whose_index_understates_its_messages_is_stopped_at_the_limit(
        kind: str, shared_data: Path, tmp_path: Path, monkeypatch) -> None:
    """The issue's MCAP said 10 messages and held 1 M; a ROS 2 folder said 10 over
    600 k rows. Messages are counted as they are read (here against a limit of 50)."""
    joints = load_trajectory(shared_data / "demonstrations/niryo_one/scoop_yogurt.txt",
                             robot="niryo_one")
    assert joints.n > 60
    bag = write_bag(kind, tmp_path, joints=joints)
    lie_about_counts(bag, said=10)
    assert bag_topics(bag)[0].count == 10  # the lie, as the index tells it
    monkeypatch.setattr(bag_import, "MAX_MESSAGES", 50)
    with pytest.raises(BagTooLargeError, match=r"more than 50 messages \(its index says 10, "
                                               r"but there are more\)"):
        import_joint_states(bag, "niryo_one")
    monkeypatch.setattr(bag_import, "MAX_MESSAGES", joints.n)  # exactly at the limit: read
    assert import_joint_states(bag, "niryo_one").n == joints.n
