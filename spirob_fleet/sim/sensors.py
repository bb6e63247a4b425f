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
NOISE_BATCH = 1024


@dataclass(frozen=True, slots=True)
class Feedback:
    """One feedback frame per motor (lists of ints, in driver units)."""

    turns_ticks: list[int]  # multi-turn rotor angle in ticks (turns·8192 + angle)
    angle_ticks: list[int]  # 0…8191
    speed_rpm: list[int]  # rotor rpm
    current_units: list[int]  # driver units, ±full scale ↔ ±max current
    temp_c: list[float]  # NaN where the motor does not report it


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
        self.temp_c = [AMBIENT_C] * len(specs)
        self._last_s: float | None = None
        # plain-float copies for the per-poll code
        self._gear = self.gear.tolist()
        self._units_per_a = self.units_per_a.tolist()
        self._full_scale = [int(v) for v in self.full_scale]
        self._kt = self.kt_nm_a.tolist()
        self._reports_temp = self.reports_temp.tolist()
        self._radius = self.spool_radius_m.tolist()
        self._direction = [int(v) for v in self.direction]
        self._resistance = self.resistance_ohm.tolist()
        self._consts = [
            (-d, g * ENCODER_TICKS / (2 * math.pi), g * 60 / (2 * math.pi), upa, fs,
             2 * math.pi / ENCODER_TICKS / g * r, 2 * math.pi / 60 / g * r, d * kt / r, rep)
            for d, g, upa, fs, r, kt, rep in zip(self._direction, self._gear, self._units_per_a,
                                                 self._full_scale, self._radius, self._kt, self._reports_temp,
                                                 strict=True)]
        self._uniforms: list[float] = []  # noise drawn from `rng` in batches (a draw per call costs µs)
        self._normals: list[float] = []

    def encode(self, angle_rad: Sequence[float], speed_rad_s: Sequence[float], current_a: Sequence[float],
               now_s: float) -> Feedback:
        """Feedback frames for spool angle/speed/current (payout positive) at time `now_s`."""
        n = len(self.gear)
        k = self.angle_noise_ticks  # uniform integer jitter in [-k, k]
        sigma = self.current_noise_units
        turns, angles, rpms, units = [], [], [], []
        ticks_per_rad = ENCODER_TICKS / (2 * math.pi)
        for i in range(n):
            jitter = math.floor(self._uniform() * (2 * k + 1)) - k if k else 0
            noise = sigma * self._normal() if sigma else 0.0
            sign = -self._direction[i]  # direction 1: pulling in (negative payout) turns the motor forwards
            g = self._gear[i]
            ticks = math.floor(sign * angle_rad[i] * g * ticks_per_rad + jitter)
            turns.append(ticks)
            angles.append(ticks % ENCODER_TICKS)
            rpms.append(round(sign * speed_rad_s[i] * g * 60 / (2 * math.pi)))
            fs = self._full_scale[i]
            raw = round(sign * current_a[i] * self._units_per_a[i] + noise)
            units.append(fs if raw > fs else -fs if raw < -fs else raw)
        self._heat(current_a, now_s)
        temp = [float(round(self.temp_c[i])) if self._reports_temp[i] else math.nan for i in range(n)]
        return Feedback(turns, angles, rpms, units, temp)

    def read(self, angle_rad: Sequence[float], speed_rad_s: Sequence[float], current_a: Sequence[float],
             now_s: float) -> list[tuple[float, float, float, float, float]]:
        """encode() then decode() in one pass: (length_m, speed_m_s, tension_n, current_a, temp_c) per motor.

        The same quantisation and the same noise draws as the two steps, for the per-poll path.
        """
        k = self.angle_noise_ticks
        sigma = self.current_noise_units
        self._heat(current_a, now_s)
        out = []
        for i, (sign, tick_scale, rpm_scale, units_per_a, fs, m_per_tick, m_s_per_rpm, tension_per_a,
                reports) in enumerate(self._consts):
            jitter = math.floor(self._uniform() * (2 * k + 1)) - k if k else 0
            noise = sigma * self._normal() if sigma else 0.0
            ticks = math.floor(sign * angle_rad[i] * tick_scale + jitter)
            rpm = round(sign * speed_rad_s[i] * rpm_scale)
            raw = round(sign * current_a[i] * units_per_a + noise)
            raw = fs if raw > fs else -fs if raw < -fs else raw
            current = raw / units_per_a
            temp = float(round(self.temp_c[i])) if reports else math.nan
            out.append((sign * ticks * m_per_tick, sign * rpm * m_s_per_rpm, current * tension_per_a, current,
                        temp))
        return out

    def decode(self, fb: Feedback) -> tuple[list[float], list[float], list[float], list[float]]:
        """Cable units from feedback: length_m (paid out), speed_m_s, tension_n, current_a (motor's sense).

        As the dji_can backend decodes them: tension = direction·kt·i/r (negative when the motor
        pushes a slack spool out), current in the motor's own sense (with direction 1, pulling is +).
        """
        lengths, speeds, tensions, currents = [], [], [], []
        for i in range(len(self._gear)):
            d, g, r = self._direction[i], self._gear[i], self._radius[i]
            lengths.append(-d * fb.turns_ticks[i] * (2 * math.pi / ENCODER_TICKS) / g * r)
            speeds.append(-d * fb.speed_rpm[i] * (2 * math.pi / 60) / g * r)
            current = fb.current_units[i] / self._units_per_a[i]
            currents.append(current)
            tensions.append(d * current * self._kt[i] / r)
        return lengths, speeds, tensions, currents

    def _uniform(self) -> float:
        if not self._uniforms:
            self._uniforms = self.rng.random(NOISE_BATCH).tolist()
        return self._uniforms.pop()

    def _normal(self) -> float:
        if not self._normals:
            self._normals = self.rng.standard_normal(NOISE_BATCH).tolist()
        return self._normals.pop()

    def _heat(self, current_a: Sequence[float], now_s: float) -> None:
        if self._last_s is None:
            self._last_s = now_s
            return
        dt = max(now_s - self._last_s, 0.0)
        self._last_s = now_s
        blend = 1.0 - math.exp(-dt / THERMAL_TIME_S)
        for i, current in enumerate(current_a):
            target = AMBIENT_C + THERMAL_RESISTANCE_K_W * self._resistance[i] * current * current
            self.temp_c[i] += (target - self.temp_c[i]) * blend
