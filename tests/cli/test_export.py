"""``forkful export`` offers exactly the formats the dataset files are written in."""

from __future__ import annotations

from forkful.cli import export
from forkful.server.services import dataset_files


def test_the_command_offers_what_the_service_writes() -> None:
    assert export.FORMATS == dataset_files.FORMATS
