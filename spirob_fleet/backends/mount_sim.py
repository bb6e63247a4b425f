"""The rigid robot arm that carries the array gripper, simulated as a pose device.

It moves its flange in straight lines at a set speed (orientation slerped so both arrive together),
inside a box workspace; a target outside the box or a speed above the limit is refused with a typed
error. Same lifecycle as a cable group (configured → active → inactive → fault), so the same agent
serves it; its safe state is "stop where you are".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from spirob_fleet.cable.models import Lifecycle
from spirob_fleet.device_config import DeviceConfig, DeviceKind
from spirob_fleet.errors import ConfigError, DeviceFault, LifecycleError, SetpointOutOfRange

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class MountSimOptions(BaseModel):
    """Options of the `mount_sim` backend: workspace box (ENU, m), speeds and home pose."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    workspace_min_m: Vec3 = (-0.6, -0.6, 0.05)
    workspace_max_m: Vec3 = (0.6, 0.6, 0.9)
    max_speed_m_s: float = Field(0.25, gt=0, le=5)
    max_angular_speed_rad_s: float = Field(1.5, gt=0, le=20)
    home_position_m: Vec3 = (0.3, 0.0, 0.5)
    home_quat_wxyz: Quat = (1.0, 0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _home_inside(self) -> MountSimOptions:
        for lo, hi in zip(self.workspace_min_m, self.workspace_max_m, strict=True):
            if lo >= hi:
                raise ValueError(f"workspace_min_m {self.workspace_min_m} must be below workspace_max_m")
        if not _inside(self.home_position_m, self.workspace_min_m, self.workspace_max_m):
            raise ValueError(f"home_position_m {self.home_position_m} lies outside the workspace")
        return self


@dataclass(frozen=True, slots=True)
class MountInfo:
    """What a pose mount is: its name, workspace and speed limits."""

    device: str
    kind: str
    workspace_min_m: Vec3
    workspace_max_m: Vec3
    max_speed_m_s: float
    read_only: bool = False


@dataclass(frozen=True, slots=True)
class MountState:
    """One telemetry sample of a pose mount, on the mount's own clock."""

    stamp_s: float
    lifecycle: Lifecycle
    position_m: Vec3
    quat_wxyz: Quat
    target_position_m: Vec3
    moving: bool
    fault: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form (the `…/state` payload of a mount, plus seq and wall_s)."""
        return {
            "type": "mount",
            "stamp_s": self.stamp_s,
            "lifecycle": self.lifecycle.value,
            "position_m": list(self.position_m),
            "quat_wxyz": list(self.quat_wxyz),
            "target_position_m": list(self.target_position_m),
            "moving": self.moving,
            "fault": self.fault,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MountState:
        """Inverse of `to_dict`."""
        return cls(
            stamp_s=float(data["stamp_s"]),
            lifecycle=Lifecycle(data["lifecycle"]),
            position_m=tuple(data["position_m"]),
            quat_wxyz=tuple(data["quat_wxyz"]),
            target_position_m=tuple(data["target_position_m"]),
            moving=bool(data["moving"]),
            fault=data.get("fault"),
        )


def _inside(p: Vec3, lo: Vec3, hi: Vec3) -> bool:
    return all(a <= x <= b for x, a, b in zip(p, lo, hi, strict=True))


def _normalize(q: Quat) -> Quat:
    norm = math.sqrt(sum(c * c for c in q))
    return tuple(c / norm for c in q)  # type: ignore[return-value]


def _slerp(a: Quat, b: Quat, t: float) -> Quat:
    dot = sum(x * y for x, y in zip(a, b, strict=True))
    if dot < 0.0:
        b, dot = tuple(-c for c in b), -dot  # type: ignore[assignment]
    if dot > 0.9995:
        return _normalize(tuple(x + t * (y - x) for x, y in zip(a, b, strict=True)))  # type: ignore[arg-type]
    theta = math.acos(dot)
    s = math.sin(theta)
    wa, wb = math.sin((1 - t) * theta) / s, math.sin(t * theta) / s
    return tuple(wa * x + wb * y for x, y in zip(a, b, strict=True))  # type: ignore[return-value]


def _angle(a: Quat, b: Quat) -> float:
    dot = abs(sum(x * y for x, y in zip(a, b, strict=True)))
    return 2.0 * math.acos(min(1.0, dot))


class MountSim:
    """A simulated Cartesian pose device with workspace and speed limits."""

    def __init__(self, config: DeviceConfig, options: MountSimOptions) -> None:
        self._opts = options
        self._info = MountInfo(
            device=config.name,
            kind=config.kind.value,
            workspace_min_m=options.workspace_min_m,
            workspace_max_m=options.workspace_max_m,
            max_speed_m_s=options.max_speed_m_s,
        )
        self._lifecycle = Lifecycle.CONFIGURED
        self._fault: str | None = None
        self._pos: Vec3 = options.home_position_m
        self._quat: Quat = _normalize(options.home_quat_wxyz)
        self._start_pos, self._start_quat = self._pos, self._quat
        self._goal_pos, self._goal_quat = self._pos, self._quat
        self._move_t0 = 0.0
        self._move_s = 0.0
        self._speed = options.max_speed_m_s
        self._now_s = 0.0

    @property
    def info(self) -> MountInfo:
        return self._info

    @property
    def lifecycle(self) -> Lifecycle:
        return self._lifecycle

    def activate(self) -> None:
        """configured/inactive → active (a faulted mount must be reset first)."""
        if self._lifecycle is Lifecycle.FAULT:
            raise DeviceFault(
                f"{self._info.device} is in fault ({self._fault})",
                device=self._info.device,
                hint="reset the fault first",
            )
        self._lifecycle = Lifecycle.ACTIVE

    def deactivate(self) -> None:
        """active → inactive: stop where it is."""
        self.make_safe()
        if self._lifecycle is not Lifecycle.FAULT:
            self._lifecycle = Lifecycle.INACTIVE

    def reset_fault(self) -> None:
        """fault → inactive."""
        if self._lifecycle is Lifecycle.FAULT:
            self._fault = None
            self._lifecycle = Lifecycle.INACTIVE

    def make_safe(self, action: Any = None) -> None:
        """Stop the motion where the flange is now (a rigid arm has one safe state)."""
        self._goal_pos, self._goal_quat = self._pos, self._quat
        self._start_pos, self._start_quat = self._pos, self._quat
        self._move_s = 0.0

    def move_to(
        self, position_m: Vec3, quat_wxyz: Quat | None = None, speed_m_s: float | None = None
    ) -> float:
        """Start a straight move to a pose; returns its duration in s. Refused outside the workspace."""
        device = self._info.device
        if self._lifecycle is not Lifecycle.ACTIVE:
            raise LifecycleError(
                f"{device} is {self._lifecycle.value}; moves are accepted only when active",
                device=device,
                hint="activate the device first",
            )
        position_m = tuple(float(x) for x in position_m)  # type: ignore[assignment]
        if len(position_m) != 3 or not all(math.isfinite(x) for x in position_m):
            raise SetpointOutOfRange(
                f"{device}: position_m must be 3 finite numbers, got {position_m}", device=device
            )
        lo, hi = self._opts.workspace_min_m, self._opts.workspace_max_m
        if not _inside(position_m, lo, hi):
            raise SetpointOutOfRange(
                f"{device}: target {list(position_m)} m is outside the workspace {list(lo)}…{list(hi)} m",
                device=device,
                hint="pick a target inside the workspace box of the device file",
            )
        speed = self._opts.max_speed_m_s if speed_m_s is None else float(speed_m_s)
        if not 0.0 < speed <= self._opts.max_speed_m_s:
            raise SetpointOutOfRange(
                f"{device}: speed {speed:g} m/s is outside (0, {self._opts.max_speed_m_s:g}]",
                device=device,
                hint="lower the speed",
            )
        quat = self._quat if quat_wxyz is None else tuple(float(x) for x in quat_wxyz)
        if len(quat) != 4 or not all(math.isfinite(x) for x in quat) or sum(c * c for c in quat) < 1e-12:
            raise SetpointOutOfRange(
                f"{device}: quat_wxyz must be 4 finite numbers, not all zero", device=device
            )
        quat = _normalize(quat)  # type: ignore[arg-type]
        dist = math.dist(self._pos, position_m)
        duration = max(dist / speed, _angle(self._quat, quat) / self._opts.max_angular_speed_rad_s)
        self._start_pos, self._start_quat = self._pos, self._quat
        self._goal_pos, self._goal_quat = position_m, quat  # type: ignore[assignment]
        self._move_t0, self._move_s = self._now_s, duration
        return duration

    def poll(self, now_s: float) -> MountState:
        """Advance the motion to `now_s` and return the state."""
        self._now_s = now_s
        moving = False
        if self._move_s > 0.0:
            t = min(1.0, (now_s - self._move_t0) / self._move_s)
            self._pos = tuple(a + t * (b - a) for a, b in zip(self._start_pos, self._goal_pos, strict=True))  # type: ignore[assignment]
            self._quat = _slerp(self._start_quat, self._goal_quat, t)
            moving = t < 1.0
            if not moving:
                self._move_s = 0.0
        return MountState(
            stamp_s=now_s,
            lifecycle=self._lifecycle,
            position_m=self._pos,
            quat_wxyz=self._quat,
            target_position_m=self._goal_pos,
            moving=moving,
            fault=self._fault,
        )

    def close(self) -> None:
        """Nothing to release in a simulation."""


def create(config: DeviceConfig) -> MountSim:
    """Build the simulated rigid arm of a pose_mount device file."""
    if config.kind is not DeviceKind.POSE_MOUNT:
        raise ConfigError(
            f"device {config.name!r} is a {config.kind.value}; mount_sim drives pose_mount devices",
            hint="use backend ideal or sim for a cable group",
        )
    try:
        options = MountSimOptions.model_validate(config.options_for("mount_sim"))
    except ValueError as exc:
        raise ConfigError(f"device {config.name!r}: backends.mount_sim: {exc}") from None
    return MountSim(config, options)
