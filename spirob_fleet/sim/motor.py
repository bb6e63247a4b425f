"""Models of the DJI motors and their firmware loops, stepped at 1 kHz inside the simulation.

Each motor turns a spool; everything here is at the spool (the gearbox output). Sign convention:
a positive angle, speed or torque pays cable out; pulling in is negative. The firmware modes are
those of the RoboMaster boards: current (torque), speed (a PI loop on the output speed) and
position (a P loop on the angle that feeds the speed loop), as the paper's terminals run them.

Electrical model: the current loop of the driver is much faster than 1 kHz, so the current
follows its command at once, clipped to ±max_current_a (pulling: also to the cable's max tension,
as the real terminal's loop does) and to the supply's torque-speed line (no current left at the
no-load speed: i_max·(1 ∓ ω/ω0), i.e. the stall current is taken equal to the driver's limit).
Friction is Coulomb (`friction_nm`, smoothed over 0.5 rad/s).

The per-tick code is a plain-float loop over the motors: a device has 2 or 3 of them, and numpy's
per-call cost on arrays that small is many times the arithmetic (measured for the 2-motor arm:
~120 µs per tick vectorised, ~3 µs as floats; see benchmarks/sim_speed.py for the whole overhead).
The state is exposed as numpy arrays for the tests.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from spirob_fleet.motors import MotorSpec

MODE_RELAXED = 0
MODE_CURRENT = 1
MODE_SPEED = 2
MODE_POSITION = 3

FRICTION_SMOOTHING_RAD_S = 0.5
"""Coulomb friction is tanh-smoothed over this speed so that it does not chatter at rest."""
INV_FRICTION_SMOOTHING = 1.0 / FRICTION_SMOOTHING_RAD_S
tanh = math.tanh


@dataclass(frozen=True, slots=True)
class LoopGains:
    """Firmware loop tuning, as bandwidths (rad/s), turned into gains per motor from its inertia."""

    speed_bandwidth_rad_s: float = 150.0
    speed_integral_rad_s: float = 30.0
    position_bandwidth_rad_s: float = 25.0


class MotorBank:
    """N motors with spools: firmware loops, current limits and spool state."""

    def __init__(self, specs: Sequence[MotorSpec], spool_radius_m: Sequence[float],
                 gains: LoopGains | None = None, max_pull_n: Sequence[float] | None = None) -> None:
        gains = gains or LoopGains()
        self.n = n = len(specs)
        self.specs = tuple(specs)
        self.kt = [s.torque_constant_nm_a for s in specs]
        self.imax = [s.max_current_a for s in specs]
        self.inertia = [s.rotor_inertia_kg_m2 for s in specs]
        self.friction = [s.friction_nm for s in specs]
        self.w0 = [s.max_speed_rpm * 2 * math.pi / 60 for s in specs]
        self.radius = [float(r) for r in spool_radius_m]
        pulls = [math.inf] * n if max_pull_n is None else [float(p) for p in max_pull_n]
        # the firmware never pulls harder than the cable's max tension (pulling is negative current)
        self.pull_limit = [min(self.imax[i], pulls[i] * self.radius[i] / self.kt[i]) for i in range(n)]
        # PI speed loop: the proportional gain puts the closed loop at the bandwidth for the rotor inertia
        self.kp = [gains.speed_bandwidth_rad_s * self.inertia[i] / self.kt[i] for i in range(n)]
        self.ki = [kp * gains.speed_integral_rad_s for kp in self.kp]
        self.kpos = [gains.position_bandwidth_rad_s] * n
        self.angle = [0.0] * n
        self.speed = [0.0] * n
        self.current = [0.0] * n
        self.integral = [0.0] * n
        self.mode = [MODE_RELAXED] * n
        self.setpoint = [0.0] * n  # A (current), rad/s (speed) or rad (position), at the spool
        self._const = [(self.kp[i], self.ki[i], self.kpos[i], self.w0[i], self.imax[i], self.pull_limit[i],
                        self.kt[i], self.friction[i], self.imax[i] / self.ki[i]) for i in range(n)]

    # --- arrays for sensors and tests ---------------------------------------------------------
    @property
    def angle_rad(self) -> np.ndarray:
        """Spool angles (rad, payout positive)."""
        return np.array(self.angle)

    @property
    def speed_rad_s(self) -> np.ndarray:
        """Spool speeds (rad/s, payout positive)."""
        return np.array(self.speed)

    @property
    def current_a(self) -> np.ndarray:
        """Motor currents (A, payout positive)."""
        return np.array(self.current)

    @property
    def inertia_kg_m2(self) -> np.ndarray:
        """Rotor inertia at the spool (kg·m²)."""
        return np.array(self.inertia)

    # --- commands and the tick ----------------------------------------------------------------
    def set_command(self, index: int, mode: int, setpoint: float) -> None:
        """Set one motor's firmware mode and setpoint (A, rad/s or rad at the spool)."""
        if mode != self.mode[index]:
            self.integral[index] = 0.0
        self.mode[index] = mode
        self.setpoint[index] = float(setpoint)

    def tick(self, i: int, dt_s: float) -> float:
        """Run motor i's firmware for one tick; returns its net spool torque (N·m, payout +)."""
        kp, ki, kpos, w_max, i_max, pull, kt, friction, windup = self._const[i]
        mode = self.mode[i]
        w = self.speed[i]
        if mode >= MODE_SPEED:
            if mode == MODE_POSITION:
                w_ref = kpos * (self.setpoint[i] - self.angle[i])
                w_ref = w_max if w_ref > w_max else -w_max if w_ref < -w_max else w_ref
            else:
                w_ref = self.setpoint[i]
            err = w_ref - w
            # anti-windup: the integral alone never asks for more than i_max
            integ = self.integral[i] + err * dt_s
            integ = windup if integ > windup else -windup if integ < -windup else integ
            self.integral[i] = integ
            cmd = kp * err + ki * integ
        elif mode == MODE_CURRENT:
            cmd = self.setpoint[i]
        else:
            cmd = 0.0
        # driver limit, the cable's pull limit and the torque-speed line of the supply
        ratio = w / w_max
        hi = i_max * (1.0 - ratio)
        hi = i_max if hi > i_max else -i_max if hi < -i_max else hi
        lo = -i_max * (1.0 + ratio)
        lo = -pull if lo < -pull else i_max if lo > i_max else lo
        cmd = hi if cmd > hi else lo if cmd < lo else cmd
        self.current[i] = cmd
        return kt * cmd - friction * tanh(w * INV_FRICTION_SMOOTHING)

    def spin_free(self, dt_s: float) -> None:
        """One tick of every spool turning on its own (no cable load): firmware, then J·dω/dt = τ."""
        for i in range(self.n):
            torque = self.tick(i, dt_s)
            self.speed[i] += dt_s * torque / self.inertia[i]
            self.angle[i] += dt_s * self.speed[i]
