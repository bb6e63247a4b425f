"""What the link knows of the vehicle: a frozen snapshot, plus the link-loss event."""

from __future__ import annotations

import math
from dataclasses import dataclass

from spirob_fleet.drone.config import LinkLossAction

LANDED_STATES = {0: "undefined", 1: "on_ground", 2: "in_air", 3: "takeoff", 4: "landing"}
"""MAV_LANDED_STATE by number."""


@dataclass(frozen=True, slots=True)
class VehicleState:
    """One snapshot of the vehicle as telemetry shows it (NED metres, radians, volts)."""

    autopilot: str = "other"
    system_id: int = 0
    mode: str = "unknown"
    armed: bool = False
    system_status: int = 0
    position_ned_m: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    velocity_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    attitude_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    battery_v: float = math.nan
    battery_remaining_pct: int = -1
    landed_state: str = "undefined"
    relative_alt_m: float = math.nan
    home_amsl_m: float = math.nan
    heartbeat_age_s: float = math.inf
    position_age_s: float = math.inf
    link_lost: bool = False
    last_statustext: str = ""
    stamp_s: float = 0.0

    @property
    def yaw_deg(self) -> float:
        """Heading in degrees, 0..360 clockwise from north."""
        return math.degrees(self.attitude_rpy_rad[2]) % 360.0

    @property
    def speed_m_s(self) -> float:
        """Ground speed magnitude (3-D)."""
        return math.sqrt(sum(v * v for v in self.velocity_ned_m_s))

    def distance_to_m(self, ned_m: tuple[float, float, float]) -> float:
        """Distance from the vehicle to a NED point."""
        return math.dist(self.position_ned_m, ned_m)

    def as_dict(self) -> dict[str, object]:
        """Plain JSON fields (for `drone status`, logs): a value not known yet (NaN, an infinite age) is
        None, so the output is valid JSON (null), never NaN or Infinity."""
        out = {name: _known(getattr(self, name)) for name in self.__slots__}
        out["yaw_deg"] = _known(self.yaw_deg)
        return out


def _known(value: object) -> object:
    """None for a float that is not finite (unknown), tuples as lists with the same rule."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, tuple):
        return [_known(v) for v in value]
    return value


@dataclass(frozen=True, slots=True)
class LinkLost:
    """The vehicle's heartbeat stopped: what the mission engine gets through `on_link_lost`."""

    heartbeat_age_s: float
    timeout_s: float
    action: LinkLossAction
    stamp_s: float
    last_state: VehicleState
