"""Flight modes: ArduPilot copter mode numbers and PX4 custom main/sub modes, mapped to one set of names.

Names are lowercase. `guided` is ArduPilot GUIDED or PX4 OFFBOARD; `loiter` is ArduPilot LOITER or
PX4 AUTO.LOITER ("hold"); `land`, `rtl`, `stabilize`, `althold`, `poshold`, `auto`, `takeoff`, `brake`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

# MAVLink common enums used here (numbers from the common dialect)
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128


class Autopilot(StrEnum):
    """Which flight stack answers, recognised from HEARTBEAT.autopilot."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"
    OTHER = "other"


def autopilot_of(heartbeat_autopilot: int) -> Autopilot:
    """The flight stack a HEARTBEAT's `autopilot` field names."""
    if heartbeat_autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
        return Autopilot.ARDUPILOT
    if heartbeat_autopilot == MAV_AUTOPILOT_PX4:
        return Autopilot.PX4
    return Autopilot.OTHER


ARDUCOPTER_MODES: dict[str, int] = {
    "stabilize": 0,
    "acro": 1,
    "althold": 2,
    "auto": 3,
    "guided": 4,
    "loiter": 5,
    "rtl": 6,
    "circle": 7,
    "land": 9,
    "drift": 11,
    "sport": 13,
    "poshold": 16,
    "brake": 17,
    "smart_rtl": 21,
}
"""ArduPilot Copter custom_mode numbers (its `mode.h`), by our name."""

# PX4: custom_mode = main_mode << 16 | sub_mode << 24 (px4_custom_mode.h)
PX4_MAIN = {"manual": 1, "altctl": 2, "posctl": 3, "auto": 4, "acro": 5, "offboard": 6, "stabilized": 7}
PX4_AUTO_SUB = {"ready": 1, "takeoff": 2, "loiter": 3, "mission": 4, "rtl": 5, "land": 6}

PX4_MODES: dict[str, tuple[int, int]] = {
    "stabilize": (PX4_MAIN["stabilized"], 0),
    "acro": (PX4_MAIN["acro"], 0),
    "althold": (PX4_MAIN["altctl"], 0),
    "poshold": (PX4_MAIN["posctl"], 0),
    "guided": (PX4_MAIN["offboard"], 0),
    "manual": (PX4_MAIN["manual"], 0),
    "auto": (PX4_MAIN["auto"], PX4_AUTO_SUB["mission"]),
    "takeoff": (PX4_MAIN["auto"], PX4_AUTO_SUB["takeoff"]),
    "loiter": (PX4_MAIN["auto"], PX4_AUTO_SUB["loiter"]),
    "rtl": (PX4_MAIN["auto"], PX4_AUTO_SUB["rtl"]),
    "land": (PX4_MAIN["auto"], PX4_AUTO_SUB["land"]),
}
"""PX4 (main_mode, sub_mode) by our name."""

ALIASES: dict[str, str] = {
    "offboard": "guided",
    "hold": "loiter",
    "alt_hold": "althold",
    "position": "poshold",
    "posctl": "poshold",
    "altctl": "althold",
    "stabilized": "stabilize",
    "mission": "auto",
    "return": "rtl",
}
"""Other names users type for the same modes."""


def canonical(name: str) -> str:
    """Our name for a mode name as a user may type it ('OFFBOARD' → 'guided', 'Hold' → 'loiter')."""
    key = name.strip().lower().replace("-", "_").replace(".", "_")
    key = key.removeprefix("auto_") if key.removeprefix("auto_") in PX4_AUTO_SUB else key
    return ALIASES.get(key, key)


@dataclass(frozen=True, slots=True)
class ModeRequest:
    """The MAV_CMD_DO_SET_MODE parameters that select a mode (param1, param2, param3)."""

    base_mode: int
    custom_mode: int
    custom_sub_mode: int = 0


def mode_request(autopilot: Autopilot, name: str) -> ModeRequest | None:
    """DO_SET_MODE parameters for mode `name` on this autopilot, or None if it has no such mode."""
    key = canonical(name)
    if autopilot is Autopilot.PX4:
        if key not in PX4_MODES:
            return None
        main, sub = PX4_MODES[key]
        return ModeRequest(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
    if key not in ARDUCOPTER_MODES:
        return None
    return ModeRequest(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ARDUCOPTER_MODES[key])


_ARDU_BY_NUMBER = {v: k for k, v in ARDUCOPTER_MODES.items()}
_PX4_BY_PAIR = {v: k for k, v in PX4_MODES.items()}


def mode_name(autopilot: Autopilot, custom_mode: int) -> str:
    """Our name for a HEARTBEAT's custom_mode ('mode_<n>' when it is not one we know)."""
    if autopilot is Autopilot.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        if main != PX4_MAIN["auto"]:
            sub = 0
        return _PX4_BY_PAIR.get((main, sub), f"px4_{main}_{sub}")
    return _ARDU_BY_NUMBER.get(custom_mode, f"mode_{custom_mode}")


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """The HEARTBEAT custom_mode PX4 reports for (main, sub)."""
    return (main_mode << 16) | (sub_mode << 24)


def known_modes(autopilot: Autopilot) -> list[str]:
    """Mode names this autopilot understands, for hints."""
    return sorted(PX4_MODES if autopilot is Autopilot.PX4 else ARDUCOPTER_MODES)
