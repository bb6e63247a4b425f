"""Fixtures of the recording tests."""

from __future__ import annotations

import pytest
from recording_factory import WrittenRun, write_run


@pytest.fixture(scope="module")
def written_run(tmp_path_factory: pytest.TempPathFactory) -> WrittenRun:
    """One run under a module-wide temporary runs folder."""
    return write_run(tmp_path_factory.mktemp("runs"))
