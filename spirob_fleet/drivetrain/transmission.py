"""The transmission of one cable: motor (angle, speed, current) ↔ spool ↔ cable (length, speed, tension).

As ros2_control's transmission layer, this is the only place that knows how motor units become cable
units; the simulated motors, the motor emulator and the `dji_can` backend all convert through it.

Conventions (one for all three):
- the motor's own sense is the sense of its encoder, speed and current in the DJI feedback frames,
  measured at the output shaft (after the gearbox: `rotor / gear_ratio`);
- `direction` 1: pulling cable in turns the motor forwards (positive angle); −1: backwards;
- cable length is paid-out length: negative is pulled in; speed positive pays out;
- force and tension are positive when the motor pulls the cable in.

Hence length_m = −direction · r · θ_out, tension_n = direction · K_t · I / r, and the current for
a pulling force F is direction · F · r / K_t (K_t at the output shaft, from the motor table in
spirob_fleet.motors, whose values carry their datasheet sources).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from spirob_fleet.motors import ENCODER_TICKS, MOTORS, MotorSpec

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class Transmission:
    """One motor's spool winding one cable (or one group of cables)."""

    spec: MotorSpec
    spool_radius_m: float
    direction: int = 1

    def __post_init__(self) -> None:
        if not (self.spool_radius_m > 0 and math.isfinite(self.spool_radius_m)):
            raise ValueError(f"spool radius must be a positive length, got {self.spool_radius_m!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be 1 or -1, got {self.direction!r}")

    @classmethod
    def of(cls, motor: str, spool_radius_m: float, direction: int = 1) -> Transmission:
        """The transmission of a motor named as in a device file ('GM6020', 'M2006')."""
        return cls(MOTORS[motor], spool_radius_m, direction)

    # --- motor → cable ------------------------------------------------------------------------
    def length_m(self, output_rad: float) -> float:
        """Paid-out cable length for an output-shaft angle in the motor's own sense."""
        return -self.direction * self.spool_radius_m * output_rad

    def speed_m_s(self, output_rad_s: float) -> float:
        """Cable speed (positive pays out) for an output-shaft speed in the motor's own sense."""
        return -self.direction * self.spool_radius_m * output_rad_s

    def tension_n(self, current_a: float) -> float:
        """Pulling force the motor applies to the cable at this current (motor's own sense)."""
        return self.force_n(self.spec.torque_constant_nm_a * current_a)

    def force_n(self, torque_nm: float) -> float:
        """Pulling force on the cable of an output-shaft torque (motor's own sense)."""
        return self.direction * torque_nm / self.spool_radius_m

    # --- cable → motor ------------------------------------------------------------------------
    def output_rad(self, length_m: float) -> float:
        """Output-shaft angle (motor's own sense) at which the cable has this paid-out length."""
        return -self.direction * length_m / self.spool_radius_m

    def output_rad_s(self, speed_m_s: float) -> float:
        """Output-shaft speed (motor's own sense) at which the cable moves at this speed."""
        return -self.direction * speed_m_s / self.spool_radius_m

    def torque_nm(self, force_n: float) -> float:
        """Output-shaft torque (motor's own sense) of a pulling force on the cable."""
        return self.direction * force_n * self.spool_radius_m

    def current_a(self, force_n: float) -> float:
        """Motor current (its own sense) for a pulling force on the cable."""
        return self.torque_nm(force_n) / self.spec.torque_constant_nm_a

    # --- the rotor's units ----------------------------------------------------------------------
    def rotor_ticks_to_output_rad(self, ticks: float) -> float:
        """Output-shaft angle of a multi-turn rotor encoder count (8192 ticks per rotor turn)."""
        return ticks / ENCODER_TICKS * TWO_PI / self.spec.gear_ratio

    def output_rad_to_rotor_ticks(self, output_rad: float) -> float:
        """Multi-turn rotor encoder count of an output-shaft angle (not rounded)."""
        return output_rad * self.spec.gear_ratio / TWO_PI * ENCODER_TICKS

    def rotor_rpm_to_output_rad_s(self, rpm: float) -> float:
        """Output-shaft speed of a rotor speed in rpm (the feedback frame's unit)."""
        return rpm * TWO_PI / 60.0 / self.spec.gear_ratio

    def output_rad_s_to_rotor_rpm(self, output_rad_s: float) -> float:
        """Rotor rpm of an output-shaft speed (not rounded)."""
        return output_rad_s * self.spec.gear_ratio * 60.0 / TWO_PI

    # --- what the loops need ------------------------------------------------------------------
    @property
    def reflected_mass_kg(self) -> float:
        """The rotor's inertia seen at the cable (J / r²): the mass the speed loop accelerates."""
        return self.spec.rotor_inertia_kg_m2 / self.spool_radius_m**2

    @property
    def max_force_n(self) -> float:
        """The largest pull (or push) the driver's current limit gives at the cable."""
        return self.spec.torque_constant_nm_a * self.spec.max_current_a / self.spool_radius_m

    @property
    def no_load_speed_m_s(self) -> float:
        """Cable speed at the motor's no-load speed."""
        return self.spec.max_speed_rpm * TWO_PI / 60.0 * self.spool_radius_m
