"""Telemetry messages (other than HEARTBEAT) folded into a VehicleState."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from spirob_fleet.drone.state import LANDED_STATES, VehicleState


def apply_telemetry(s: VehicleState, m: Any, now: float) -> VehicleState | None:
    """The state after one telemetry message, or None if the message carries no telemetry we keep."""
    kind = m.get_type()
    if kind == "LOCAL_POSITION_NED":
        return replace(s, position_ned_m=(m.x, m.y, m.z), velocity_ned_m_s=(m.vx, m.vy, m.vz), stamp_s=now)
    if kind == "ATTITUDE":
        return replace(s, attitude_rpy_rad=(m.roll, m.pitch, m.yaw))
    if kind == "GLOBAL_POSITION_INT":
        rel = m.relative_alt / 1000.0
        return replace(s, relative_alt_m=rel, home_amsl_m=m.alt / 1000.0 - rel)
    if kind == "SYS_STATUS":
        return replace(s, battery_v=m.voltage_battery / 1000.0, battery_remaining_pct=m.battery_remaining)
    if kind == "EXTENDED_SYS_STATE":
        return replace(s, landed_state=LANDED_STATES.get(m.landed_state, "undefined"))
    return None
