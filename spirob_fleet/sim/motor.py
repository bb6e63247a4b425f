"""Vectorised models of the DJI motors and their firmware loops, stepped at 1 kHz inside the simulation.

Each motor turns a spool; everything here is at the spool (the gearbox output). Sign convention:
a positive angle, speed or torque pays cable out; pulling in is negative. The firmware modes are
those of the RoboMaster boards: current (torque), speed (a PI loop on the output speed) and
position (a P loop on the angle that feeds the speed loop), as the paper's terminals run them.

Electrical model: the current loop of the driver is much faster than 1 kHz, so the current
follows its command at once, clipped to ±max_current_a (pulling: also to the cable's max tension,
as the real terminal's loop does) and to the supply's torque-speed line
(no current left at the no-load speed: i_max·(1 ∓ ω/ω0), i.e. the stall current is taken equal to
the driver's current limit). Friction is Coulomb (`friction_nm`, smoothed over 0.5 rad/s).
Arrays hold one entry per motor; the step allocates nothing it can reuse.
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


@dataclass(frozen=True, slots=True)
class LoopGains:
    """Firmware loop tuning, as bandwidths (rad/s), turned into gains per motor from its inertia."""

    speed_bandwidth_rad_s: float = 150.0
    speed_integral_rad_s: float = 30.0
    position_bandwidth_rad_s: float = 25.0


class MotorBank:
    """N motors with spools: firmware loops, current limits and spool dynamics, as numpy arrays."""

    def __init__(self, specs: Sequence[MotorSpec], spool_radius_m: Sequence[float],
                 gains: LoopGains | None = None, load_inertia_kg_m2: Sequence[float] | None = None,
                 max_pull_n: Sequence[float] | None = None) -> None:
        gains = gains or LoopGains()
        n = len(specs)
        self.n = n
        self.specs = tuple(specs)
        self.kt_nm_a = np.array([s.torque_constant_nm_a for s in specs], float)
        self.max_current_a = np.array([s.max_current_a for s in specs], float)
        self.inertia_kg_m2 = np.array([s.rotor_inertia_kg_m2 for s in specs], float)
        self.friction_nm = np.array([s.friction_nm for s in specs], float)
        self.no_load_rad_s = np.array([s.max_speed_rpm * 2 * math.pi / 60 for s in specs], float)
        self.spool_radius_m = np.asarray(spool_radius_m, float).copy()
        # the firmware never pulls harder than the cable's max tension (pulling is negative current)
        pull_a = self.max_current_a if max_pull_n is None else \
            np.minimum(self.max_current_a, np.asarray(max_pull_n, float) * self.spool_radius_m / self.kt_nm_a)
        self.pull_limit_a = np.asarray(pull_a, float)
        load = np.zeros(n) if load_inertia_kg_m2 is None else np.asarray(load_inertia_kg_m2, float)
        j_total = self.inertia_kg_m2 + load
        # PI speed loop: proportional gain puts the closed loop at the bandwidth for the rotor inertia.
        self.kp_a_per_rad_s = gains.speed_bandwidth_rad_s * j_total / self.kt_nm_a
        self.ki_a_per_rad = self.kp_a_per_rad_s * gains.speed_integral_rad_s
        self.kpos_per_s = np.full(n, gains.position_bandwidth_rad_s)
        # state
        self.angle_rad = np.zeros(n)
        self.speed_rad_s = np.zeros(n)
        self.current_a = np.zeros(n)
        self.integral_rad = np.zeros(n)
        # commands
        self.mode = np.zeros(n, dtype=np.int64)
        self.setpoint = np.zeros(n)  # A (current), rad/s (speed) or rad (position), at the spool
        self._tmp = np.zeros(n)

    def set_command(self, index: int, mode: int, setpoint: float) -> None:
        """Set one motor's firmware mode and setpoint (A, rad/s or rad at the spool)."""
        if mode != self.mode[index]:
            self.integral_rad[index] = 0.0
        self.mode[index] = mode
        self.setpoint[index] = setpoint

    def update_current(self, dt_s: float) -> np.ndarray:
        """Run the firmware loops for one tick from the present angle/speed; returns the current (A)."""
        mode = self.mode
        w = self.speed_rad_s
        w_max = self.no_load_rad_s
        # speed reference: the setpoint, or the position loop's output
        w_ref = np.where(mode == MODE_POSITION,
                         np.clip(self.kpos_per_s * (self.setpoint - self.angle_rad), -w_max, w_max),
                         self.setpoint)
        err = w_ref - w
        looped = mode >= MODE_SPEED
        integ = self.integral_rad
        integ += np.where(looped, err * dt_s, 0.0)
        # anti-windup: the integral alone never asks for more than the current limit
        lim = self.max_current_a / np.maximum(self.ki_a_per_rad, 1e-12)
        np.clip(integ, -lim, lim, out=integ)
        cmd = np.where(looped, self.kp_a_per_rad_s * err + self.ki_a_per_rad * integ,
                       np.where(mode == MODE_CURRENT, self.setpoint, 0.0))
        # driver limit and the torque-speed line of the supply
        i_max = self.max_current_a
        ratio = w / w_max
        hi = np.clip(i_max * (1.0 - ratio), -i_max, i_max)
        lo = np.clip(-i_max * (1.0 + ratio), -self.pull_limit_a, i_max)
        np.clip(cmd, lo, hi, out=self.current_a)
        return self.current_a

    def torque_nm(self) -> np.ndarray:
        """Net torque on the spool (payout positive): motor torque minus Coulomb friction."""
        fric = self.friction_nm * np.tanh(self.speed_rad_s / FRICTION_SMOOTHING_RAD_S)
        return self.kt_nm_a * self.current_a - fric

    def holding_angle(self, index: int) -> float:
        """The present spool angle of one motor (rad), for a position hold."""
        return float(self.angle_rad[index])

