"""Bounds on reading a bag: no chunk inflates past what it declares, nor past a limit.

A bag or MCAP file is compressed in chunks, and each reader of ``rosbags`` inflates a
chunk whole before it looks at it. A 33 KB MCAP whose zstd chunk declares 1 KiB can
inflate to 1 GiB, all of it held in memory before the size check that follows. Here
the chunk decompressors ``rosbags`` looks up (MCAP's zstd and lz4, ROS 1's bz2 and lz4)
are replaced by ones that stop at the declared size (MCAP) and at :data:`MAX_CHUNK`
(both): one byte past either, and reading ends with :class:`BagTooLargeError`.

What no chunk table covers (ROS 2's per-message and per-file zstd) is bounded by the
process that reads an uploaded bag: a heavy-work worker with a memory and a file-size
limit (:mod:`forkful.server.api.heavy_work`). Message counts in a bag's index are not
trusted either: :mod:`bag_import` counts the messages it reads.
"""

from __future__ import annotations

import bz2
from collections.abc import Callable
from typing import Any

from forkful.errors import BagTooLargeError

MAX_CHUNK = 256 * 1024 * 1024  # [bytes] one chunk, inflated (writers use 1 to 64 MiB)


def _zstd() -> Any:
    try:
        from compression import zstd  # type: ignore[import-not-found]  # Python 3.14
    except ImportError:
        from backports import zstd  # type: ignore[no-redef]
    return zstd


def _inflate(new: Callable[[], Any], data: bytes, cap: int, what: str) -> bytes:
    """``data`` inflated frame after frame by decompressors from ``new``, at most
    ``cap`` bytes; one byte more is a :class:`BagTooLargeError`."""
    out: list[bytes] = []
    size = 0
    while True:
        decompressor = new()
        piece = decompressor.decompress(data, max_length=cap + 1 - size)
        out.append(piece)
        size += len(piece)
        if size > cap:
            raise BagTooLargeError(f"a {what} chunk inflates past {cap} bytes, more than it "
                                   "may; the file is damaged or built to exhaust memory")
        rest = bytes(getattr(decompressor, "unused_data", b""))
        if not getattr(decompressor, "eof", True) or not rest:
            return b"".join(out)
        data = rest  # another frame follows


def zstd_chunk(data: bytes, declared: int) -> bytes:
    """An MCAP zstd chunk that declares ``declared`` bytes inflated."""
    zstd = _zstd()
    return _inflate(zstd.ZstdDecompressor, data, min(declared, MAX_CHUNK), "zstd")


def lz4_chunk(data: bytes, declared: int) -> bytes:
    """An MCAP lz4 chunk that declares ``declared`` bytes inflated."""
    from lz4.frame import LZ4FrameDecompressor  # type: ignore[import-untyped]

    return _inflate(LZ4FrameDecompressor, data, min(declared, MAX_CHUNK), "lz4")


def ros1_bz2_chunk(data: bytes) -> bytes:
    return _inflate(bz2.BZ2Decompressor, data, MAX_CHUNK, "bz2")


def ros1_lz4_chunk(data: bytes) -> bytes:
    return lz4_chunk(data, MAX_CHUNK)


def install() -> None:
    """Put the bounded decompressors in ``rosbags``' chunk tables (idempotent)."""
    from rosbags.rosbag1 import reader as ros1
    from rosbags.rosbag2 import storage_mcap as mcap

    mcap.DECOMPRESSORS.update({"zstd": zstd_chunk, "lz4": lz4_chunk})
    ros1.decompressors.update({"bz2": ros1_bz2_chunk, "lz4": ros1_lz4_chunk})


def installed() -> bool:
    """Whether ``rosbags`` reads chunks through this module (a test checks it, so that a
    new ``rosbags`` that moved its tables is noticed)."""
    from rosbags.rosbag1 import reader as ros1
    from rosbags.rosbag2 import storage_mcap as mcap

    return (mcap.DECOMPRESSORS.get("zstd") is zstd_chunk
            and mcap.DECOMPRESSORS.get("lz4") is lz4_chunk
            and ros1.decompressors.get("bz2") is ros1_bz2_chunk
            and ros1.decompressors.get("lz4") is ros1_lz4_chunk)
