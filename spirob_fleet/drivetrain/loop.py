"""The one control loop of a cable, in cable units (m, m/s, N), run at the motors' feedback rate.

The simulation (spirob_fleet.sim.motor), and the `dji_can` backend (over the emulator or real
motors) run this same code with the same `LoopGains` (the device file's `loop`), so a gain tuned in
simulation is the gain the motors get. Output is the pulling force the motor must apply to the cable
(N; positive pulls in, negative brakes a paying-out spool); the transmission
(spirob_fleet.drivetrain.transmission) turns it into a motor current.

Position → speed (P, limited to the cable's max speed) → force (PI with anti-windup); force mode
passes its setpoint through; relaxed gives zero. The speed loop's gains are set from the
transmission's reflected mass, so one `LoopGains` (bandwidths) fits every motor and spool: the
proportional gain puts the speed loop's bandwidth at `speed_bandwidth_rad_s` on the spool's own
inertia, the integrator's zero sits at `speed_integral_rad_s`. On a mode change the integrator
starts from the last output, so switching modes does not kick the cable.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

from spirob_fleet.cable.models import CableMode
from spirob_fleet.drivetrain.transmission import Transmission

_RELAXED, _FORCE, _POSITION = CableMode.RELAXED, CableMode.FORCE, CableMode.POSITION  # fast to compare
_isfinite = math.isfinite
MAX_BANDWIDTH_DT = 1.0
"""The most a tick may move the speed loop: bandwidth x tick ≤ 1 (deadbeat). A discrete P loop on an
inertia oscillates past 1 and diverges past 2, so a tick that comes late (a host that stalls: 10 ms at
300 rad/s is 3) gets gains scaled down to this bound for that tick instead of a kick that rings."""


class LoopGains(BaseModel):
    """The tuning of every cable loop of a device, as bandwidths (rad/s): the device file's `loop`."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    speed_bandwidth_rad_s: float = Field(300.0, gt=0, le=1500,
                                         description="speed loop bandwidth on the spool's own inertia")
    speed_integral_rad_s: float = Field(100.0, ge=0, le=1000, description="speed loop integrator zero")
    position_bandwidth_rad_s: float = Field(
        25.0, gt=0, le=500, description="position loop gain (1/s): speed asked per m of error")


class CableLoop:
    """Position/speed/force control of one cable; plain floats, no allocation per step."""

    __slots__ = (
        "_bandwidth_rad_s",
        "_integral_n",
        "_ki_n_m",
        "_kp_n_s_m",
        "_kpos_1_s",
        "_last_mode",
        "_max_pull_n",
        "_max_push_n",
        "_max_speed_m_s",
        "gains",
        "last_force_n",
    )

    def __init__(self, gains: LoopGains, transmission: Transmission, *, max_speed_m_s: float,
                 max_tension_n: float) -> None:
        self.gains = gains
        mass_kg = transmission.reflected_mass_kg
        self._bandwidth_rad_s = gains.speed_bandwidth_rad_s
        self._kp_n_s_m = mass_kg * gains.speed_bandwidth_rad_s
        self._ki_n_m = self._kp_n_s_m * gains.speed_integral_rad_s
        self._kpos_1_s = gains.position_bandwidth_rad_s
        self._max_speed_m_s = max_speed_m_s
        self._max_push_n = transmission.max_force_n
        self._max_pull_n = min(transmission.max_force_n, max_tension_n)
        self._integral_n = 0.0
        self._last_mode = CableMode.RELAXED
        self.last_force_n = 0.0

    def reset(self) -> None:
        """Back to rest: relaxed, no integral, no last output (after a fault, when the state is gone)."""
        self._integral_n = 0.0
        self._last_mode = CableMode.RELAXED
        self.last_force_n = 0.0

    @property
    def max_pull_n(self) -> float:
        """The loop never pulls harder than this: the cable's max tension or the driver's limit."""
        return self._max_pull_n

    def step(self, mode: CableMode, setpoint: float, length_m: float, speed_m_s: float, dt_s: float) -> float:
        """Pulling force (N) for this step of `dt_s` given the cable's measured length and speed."""
        if mode is not self._last_mode:
            self._integral_n = self.last_force_n
            self._last_mode = mode
        hi, lo = self._max_pull_n, -self._max_push_n
        if mode is _RELAXED:
            force = 0.0
        elif mode is _FORCE:
            force = setpoint
        elif not (_isfinite(setpoint) and _isfinite(length_m) and _isfinite(speed_m_s)):
            force = 0.0  # a loop that cannot see its cable must not drive it
        else:
            if mode is _POSITION:
                speed_ref = self._kpos_1_s * (setpoint - length_m)
                limit = self._max_speed_m_s
                speed_ref = limit if speed_ref > limit else -limit if speed_ref < -limit else speed_ref
            else:
                speed_ref = setpoint
            error = speed_m_s - speed_ref  # paying out faster than asked → pull harder
            kp, ki = self._kp_n_s_m, self._ki_n_m
            reach = self._bandwidth_rad_s * dt_s
            if reach > MAX_BANDWIDTH_DT:  # a late tick
                scale = MAX_BANDWIDTH_DT / reach
                kp, ki = kp * scale, ki * scale
            integral = self._integral_n + ki * error * dt_s
            integral = hi if integral > hi else lo if integral < lo else integral
            self._integral_n = integral
            force = kp * error + integral
        force = hi if force > hi else lo if force < lo else force
        self.last_force_n = force
        return force
