"""The built-in vehicle's flight logic: ArduPilot Copter's GUIDED, LOITER, LAND and RTL behaviour,
its arming refusals, auto-disarm, landing disarm and the GCS-heartbeat failsafe. Pure logic on a
`Multirotor`: time is the simulation's, passed in by `step(dt_s)`; no MAVLink here.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import IntEnum

from spirob_fleet.drone.dynamics import Multirotor, Target
from spirob_fleet.drone.modes import ARDUCOPTER_MODES

MODE = ARDUCOPTER_MODES
ARMABLE = {MODE[m] for m in ("stabilize", "acro", "althold", "guided", "loiter", "poshold", "drift", "sport")}
SUPPORTED = {MODE[m] for m in ("stabilize", "althold", "guided", "loiter", "rtl", "land", "poshold", "brake")}
FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 that forces arming/disarming


class Result(IntEnum):
    """MAV_RESULT."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class Landed(IntEnum):
    """MAV_LANDED_STATE."""

    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


@dataclass(frozen=True, slots=True)
class AutopilotParams:
    """ArduPilot-like parameters of the simulated autopilot."""

    prearm_delay_s: float = 2.0
    auto_disarm_s: float = 10.0  # DISARM_DELAY
    land_disarm_s: float = 1.0
    land_speed_m_s: float = 0.5  # LAND_SPEED
    rtl_alt_m: float = 10.0  # RTL_ALT
    gcs_failsafe_s: float = 5.0  # FS_GCS_TIMEOUT; 0 disables
    gcs_failsafe_action: str = "rtl"


class SimAutopilot:
    """An ArduPilot copter's mode logic driving a Multirotor; every command returns a MAV_RESULT."""

    def __init__(self, vehicle: Multirotor, params: AutopilotParams) -> None:
        self.vehicle = vehicle
        self.params = params
        self.time_s = 0.0
        self.mode = MODE["stabilize"]
        self.armed = False
        self.flying = False
        self.taking_off = False
        self.target = Target(position_ned_m=(0.0, 0.0, 0.0))
        self.messages: deque[tuple[int, str]] = deque(maxlen=32)  # (MAV_SEVERITY, text) for STATUSTEXT
        self.last_gcs_heartbeat_s: float | None = None
        self.gcs_failsafe = False
        self._armed_at_s = 0.0
        self._ground_since_s: float | None = None
        self._rtl_phase = ""

    # ---- queries ----
    def prearm_ok(self) -> bool:
        """Pre-arm checks pass once the 'EKF' has settled (`prearm_delay_s` after boot)."""
        return self.time_s >= self.params.prearm_delay_s

    def landed_state(self) -> Landed:
        """EXTENDED_SYS_STATE.landed_state."""
        if self.taking_off:
            return Landed.TAKEOFF
        if not self.flying:
            return Landed.ON_GROUND
        if self.mode == MODE["land"] or self._rtl_phase == "land":
            return Landed.LANDING
        return Landed.IN_AIR

    def _say(self, text: str, severity: int = 6) -> None:
        self.messages.append((severity, text))

    # ---- commands (each returns a MAV_RESULT) ----
    def arm(self, force: bool = False) -> Result:
        """MAV_CMD_COMPONENT_ARM_DISARM param1=1."""
        if self.armed:
            return Result.ACCEPTED
        if self.mode not in ARMABLE and not force:
            self._say("Arm: Mode not armable", 3)
            return Result.FAILED
        if not self.prearm_ok() and not force:
            self._say("PreArm: EKF3 still initialising (waiting for GPS/AHRS)", 3)
            return Result.FAILED
        self.armed = True
        self._armed_at_s = self.time_s
        self._ground_since_s = self.time_s
        self.vehicle.reset_controller()
        self._hold_here()
        return Result.ACCEPTED

    def disarm(self, force: bool = False) -> Result:
        """MAV_CMD_COMPONENT_ARM_DISARM param1=0 (refused in flight unless forced)."""
        if self.flying and not force:
            self._say("Disarm: vehicle is flying", 3)
            return Result.FAILED
        self._disarm("commanded")
        return Result.ACCEPTED

    def _disarm(self, why: str) -> None:
        if self.armed:
            self._say(f"Disarming motors ({why})")
        self.armed = self.flying = self.taking_off = False
        self._rtl_phase = ""

    def set_mode(self, custom_mode: int) -> Result:
        """MAV_CMD_DO_SET_MODE / SET_MODE with an ArduCopter mode number."""
        if custom_mode not in SUPPORTED:
            self._say(f"Mode change to {custom_mode} failed: unsupported by this simulator", 3)
            return Result.FAILED
        if custom_mode == self.mode:
            return Result.ACCEPTED
        self.mode = custom_mode
        self.taking_off = self.taking_off and custom_mode == MODE["guided"]
        self._rtl_phase = "climb" if custom_mode == MODE["rtl"] else ""
        if custom_mode == MODE["land"]:
            est = self.vehicle.estimate_ned_m()
            self.target = Target(
                position_ned_m=(est[0], est[1], 0.0),
                position_enabled=True,
                descent_max_m_s=self.params.land_speed_m_s,
            )
        elif custom_mode != MODE["rtl"]:
            self._hold_here()
        return Result.ACCEPTED

    def takeoff(self, alt_m: float) -> Result:
        """MAV_CMD_NAV_TAKEOFF in GUIDED: climb to alt_m above home."""
        if self.mode != MODE["guided"]:
            self._say("Takeoff: not in GUIDED", 3)
            return Result.FAILED
        if not self.armed:
            self._say("Takeoff: vehicle not armed", 3)
            return Result.FAILED
        if self.flying or not math.isfinite(alt_m) or alt_m <= 0.0:
            self._say("Takeoff: already flying or bad altitude", 3)
            return Result.FAILED
        est = self.vehicle.estimate_ned_m()
        self.target = Target(position_ned_m=(est[0], est[1], -alt_m), yaw_rad=self.vehicle.yaw)
        self.flying = self.taking_off = True
        return Result.ACCEPTED

    def position_target(
        self,
        pos: tuple[float, float, float] | None,
        vel: tuple[float, float, float] | None,
        yaw_rad: float | None,
    ) -> bool:
        """SET_POSITION_TARGET_LOCAL_NED: followed only in GUIDED while flying (ArduPilot ignores it else)."""
        if self.mode != MODE["guided"] or not self.flying:
            return False
        yaw = self.target.yaw_rad if yaw_rad is None else yaw_rad
        if pos is not None:
            self.target = Target(position_ned_m=pos, velocity_ned_m_s=vel, yaw_rad=yaw)
        elif vel is not None:
            self.target = Target(velocity_ned_m_s=vel, position_enabled=False, yaw_rad=yaw)
        self.taking_off = False
        return True

    def condition_yaw(self, angle_deg: float, rate_deg_s: float, direction: int, relative: bool) -> Result:
        """MAV_CMD_CONDITION_YAW in GUIDED: turn to a heading (absolute, or relative cw/ccw)."""
        if self.mode != MODE["guided"] or not self.flying:
            return Result.FAILED
        yaw = math.radians(angle_deg)
        if relative:
            yaw = self.vehicle.yaw + (yaw if direction >= 0 else -yaw)
        self.target.yaw_rad = math.atan2(math.sin(yaw), math.cos(yaw))
        self.target.yaw_rate_max_rad_s = math.radians(rate_deg_s) if rate_deg_s > 0 else None
        return Result.ACCEPTED

    def gcs_heartbeat(self) -> None:
        """A HEARTBEAT from a ground station arrived."""
        self.last_gcs_heartbeat_s = self.time_s
        if self.gcs_failsafe:
            self.gcs_failsafe = False
            self._say("GCS Failsafe Cleared")

    def _hold_here(self) -> None:
        est = self.vehicle.estimate_ned_m()
        self.target = Target(position_ned_m=est, yaw_rad=self.vehicle.yaw)

    # ---- time ----
    def step(self, dt_s: float) -> None:
        """Advance mode logic and physics by dt_s of simulated time."""
        self.time_s += dt_s
        self._failsafes()
        self._mode_logic()
        self.vehicle.step(dt_s, self.target, motors_on=self.armed and self.flying)
        self._ground_logic()

    def _failsafes(self) -> None:
        p = self.params
        if (
            p.gcs_failsafe_s > 0
            and self.armed
            and not self.gcs_failsafe
            and self.last_gcs_heartbeat_s is not None
            and self.time_s - self.last_gcs_heartbeat_s > p.gcs_failsafe_s
        ):
            self.gcs_failsafe = True
            self._say("GCS Failsafe", 2)
            if not self.flying:
                self._disarm("GCS failsafe on the ground")
            else:
                self.set_mode(MODE["land"] if p.gcs_failsafe_action == "land" else MODE["rtl"])

    def _mode_logic(self) -> None:
        v = self.vehicle
        est = v.estimate_ned_m()
        if self.taking_off and abs(est[2] - self.target.position_ned_m[2]) < 0.1 * abs(
            self.target.position_ned_m[2]
        ):
            self.taking_off = False
        if self.mode == MODE["rtl"] and self.flying:
            rtl_z = -max(self.params.rtl_alt_m, -est[2])
            if self._rtl_phase == "climb":
                self.target = Target(position_ned_m=(est[0], est[1], rtl_z))
                if abs(est[2] - rtl_z) < 0.5:
                    self._rtl_phase = "return"
                    self.target = Target(position_ned_m=(0.0, 0.0, rtl_z))
            elif self._rtl_phase == "return" and math.hypot(est[0], est[1]) < 1.0 and v.speed_m_s() < 0.5:
                self._rtl_phase = "land"
                self.target = Target(
                    position_ned_m=(0.0, 0.0, 0.0), descent_max_m_s=self.params.land_speed_m_s
                )
        if self.mode == MODE["land"] or self._rtl_phase == "land":
            # LAND descends at LAND_SPEED; aim below ground so it keeps pushing down until touchdown
            self.target.position_ned_m = (self.target.position_ned_m[0], self.target.position_ned_m[1], 1.0)

    def _ground_logic(self) -> None:
        v = self.vehicle
        if not self.armed:
            self._ground_since_s = None
            return
        if self.flying and not self.taking_off and v.on_ground and v.vel[2] == 0.0:
            descending = self.mode == MODE["land"] or self._rtl_phase == "land"
            if descending:
                self.flying = False
                self._ground_since_s = self.time_s
        if not self.flying:
            if self._ground_since_s is None:
                self._ground_since_s = self.time_s
            waited = self.time_s - self._ground_since_s
            if self.mode == MODE["land"] or self.mode == MODE["rtl"]:
                if waited >= self.params.land_disarm_s:
                    self._disarm("landed")
            elif waited >= self.params.auto_disarm_s:
                self._disarm("auto-disarm: armed on the ground without take-off")
