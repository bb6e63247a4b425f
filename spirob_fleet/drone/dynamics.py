"""Multirotor dynamics for the built-in vehicle simulator: a point mass with a lagged attitude,
flown by a position → velocity → attitude/thrust cascade (the shape of ArduPilot's and PX4's
position controllers), under Ornstein-Uhlenbeck wind gusts, with a seeded RNG.

Frames: NED (x north, y east, z down, metres) relative to home on the ground; attitude as
ZYX Euler roll/pitch/yaw in radians (body FRD). Plain floats in the loop: it runs at ≥ 200 Hz.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

G_M_S2 = 9.80665


@dataclass(frozen=True, slots=True)
class AirframeParams:
    """Physical and controller constants of the simulated copter (a 2.5 kg quad by default)."""

    mass_kg: float = 2.5
    thrust_to_weight: float = 2.2
    drag_n_s_m: float = 0.8  # linear aerodynamic drag against the air's relative velocity
    attitude_tau_s: float = 0.08  # first-order lag of the attitude loop
    yaw_rate_max_rad_s: float = math.radians(90.0)
    tilt_max_rad: float = math.radians(35.0)
    speed_max_h_m_s: float = 5.0
    climb_max_m_s: float = 2.5
    descent_max_m_s: float = 1.5
    kp_pos: float = 1.2
    kp_vel_h: float = 3.0
    ki_vel_h: float = 0.8
    kp_vel_z: float = 4.0
    ki_vel_z: float = 2.0
    accel_max_m_s2: float = 6.0
    battery_cells: int = 4
    battery_capacity_mah: float = 5000.0


@dataclass(slots=True)
class Target:
    """What the position controller tracks: a NED position, an optional velocity feed-forward, a yaw."""

    position_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_ned_m_s: tuple[float, float, float] | None = None  # alone (position None) → velocity control
    position_enabled: bool = True
    yaw_rad: float | None = None
    yaw_rate_max_rad_s: float | None = None
    climb_max_m_s: float | None = None
    descent_max_m_s: float | None = None


@dataclass(slots=True)
class Multirotor:
    """The copter's true state, its wind, payload and battery, stepped by `step(dt_s, target, motors_on)`."""

    params: AirframeParams = field(default_factory=AirframeParams)
    seed: int = 0
    gust_m_s: float = 1.0
    gust_tau_s: float = 2.0
    mean_wind_ne_m_s: tuple[float, float] = (0.0, 0.0)
    position_noise_m: float = 0.02
    pos: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    vel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    yaw_rate: float = 0.0
    thrust_n: float = 0.0
    on_ground: bool = True
    payload_mass_kg: float = 0.0
    payload_force_ned_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    used_mah: float = 0.0
    current_a: float = 0.0
    time_s: float = 0.0
    _wind: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    _est_err: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    _i_vel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    _rng: random.Random = field(init=False)

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)
        self._wind = [self.mean_wind_ne_m_s[0], self.mean_wind_ne_m_s[1], 0.0]

    # --- what the autopilot "knows" (its EKF estimate: truth plus a slowly wandering error) ---
    def estimate_ned_m(self) -> tuple[float, float, float]:
        """Estimated position (truth plus correlated estimation noise)."""
        return (
            self.pos[0] + self._est_err[0],
            self.pos[1] + self._est_err[1],
            self.pos[2] + self._est_err[2],
        )

    def set_payload(
        self, mass_kg: float = 0.0, force_ned_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> None:
        """Hang a mass under the copter and/or push it with an external force (NED newtons)."""
        if not (0.0 <= mass_kg <= 3.0 * self.params.mass_kg) or not all(
            math.isfinite(f) for f in force_ned_n
        ):
            raise ValueError(
                f"payload mass {mass_kg} kg must be within 0..{3 * self.params.mass_kg} kg "
                "and the force finite"
            )
        self.payload_mass_kg = float(mass_kg)
        self.payload_force_ned_n = (float(force_ned_n[0]), float(force_ned_n[1]), float(force_ned_n[2]))

    def battery_v(self) -> float:
        """Pack voltage: 4.2 V/cell full to 3.5 V/cell empty, with a sag under load."""
        remaining = self.battery_remaining()
        cells = self.params.battery_cells
        return cells * (3.5 + 0.7 * remaining) - 0.01 * self.current_a

    def battery_remaining(self) -> float:
        """Fraction of capacity left (0..1)."""
        return max(0.0, 1.0 - self.used_mah / self.params.battery_capacity_mah)

    def reset_controller(self) -> None:
        """Forget the velocity integrators (on disarm or touchdown)."""
        self._i_vel = [0.0, 0.0, 0.0]

    def step(self, dt_s: float, target: Target, motors_on: bool) -> None:
        """Advance the world by dt_s: wind, estimate noise, controller, forces, ground contact."""
        p = self.params
        self._step_noise(dt_s)
        if motors_on:
            acc_sp, yaw_sp = self._controller(dt_s, target)
            self._attitude_from_accel(acc_sp, yaw_sp, target, dt_s)
        else:
            self.thrust_n = 0.0
            self.reset_controller()
            self.roll += (0.0 - self.roll) * min(1.0, dt_s / p.attitude_tau_s)
            self.pitch += (0.0 - self.pitch) * min(1.0, dt_s / p.attitude_tau_s)
            self.yaw_rate = 0.0
        self._integrate(dt_s)
        hover_n = (p.mass_kg + self.payload_mass_kg) * G_M_S2
        self.current_a = 0.8 + 25.0 * (self.thrust_n / max(hover_n, 1e-6)) ** 1.5 if motors_on else 0.3
        self.used_mah += self.current_a * dt_s / 3.6
        self.time_s += dt_s

    def _step_noise(self, dt_s: float) -> None:
        a = dt_s / self.gust_tau_s
        s = self.gust_m_s * math.sqrt(2.0 * a)
        gauss = self._rng.gauss
        n = [gauss(0.0, 1.0) for _ in range(6)]
        mean = (self.mean_wind_ne_m_s[0], self.mean_wind_ne_m_s[1], 0.0)
        for i in range(3):
            scale = 0.3 if i == 2 else 1.0
            self._wind[i] += -(self._wind[i] - mean[i]) * a + scale * s * n[i]
        b = dt_s / 1.0  # estimation error wanders with a 1 s correlation time
        e = self.position_noise_m * math.sqrt(2.0 * b)
        for i in range(3):
            self._est_err[i] += -self._est_err[i] * b + e * n[3 + i]

    def _controller(self, dt_s: float, t: Target) -> tuple[tuple[float, float, float], float]:
        p = self.params
        est = self.estimate_ned_m()
        if t.position_enabled:
            vsp = [p.kp_pos * (t.position_ned_m[i] - est[i]) for i in range(3)]
            if t.velocity_ned_m_s is not None:
                vsp = [vsp[i] + t.velocity_ned_m_s[i] for i in range(3)]
        else:
            vsp = list(t.velocity_ned_m_s or (0.0, 0.0, 0.0))
        h = math.hypot(vsp[0], vsp[1])
        if h > p.speed_max_h_m_s:
            vsp[0] *= p.speed_max_h_m_s / h
            vsp[1] *= p.speed_max_h_m_s / h
        climb = t.climb_max_m_s or p.climb_max_m_s
        descent = t.descent_max_m_s or p.descent_max_m_s
        vsp[2] = min(max(vsp[2], -climb), descent)
        acc = [0.0, 0.0, 0.0]
        for i in range(3):
            kp, ki = (p.kp_vel_z, p.ki_vel_z) if i == 2 else (p.kp_vel_h, p.ki_vel_h)
            err = vsp[i] - self.vel[i]
            if not self.on_ground:
                self._i_vel[i] = min(
                    max(self._i_vel[i] + ki * err * dt_s, -p.accel_max_m_s2), p.accel_max_m_s2
                )
            acc[i] = min(max(kp * err + self._i_vel[i], -p.accel_max_m_s2), p.accel_max_m_s2)
        yaw_sp = self.yaw if t.yaw_rad is None else t.yaw_rad
        return (acc[0], acc[1], acc[2]), yaw_sp

    def _attitude_from_accel(
        self, acc: tuple[float, float, float], yaw_sp: float, t: Target, dt_s: float
    ) -> None:
        p = self.params
        # force per nominal mass the rotors must give: a - g (NED, g points down = +z)
        fx, fy, fz = acc[0], acc[1], acc[2] - G_M_S2
        fz = min(fz, -0.1 * G_M_S2)  # never ask for thrust pointing down
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        f_fwd = cy * fx + sy * fy
        f_right = -sy * fx + cy * fy
        pitch_sp = math.atan2(-f_fwd, -fz)  # nose down (negative pitch) to accelerate forward
        roll_sp = math.atan2(f_right * math.cos(pitch_sp), -fz)  # right wing down to go right
        pitch_sp = min(max(pitch_sp, -p.tilt_max_rad), p.tilt_max_rad)
        roll_sp = min(max(roll_sp, -p.tilt_max_rad), p.tilt_max_rad)
        k = min(1.0, dt_s / p.attitude_tau_s)
        self.roll += (roll_sp - self.roll) * k
        self.pitch += (pitch_sp - self.pitch) * k
        yaw_err = math.atan2(math.sin(yaw_sp - self.yaw), math.cos(yaw_sp - self.yaw))
        rate_max = t.yaw_rate_max_rad_s or p.yaw_rate_max_rad_s
        self.yaw_rate = min(max(2.0 * yaw_err, -rate_max), rate_max)
        self.yaw = math.atan2(
            math.sin(self.yaw + self.yaw_rate * dt_s), math.cos(self.yaw + self.yaw_rate * dt_s)
        )
        tilt = max(math.cos(self.roll) * math.cos(self.pitch), 0.3)
        self.thrust_n = min(p.mass_kg * -fz / tilt, p.thrust_to_weight * p.mass_kg * G_M_S2)

    def body_z_ned(self) -> tuple[float, float, float]:
        """The body's z axis (down through the belly) in NED."""
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        return (cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr)

    def _integrate(self, dt_s: float) -> None:
        p = self.params
        m = p.mass_kg + self.payload_mass_kg
        zb = self.body_z_ned()
        f = [
            -self.thrust_n * zb[i]
            + p.drag_n_s_m * (self._wind[i] - self.vel[i])
            + self.payload_force_ned_n[i]
            for i in range(3)
        ]
        f[2] += m * G_M_S2
        for i in range(3):
            self.vel[i] += f[i] / m * dt_s
            self.pos[i] += self.vel[i] * dt_s
        if self.pos[2] >= 0.0:
            self.pos[2] = 0.0
            if self.vel[2] >= 0.0 or self.thrust_n < m * G_M_S2:
                self.vel = [0.0, 0.0, 0.0]  # ground friction holds it
                self.on_ground = True
        else:
            self.on_ground = False

    def speed_m_s(self) -> float:
        """Magnitude of the velocity."""
        return math.sqrt(sum(v * v for v in self.vel))
