"""The vehicle sim's PX4 personality: the same flight logic, spoken the PX4 way.

HEARTBEAT says MAV_AUTOPILOT_PX4 with custom_mode = main << 16 | sub << 24; DO_SET_MODE takes
(main, sub); MAV_CMD_NAV_TAKEOFF takes an AMSL altitude and flies AUTO.TAKEOFF, then AUTO.LOITER;
OFFBOARD is refused unless setpoints already stream, and falls back to AUTO.LOITER when they stop
for `offboard_loss_s` (PX4 COM_OF_LOSS_T); CONDITION_YAW is not supported (yaw rides the setpoint).
"""

from __future__ import annotations

from spirob_fleet.drone.modes import ARDUCOPTER_MODES, PX4_MODES, px4_custom_mode
from spirob_fleet.drone.sim_autopilot import MODE, Result, SimAutopilot

_NAME_BY_NUMBER = {v: k for k, v in ARDUCOPTER_MODES.items()}
_NAME_BY_PX4 = {v: k for k, v in PX4_MODES.items()}


class Px4Personality:
    """Translates between PX4's MAVLink dialect of modes and the sim's (ArduCopter-numbered) logic."""

    autopilot_id = 12  # MAV_AUTOPILOT_PX4

    def __init__(self, autopilot: SimAutopilot, offboard_loss_s: float = 1.0) -> None:
        self.ap = autopilot
        self.offboard_loss_s = offboard_loss_s
        self.last_setpoint_s: float | None = None
        self.in_takeoff = False

    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode for the current mode."""
        if self.in_takeoff:
            return px4_custom_mode(*PX4_MODES["takeoff"])
        main, sub = PX4_MODES.get(_NAME_BY_NUMBER.get(self.ap.mode, "loiter"), PX4_MODES["loiter"])
        return px4_custom_mode(main, sub)

    def _setpoints_flowing(self) -> bool:
        return (
            self.last_setpoint_s is not None and self.ap.time_s - self.last_setpoint_s <= self.offboard_loss_s
        )

    def set_mode(self, main: int, sub: int) -> Result:
        """MAV_CMD_DO_SET_MODE with PX4 (main, sub)."""
        name = _NAME_BY_PX4.get((main, sub if main == 4 else 0))
        if name is None or name not in ARDUCOPTER_MODES:
            self.ap.messages.append((3, f"Mode {main}.{sub} not supported by this simulator"))
            return Result.FAILED
        if name == "guided" and not self._setpoints_flowing():
            self.ap.messages.append((3, "Switching to Offboard rejected: no setpoints"))
            return Result.FAILED
        self.in_takeoff = False
        return self.ap.set_mode(ARDUCOPTER_MODES[name])

    def takeoff(self, alt_amsl_m: float, home_amsl_m: float) -> Result:
        """MAV_CMD_NAV_TAKEOFF (AMSL altitude): AUTO.TAKEOFF, then AUTO.LOITER at that height."""
        if not self.ap.armed:
            self.ap.messages.append((3, "Takeoff denied: disarmed"))
            return Result.DENIED
        previous = self.ap.mode
        self.ap.mode = MODE["guided"]  # the sim's take-off logic lives in guided
        result = self.ap.takeoff(alt_amsl_m - home_amsl_m)
        if result is not Result.ACCEPTED:
            self.ap.mode = previous
            return result
        self.in_takeoff = True
        return result

    def setpoint_received(self) -> None:
        """A SET_POSITION_TARGET_LOCAL_NED arrived (PX4 counts them in any mode)."""
        self.last_setpoint_s = self.ap.time_s

    def step(self) -> None:
        """Finish AUTO.TAKEOFF into AUTO.LOITER; leave OFFBOARD when setpoints stop."""
        ap = self.ap
        if self.in_takeoff and not ap.taking_off:
            self.in_takeoff = False
            target = ap.target
            ap.set_mode(MODE["loiter"])
            ap.target = target  # hold the take-off point, not where the climb was judged done
        if ap.mode == MODE["guided"] and not self.in_takeoff and ap.flying and not self._setpoints_flowing():
            ap.messages.append((2, "Failsafe: offboard signal lost, holding"))
            ap.set_mode(MODE["loiter"])
