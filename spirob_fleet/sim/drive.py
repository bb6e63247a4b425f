"""Couple the motors to the arm's tendons: spools that pull, go slack, and are back-driven.

A cable can only pull. While a cable is taut its spool is rigidly tied to it: the spool's paid-out
length equals the tendon's growth since the start, the rotor inertia rides on the tendon as
armature (J / r² split over the cables the spool winds), and the motor's net torque acts on the
tendon as a force. When the motor pushes towards paying out faster than the arm follows, the
cable goes slack: no force on the tendon, and the spool turns on its own (J dω/dt = τ). It is taut
again as soon as the tendon has grown to what the spool paid out. A spool that winds several
cables (the array gripper's groups) shares its tension equally between them (a load-balancing
winding) and reports their mean length.

`step(dt_s)` runs before each `mj_step`; it is a plain-float loop (see spirob_fleet.sim.motor).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from spirob_fleet.sim.motor import MotorBank

TAUT_TOLERANCE_M = 1e-7


class CableDrive:
    """The spools of one device, on the tendons `tendon_ids[m]` through actuators `actuator_ids[m]`."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, bank: MotorBank,
                 tendon_ids: Sequence[Sequence[int]], actuator_ids: Sequence[Sequence[int]]) -> None:
        n = bank.n
        if len(tendon_ids) != n or len(actuator_ids) != n:
            raise ValueError("one list of tendons and actuators per motor")
        self.bank = bank
        self.tendon_ids = [[int(t) for t in tids] for tids in tendon_ids]
        self.actuator_ids = [[int(a) for a in aids] for aids in actuator_ids]
        self._armature = [bank.inertia[m] / bank.radius[m] ** 2 / len(self.tendon_ids[m]) for m in range(n)]
        self.slack = [False] * n
        self.tension = [0.0] * n
        self.model, self.data = model, data
        self.zero_m = [self._mean(data.ten_length, m) for m in range(n)]
        self.rebind(model, data)

    def rebind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Point at a (re)compiled model/data (same tendons and actuators, objects added or removed)."""
        self.model, self.data = model, data
        self._ten_length = data.ten_length
        self._ten_velocity = data.ten_velocity
        self._ctrl = data.ctrl
        bank = self.bank
        self._plan = [(tuple(self.tendon_ids[m]), tuple(self.actuator_ids[m]), self.zero_m[m], bank.radius[m],
                       bank.inertia[m]) for m in range(bank.n)]
        self._set_armature()

    @property
    def tension_n(self) -> np.ndarray:
        """Cable tension each spool applies (N), 0 when slack."""
        return np.array(self.tension)

    def cable_length_m(self) -> np.ndarray:
        """Geometric paid-out length of each motor's cable(s) since the start (m)."""
        return np.array([self._mean(self._ten_length, m) - self.zero_m[m] for m in range(self.bank.n)])

    def _mean(self, values: np.ndarray, m: int) -> float:
        tids = self.tendon_ids[m]
        if len(tids) == 1:
            return float(values[tids[0]])
        return float(sum(values[t] for t in tids)) / len(tids)

    def step(self, dt_s: float) -> None:
        """One motor tick: sync taut spools to their cables, run the firmware, apply the forces."""
        bank = self.bank
        length, velocity, ctrl = self._ten_length, self._ten_velocity, self._ctrl
        angle, speed = bank.angle, bank.speed
        slack, tension, tick = self.slack, self.tension, bank.tick
        changed = False
        for m, (tids, aids, zero, r, inertia) in enumerate(self._plan):
            if len(tids) == 1:
                t = tids[0]
                e = length[t] - zero
                e_dot = velocity[t]
            else:
                k = len(tids)
                e = sum([length[t] for t in tids]) / k - zero
                e_dot = sum([velocity[t] for t in tids]) / k
            is_slack = slack[m]
            if is_slack and angle[m] * r <= e + TAUT_TOLERANCE_M:  # the arm took up the slack
                is_slack = slack[m] = False
                changed = True
            if not is_slack:
                angle[m] = e / r
                speed[m] = e_dot / r
            torque = tick(m, dt_s)
            if not is_slack and torque > 0.0:  # pushing cable out faster than the arm takes it
                is_slack = slack[m] = True
                changed = True
            if is_slack:
                tension[m] = 0.0
                speed[m] += dt_s * torque / inertia
                angle[m] += dt_s * speed[m]
                for a in aids:
                    ctrl[a] = 0.0
            else:
                force = torque / r
                tension[m] = -force
                share = force / len(aids)
                for a in aids:
                    ctrl[a] = share
        if changed:
            self._set_armature()

    def _set_armature(self) -> None:
        arm = self.model.tendon_armature
        for m, tids in enumerate(self.tendon_ids):
            value = 0.0 if self.slack[m] else self._armature[m]
            for t in tids:
                arm[t] = value
