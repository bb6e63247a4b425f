"""A local fleet on the ideal backend: the mission engine's behaviour without physics."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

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


class LoggingFleet(LocalFleet):
    """The real local fleet, keeping every cable command it was sent (with the time)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.sent: list[tuple[float, dict[str, Any]]] = []

    def set_cables(self, device: str, commands: list[dict[str, Any]]) -> None:
        self.sent += [(self.now_s(), dict(c)) for c in commands]
        super().set_cables(device, commands)
