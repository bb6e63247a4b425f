"""Ideal actuators with no physics (like ros2_control's mock GenericSystem), so the agent stack runs fast.

Each cable is a first-order system. The arm's elastic layer is a spring on the cable: pulling the
cable in below its rest length takes tension `stiffness_n_m · (rest_length_m − length_m)`; beyond
an optional contact length the spring stiffens (an object in the way), which raises the motor
current the way a real contact does. The motor current is `tension · spool_radius / torque_constant`.
The motor cannot pull harder than the cable's `max_tension_n`: there the cable stalls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pydantic import BaseModel, ConfigDict, Field

from spirob_fleet.cable.group import CableGroupBase
from spirob_fleet.cable.models import CableMode, CableReading
from spirob_fleet.device_config import DeviceConfig
from spirob_fleet.errors import ConfigError
from spirob_fleet.motors import MOTORS

AMBIENT_TEMP_C = 25.0
HEATING_C_PER_A2 = 0.5
"""Steady-state temperature rise per A² of motor current (an ideal motor heats a little)."""


class IdealOptions(BaseModel):
    """Options of the `ideal` backend (under `backends: {ideal: {...}}` in a device file)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    time_constant_s: float = Field(0.02, gt=0, le=10, description="first-order lag of every loop")
    stiffness_n_m: float = Field(500.0, gt=0, description="elastic layer seen by the cable")
    rest_length_m: float = Field(0.0, description="length at which the cable goes slack")
    start_length_m: float | None = Field(None, description="initial length (default: rest length)")
    contact_length_m: dict[str, float] = Field(
        default_factory=dict, description="per cable: below this length an object stiffens the spring"
    )
    contact_stiffness_n_m: float = Field(5000.0, gt=0)


class IdealCableGroup(CableGroupBase):
    """A cable group whose cables follow their setpoints through a first-order lag."""

    def __init__(self, config: DeviceConfig, options: IdealOptions) -> None:
        super().__init__(config.group_info())
        self._opts = options
        n = len(config.cables)
        start = options.rest_length_m if options.start_length_m is None else options.start_length_m
        self._length = [start] * n
        self._speed = [0.0] * n
        self._tension = [0.0] * n
        self._temp = [AMBIENT_TEMP_C] * n
        self._mode = [CableMode.RELAXED] * n
        self._target = [0.0] * n
        self._last_s: float | None = None
        self._amps_per_n = []
        for c in config.cables:
            spec = MOTORS[c.motor] if c.motor else None
            self._amps_per_n.append(c.spool_radius_m / spec.torque_constant_nm_a if spec else 0.0)
        self._contact = [options.contact_length_m.get(c.name) for c in config.cables]
        self._limits = [c.limits for c in config.cables]
        self._temp_known = [bool(c.motor and MOTORS[c.motor].reports_temperature) for c in config.cables]
        self._stall_m = [self._stall_length_m(i) for i in range(n)]
        self._force_goal_m = [options.rest_length_m] * n

    def _spring_n(self, i: int, length_m: float) -> float:
        o = self._opts
        tension = o.stiffness_n_m * max(0.0, o.rest_length_m - length_m)
        contact = self._contact[i]
        if contact is not None and length_m < contact:
            tension += o.contact_stiffness_n_m * (contact - length_m)
        return tension

    def _stall_length_m(self, i: int) -> float:
        """Shortest length the motor can hold at max tension (bisection on the monotone spring)."""
        limit_n = self._limits[i].max_tension_n
        hi = self._opts.rest_length_m
        lo = hi - limit_n / self._opts.stiffness_n_m
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if self._spring_n(i, mid) > limit_n:
                lo = mid
            else:
                hi = mid
        return hi

    def _length_for_tension(self, i: int, tension_n: float) -> float:
        if tension_n <= 0.0:
            return self._opts.rest_length_m
        hi = self._opts.rest_length_m
        lo = hi - tension_n / self._opts.stiffness_n_m
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if self._spring_n(i, mid) > tension_n:
                lo = mid
            else:
                hi = mid
        return hi

    # --- CableGroupBase hooks -------------------------------------------------------------------
    def _apply(self, index: int, mode: CableMode, setpoint: float) -> None:
        self._mode[index] = mode
        self._target[index] = setpoint
        if mode is CableMode.FORCE:
            self._force_goal_m[index] = self._length_for_tension(index, setpoint)

    def _advance(self, now_s: float) -> None:
        if self._last_s is None:
            self._last_s = now_s
        dt = now_s - self._last_s
        self._last_s = now_s
        if dt <= 0.0:
            return
        alpha = 1.0 - math.exp(-dt / self._opts.time_constant_s)
        for i in range(len(self._length)):
            self._step(i, dt, alpha)

    def _step(self, i: int, dt: float, alpha: float) -> None:
        limits = self._limits[i]
        mode = self._mode[i]
        old = self._length[i]
        if mode is CableMode.SPEED:
            speed = self._speed[i] + alpha * (self._target[i] - self._speed[i])
            length = old + speed * dt
        else:
            if mode is CableMode.POSITION:
                goal = self._target[i]
            elif mode is CableMode.FORCE:
                goal = self._force_goal_m[i]
            else:
                goal = self._opts.rest_length_m if old < self._opts.rest_length_m else old
            length = old + alpha * (goal - old)
            if mode is not CableMode.RELAXED:
                max_step = limits.max_speed_m_s * dt
                length = min(max(length, old - max_step), old + max_step)
        length = min(max(length, limits.min_length_m), limits.max_length_m)
        if mode is not CableMode.RELAXED:
            length = max(length, self._stall_m[i])
        self._speed[i] = (length - old) / dt
        self._length[i] = length
        self._tension[i] = 0.0 if mode is CableMode.RELAXED else self._spring_n(i, length)
        current = self._tension[i] * self._amps_per_n[i]
        settle = AMBIENT_TEMP_C + HEATING_C_PER_A2 * current * current
        self._temp[i] += (1.0 - math.exp(-dt / 60.0)) * (settle - self._temp[i])

    def _read(self) -> Sequence[CableReading]:
        return [
            CableReading(
                length_m=self._length[i],
                speed_m_s=self._speed[i],
                tension_n=self._tension[i],
                motor_current_a=self._tension[i] * self._amps_per_n[i],
                motor_temp_c=self._temp[i] if self._temp_known[i] else math.nan,
            )
            for i in range(len(self._length))
        ]


def create(config: DeviceConfig) -> IdealCableGroup:
    """Build the ideal backend of a cable-group device file."""
    if config.kind.value != "cable_group":
        raise ConfigError(
            f"device {config.name!r} is a {config.kind.value}; the ideal backend drives cable groups only",
            hint="use backend mount_sim for a pose_mount",
        )
    try:
        options = IdealOptions.model_validate(config.options_for("ideal"))
    except ValueError as exc:
        raise ConfigError(f"device {config.name!r}: backends.ideal: {exc}") from None
    unknown = set(options.contact_length_m) - {c.name for c in config.cables}
    if unknown:
        raise ConfigError(
            f"device {config.name!r}: backends.ideal.contact_length_m names no cable {sorted(unknown)}"
        )
    return IdealCableGroup(config, options)
