"""Couple the motor bank to the arm's tendons: spools that pull, go slack, and are back-driven.

A cable can only pull. While a cable is taut its spool is rigidly tied to it: the spool's paid-out
length equals the tendon's growth since the start, the rotor inertia rides on the tendon as
armature (J / r² split over the cables the spool winds), and the motor's net torque acts on the
tendon as a force. When the motor pushes towards paying out faster than the arm follows, the
cable goes slack: no force on the tendon, and the spool turns on its own (J dω/dt = τ). It is taut
again as soon as the tendon has grown to what the spool paid out. A spool that winds several
cables (the array gripper's groups) shares its tension equally between them (a load-balancing
winding) and reports their mean length.

`step(dt_s)` runs before each `mj_step`; it touches only preallocated numpy arrays.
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
        self.model = model
        self.data = data
        self.tendon_ids = [list(t) for t in tendon_ids]
        flat_act = [a for acts in actuator_ids for a in acts]
        self._act_lo, self._act_hi = min(flat_act), max(flat_act) + 1
        if self._act_hi - self._act_lo != len(flat_act):
            raise ValueError("a device's actuators must be contiguous")
        # averaging matrix: motor m sees the mean of its tendons; each tendon carries 1/n of the force
        self._avg = np.zeros((n, model.ntendon))
        self._split = np.zeros((len(flat_act), n))
        for m, (tids, aids) in enumerate(zip(self.tendon_ids, actuator_ids, strict=True)):
            for t, a in zip(tids, aids, strict=True):
                self._avg[m, t] = 1.0 / len(tids)
                self._split[a - self._act_lo, m] = 1.0 / len(tids)
        r = bank.spool_radius_m
        self._armature = np.array([bank.inertia_kg_m2[m] / r[m] ** 2 / len(self.tendon_ids[m])
                                   for m in range(n)])
        self._ten_length = data.ten_length
        self._ten_velocity = data.ten_velocity
        self._ctrl = data.ctrl[self._act_lo:self._act_hi]
        self.slack = np.zeros(n, dtype=bool)
        self.tension_n = np.zeros(n)
        self.zero_m = self._avg @ self._ten_length
        self._set_armature(self.slack)

    def rebind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Point at a recompiled model/data (same tendons and actuators, objects added or removed)."""
        self.model, self.data = model, data
        self._ten_length = data.ten_length
        self._ten_velocity = data.ten_velocity
        self._ctrl = data.ctrl[self._act_lo:self._act_hi]
        self._set_armature(self.slack)

    def cable_length_m(self) -> np.ndarray:
        """Geometric paid-out length of each motor's cable(s) since the start (m)."""
        return self._avg @ self._ten_length - self.zero_m

    def step(self, dt_s: float) -> None:
        """One motor tick: sync taut spools to their cables, run the firmware, apply the forces."""
        bank = self.bank
        r = bank.spool_radius_m
        e = self._avg @ self._ten_length
        e -= self.zero_m
        e_dot = self._avg @ self._ten_velocity
        was_slack = self.slack.copy()
        slack = self.slack
        slack &= bank.angle_rad * r > e + TAUT_TOLERANCE_M  # the arm has taken up the slack: taut again
        taut = ~slack
        np.copyto(bank.angle_rad, e / r, where=taut)
        np.copyto(bank.speed_rad_s, e_dot / r, where=taut)
        bank.update_current(dt_s)
        torque = bank.torque_nm()
        slack |= taut & (torque > 0.0)  # pushing cable out faster than the arm takes it: it goes slack
        force = np.where(slack, 0.0, torque / r)
        self.tension_n = -force
        self._ctrl[:] = self._split @ force
        # free spools turn on their own
        free_acc = torque / bank.inertia_kg_m2
        np.copyto(bank.speed_rad_s, bank.speed_rad_s + dt_s * free_acc, where=slack)
        np.copyto(bank.angle_rad, bank.angle_rad + dt_s * bank.speed_rad_s, where=slack)
        if (slack != was_slack).any():
            self._set_armature(slack)

    def _set_armature(self, slack: np.ndarray) -> None:
        arm = self.model.tendon_armature
        for m, tids in enumerate(self.tendon_ids):
            value = 0.0 if slack[m] else self._armature[m]
            for t in tids:
                arm[t] = value
