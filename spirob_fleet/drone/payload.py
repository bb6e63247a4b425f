"""The external payload input of the vehicle sim over Zenoh: the arm and grasped barrel hanging under it.

Key: `spirob/<fleet>/<drone>/payload`, JSON {"mass_kg": 1.2, "force_enu_n": [0, 0, -3]} (or
"force_ned_n"). The arm's simulation publishes it; the vehicle sim adds the mass and force.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from spirob_fleet.fleet.keys import FleetKeys

PAYLOAD_LEAF = "payload"


class PayloadInput(BaseModel):
    """A payload under the drone: a hanging mass and an extra force (ENU or NED newtons, not both)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    mass_kg: float = Field(0.0, ge=0, le=20)
    force_enu_n: tuple[float, float, float] | None = None
    force_ned_n: tuple[float, float, float] | None = None

    @model_validator(mode="after")
    def _one_frame(self) -> PayloadInput:
        if self.force_enu_n is not None and self.force_ned_n is not None:
            raise ValueError("give force_enu_n or force_ned_n, not both")
        return self

    def ned_force(self) -> tuple[float, float, float]:
        """The force in NED newtons."""
        if self.force_ned_n is not None:
            return self.force_ned_n
        if self.force_enu_n is not None:
            e, n, u = self.force_enu_n
            return (n, e, -u)
        return (0.0, 0.0, 0.0)


def payload_key(keys: FleetKeys, drone: str) -> str:
    """The key the payload is published on."""
    return keys.device(drone, PAYLOAD_LEAF)


def subscribe_payload(
    session: Any,
    keys: FleetKeys,
    drone: str,
    apply: Callable[[float, tuple[float, float, float]], None],
    log: Callable[[str], None],
) -> Any:
    """Subscribe to the drone's payload key; each valid sample calls apply(mass_kg, force_ned_n)."""

    def on_sample(sample: Any) -> None:
        try:
            p = PayloadInput.model_validate(json.loads(sample.payload.to_bytes()))
            apply(p.mass_kg, p.ned_force())
        except (ValidationError, ValueError) as exc:
            log(f"payload sample rejected: {exc}")

    return session.declare_subscriber(payload_key(keys, drone), on_sample)
