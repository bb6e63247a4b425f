"""A local fleet on the ideal backend: the mission engine's behaviour without physics."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from spirob_fleet.mission.local import LocalFleet
from spirob_fleet.mission.spec import MissionSpec

DEVICES = Path(__file__).resolve().parents[2] / "devices"


@pytest.fixture
def ideal_fleet() -> Iterator[LocalFleet]:
    with LocalFleet.from_files(
        [DEVICES / "planar_arm.yaml", DEVICES / "rigid_arm.yaml"], backend="ideal"
    ) as f:
        yield f


def mission(*steps: dict, **fields) -> MissionSpec:
    """A MissionSpec from step dicts."""
    return MissionSpec.model_validate({"name": "t", "steps": list(steps), **fields})
