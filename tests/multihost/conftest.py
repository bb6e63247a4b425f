"""The multi-host bed as a module fixture: namespaces up once, torn down whatever happens."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from tests.multihost.bed import Bed, unavailable

DEVICES = {"drone_arm", "planar_arm", "rigid_arm"}


@contextmanager
def running_bed(base: Path, backend: str) -> Iterator[Bed]:
    """A bed with the whole fleet up on `backend`; skips where namespaces cannot be made."""
    reason = unavailable()
    if reason:
        pytest.skip(f"multi-host bed unavailable: {reason}")
    bed = Bed(base, backend=backend)
    try:
        bed.create()
        bed.start_fleet()
        bed.wait_devices(DEVICES)
        yield bed
    finally:
        bed.destroy()


@pytest.fixture(scope="module")
def bed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Bed]:
    with running_bed(Path(tmp_path_factory.mktemp("multihost")), "ideal") as b:
        yield b


@pytest.fixture
def healthy(bed: Bed) -> Bed:
    """The bed with every device back in `status` (a test before may have cut a link)."""
    for host in ("drone", "arms"):
        bed.heal(host)
    bed.wait_devices(DEVICES)
    return bed
