"""Speed and position loops of one cable, in cable units (m, m/s, N), run at the feedback rate.

Output is the pulling force the motor must apply to the cable (N; positive pulls in, negative
brakes a paying-out spool). The backend turns it into a motor current through the spool radius and
the torque constant. Position → speed (P, speed-limited) → force (PI with anti-windup); force mode
passes its setpoint through; relaxed gives zero. On a mode change the integrator starts from the
last output, so switching modes does not kick the cable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from spirob_fleet.cable.models import CableMode


@dataclass(frozen=True, slots=True)
class LoopGains:
    """Gains of one cable's loops, derived from the spool's effective mass at the cable."""

    speed_p_n_s_m: float
    speed_i_n_m: float
    position_p_1_s: float

    @classmethod
    def for_mass(cls, mass_kg: float, speed_bandwidth_hz: float, position_bandwidth_hz: float) -> LoopGains:
        """Speed loop of the given bandwidth on `mass_kg`, integrator zero at a third of it, position loop."""
        w_speed = 2 * math.pi * speed_bandwidth_hz
        return cls(
            speed_p_n_s_m=mass_kg * w_speed,
            speed_i_n_m=mass_kg * w_speed * w_speed / 3.0,
            position_p_1_s=2 * math.pi * position_bandwidth_hz,
        )


class CableLoop:
    """Position/speed/force control of one cable; plain floats, no allocation per step."""

    __slots__ = ("_gains", "_integral_n", "_last_mode", "_max_pull_n", "_max_push_n", "_max_speed_m_s",
                 "last_force_n")

    def __init__(self, gains: LoopGains, max_speed_m_s: float, max_pull_n: float, max_push_n: float) -> None:
        self._gains = gains
        self._max_speed_m_s = max_speed_m_s
        self._max_pull_n = max_pull_n
        self._max_push_n = max_push_n
        self._integral_n = 0.0
        self._last_mode = CableMode.RELAXED
        self.last_force_n = 0.0

    def step(self, mode: CableMode, setpoint: float, length_m: float, speed_m_s: float, dt_s: float) -> float:
        """Pulling force (N) for this step of `dt_s` given the cable's measured length and speed."""
        if mode is not self._last_mode:
            self._integral_n = self.last_force_n
            self._last_mode = mode
        if mode is CableMode.RELAXED:
            force = 0.0
        elif mode is CableMode.FORCE:
            force = setpoint
        elif not (math.isfinite(setpoint) and math.isfinite(length_m) and math.isfinite(speed_m_s)):
            force = 0.0  # a loop that cannot see its cable must not drive it
        else:
            if mode is CableMode.POSITION:
                speed_ref = self._gains.position_p_1_s * (setpoint - length_m)
                speed_ref = max(-self._max_speed_m_s, min(self._max_speed_m_s, speed_ref))
            else:
                speed_ref = setpoint
            error = speed_m_s - speed_ref  # paying out faster than asked → pull harder
            integral = self._integral_n + self._gains.speed_i_n_m * error * dt_s
            self._integral_n = max(-self._max_push_n, min(self._max_pull_n, integral))
            force = self._gains.speed_p_n_s_m * error + self._integral_n
        force = max(-self._max_push_n, min(self._max_pull_n, force))
        self.last_force_n = force
        return force
