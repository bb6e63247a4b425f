"""The `rig` fixture: one backend under test per parameter (see backends_under_test.py)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from backends_under_test import FACTORIES, Rig


@pytest.fixture(params=sorted(FACTORIES), ids=str)
def rig(request: pytest.FixtureRequest) -> Iterator[Rig]:
    with FACTORIES[request.param]() as built:
        yield built
