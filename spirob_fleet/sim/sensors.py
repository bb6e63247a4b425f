"""The motors' feedback as the drivers report it: quantised, noisy, in driver units.

Rotor angle: 0…8191 ticks per rotor turn (before the gearbox), counted over turns the way the
firmware does at 1 kHz (the simulation knows the true angle, so it counts the turns exactly; a real
counter does the same while no frame is lost), with ±`angle_noise_ticks` of uniform jitter.
Speed: integer rotor rpm. Current: integer driver units (full scale ↔ max current) with Gaussian
noise of `current_noise_units`. Temperature (GM6020 only): a first-order thermal model of the
copper losses. Decoding gives the cable's units back: length (paid out), speed, tension, current.
The motor's own sign follows `direction`: with direction 1, pulling cable in turns it forwards.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from spirob_fleet.motors import ENCODER_TICKS, MotorSpec

WINDING_RESISTANCE_OHM = {"GM6020": 1.8, "M2006": 0.5}
THERMAL_RESISTANCE_K_W = 4.0
THERMAL_TIME_S = 300.0
AMBIENT_C = 25.0


@dataclass(frozen=True, slots=True)
class Feedback:
    """One feedback frame per motor, as numpy arrays in driver units."""

    turns_ticks: np.ndarray  # multi-turn rotor angle in ticks (turns·8192 + angle)
    angle_ticks: np.ndarray  # 0…8191
    speed_rpm: np.ndarray  # rotor rpm
    current_units: np.ndarray  # driver units, ±full scale ↔ ±max current
    temp_c: np.ndarray  # NaN where the motor does not report it


class MotorSensors:
    """Encode the motor bank's state into feedback frames and decode them into cable units."""

    def __init__(self, specs: Sequence[MotorSpec], spool_radius_m: Sequence[float],
                 directions: Sequence[int], rng: np.random.Generator,
                 current_noise_units: float = 8.0, angle_noise_ticks: int = 1) -> None:
        self.gear = np.array([s.gear_ratio for s in specs], float)
        self.units_per_a = np.array([s.current_feedback_full_scale / s.max_current_a for s in specs])
        self.full_scale = np.array([s.current_feedback_full_scale for s in specs], float)
        self.kt_nm_a = np.array([s.torque_constant_nm_a for s in specs], float)
        self.reports_temp = np.array([s.reports_temperature for s in specs], bool)
        self.resistance_ohm = np.array([WINDING_RESISTANCE_OHM.get(s.name, 1.0) for s in specs])
        self.spool_radius_m = np.asarray(spool_radius_m, float)
        self.direction = np.asarray(directions, float)
        self.rng = rng
        self.current_noise_units = current_noise_units
        self.angle_noise_ticks = angle_noise_ticks
        self.temp_c = np.full(len(specs), AMBIENT_C)
        self._last_s: float | None = None

    def encode(self, angle_rad: np.ndarray, speed_rad_s: np.ndarray, current_a: np.ndarray,
               now_s: float) -> Feedback:
        """Feedback frames for spool angle/speed/current (payout positive) at time `now_s`."""
        motor_sign = -self.direction  # direction 1: pulling in (negative payout) turns the motor forwards
        rotor_ticks = motor_sign * angle_rad * self.gear * (ENCODER_TICKS / (2 * math.pi))
        if self.angle_noise_ticks:
            rotor_ticks = rotor_ticks + self.rng.integers(-self.angle_noise_ticks, self.angle_noise_ticks + 1,
                                                          size=rotor_ticks.shape)
        turns_ticks = np.floor(rotor_ticks).astype(np.int64)
        angle_ticks = np.mod(turns_ticks, ENCODER_TICKS)
        speed_rpm = np.rint(motor_sign * speed_rad_s * self.gear * 60 / (2 * math.pi)).astype(np.int64)
        noisy = motor_sign * current_a * self.units_per_a
        noisy = noisy + self.rng.normal(0.0, self.current_noise_units, size=noisy.shape)
        current_units = np.clip(np.rint(noisy), -self.full_scale, self.full_scale).astype(np.int64)
        self._heat(current_a, now_s)
        temp = np.where(self.reports_temp, np.round(self.temp_c), np.nan)
        return Feedback(turns_ticks, angle_ticks, speed_rpm, current_units, temp)

    def decode(self, fb: Feedback) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Cable units from feedback: length_m (paid out), speed_m_s, tension_n, current_a (motor's sense).

        As the dji_can backend decodes them: tension = direction·kt·i/r (negative when the motor
        pushes a slack spool out), current in the motor's own sense (with direction 1, pulling is +).
        """
        motor_sign = -self.direction
        r = self.spool_radius_m
        length_m = motor_sign * fb.turns_ticks * (2 * math.pi / ENCODER_TICKS) / self.gear * r
        speed_m_s = motor_sign * fb.speed_rpm * (2 * math.pi / 60) / self.gear * r
        current_a = fb.current_units / self.units_per_a
        tension_n = self.direction * current_a * self.kt_nm_a / r
        return length_m, speed_m_s, tension_n, current_a

    def _heat(self, current_a: np.ndarray, now_s: float) -> None:
        if self._last_s is None:
            self._last_s = now_s
            return
        dt = max(now_s - self._last_s, 0.0)
        self._last_s = now_s
        target = AMBIENT_C + THERMAL_RESISTANCE_K_W * self.resistance_ohm * current_a**2
        self.temp_c += (target - self.temp_c) * (1.0 - math.exp(-dt / THERMAL_TIME_S))
