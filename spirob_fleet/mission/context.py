"""What every behaviour of one mission run shares: the fleet, the clock, objects, variables, observers."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.port import FleetPort, cable_index
from spirob_fleet.mission.record import StepRecord


class MissionError(SpirobError):
    """A mission cannot start or cannot go on (a device missing or lost, an object unknown)."""


class Observer(Protocol):
    """Told of every step's start and end (progress printing, the result file, rerun)."""

    def step_started(self, record: StepRecord) -> None: ...

    def step_finished(self, record: StepRecord) -> None: ...

    def message(self, text: str) -> None: ...


@dataclass
class MissionContext:
    """Shared state of one run."""

    fleet: FleetPort
    observers: list[Observer] = field(default_factory=list)
    variables: dict[str, Any] = field(default_factory=dict)
    scene_names: dict[tuple[str, str], str] = field(default_factory=dict)
    driven: set[str] = field(default_factory=set)
    calibration: Callable[[str], dict[str, Any]] = field(default=lambda device: {})
    drones: dict[str, Any] = field(default_factory=dict)
    waypoints: dict[str, Any] = field(default_factory=dict)
    """name → local-NED (m), or an ObjectWaypoint (offset from a scene object)."""
    paused_total_s: float = 0.0

    def now_s(self) -> float:
        """Mission time: the fleet's clock less the time spent paused."""
        return self.fleet.now_s() - self.paused_total_s

    def step_started(self, record: StepRecord) -> None:
        self._tell("step_started", record)

    def step_finished(self, record: StepRecord) -> None:
        self._tell("step_finished", record)

    def progress(self, text: str) -> None:
        self._tell("message", text)

    def _tell(self, method: str, arg: Any) -> None:
        """Tell every observer; one that fails (a log that cannot be written) never stops the mission."""
        for o in list(self.observers):
            try:
                getattr(o, method)(arg)
            except SpirobError as exc:
                self.observers.remove(o)
                print(f"warning: {type(o).__name__} stopped: {exc.message}", file=sys.stderr)

    def drive(self, device: str) -> None:
        """Mark a device as driven by this mission (kept alive; made safe at the end of a failure)."""
        if device not in self.driven:
            self.driven.add(device)
            self.fleet.drive(device)

    def scene_name(self, device: str, name: str) -> str:
        """The simulation's name of a mission object on a device."""
        return self.scene_names.get((device, name), name)

    def object_position(self, device: str, name: str) -> tuple[float, float, float]:
        """Where an object is: from the device's simulation (the scene publishes its own poses)."""
        poses = self.fleet.object_poses(device)
        key = self.scene_name(device, name)
        if key not in poses:
            raise MissionError(
                f"object {name!r} is not in {device}'s scene (objects: {', '.join(sorted(poses)) or 'none'})",
                hint="place it in the mission's `scene` section or with a `scene` step",
            )
        position = poses[key][0]
        return float(position[0]), float(position[1]), float(position[2])


def drone_link(ctx: MissionContext, drone: str) -> Any:
    """The mission's link to `drone` (a DroneLink, RemoteDrone or simulated-time vehicle); MissionError
    when the mission has none of that name."""
    link = ctx.drones.get(drone)
    if link is None:
        raise MissionError(f"no link to the drone {drone!r}",
                           hint="run the mission with the drone's device file in the devices folder")
    return link


def cable_indices(ctx: MissionContext, device: str, cables: list[str | int], hint: str) -> list[int]:
    """The indices of `cables` (names or indices) on `device`; MissionError naming the cables it has,
    with `hint`, for one it does not have."""
    names = ctx.fleet.cable_names(device)
    try:
        return [cable_index(names, c) for c in cables]
    except KeyError as exc:
        raise MissionError(f"{device}: {exc.args[0]}", hint=hint) from None


def waypoint_ned_m(ctx: MissionContext, name: str) -> tuple[float, float, float]:
    """A named waypoint of the mission (local NED, m); MissionError names the known ones."""
    if name not in ctx.waypoints:
        raise MissionError(f"waypoint {name!r} is not in the mission's `waypoints` "
                           f"(known: {', '.join(sorted(ctx.waypoints)) or 'none'})",
                           hint="add it under `waypoints:` or name one that is there")
    waypoint = ctx.waypoints[name]
    if isinstance(waypoint, tuple):
        return waypoint
    east, north, up = ctx.object_position(waypoint.device, waypoint.object)  # the scene is ENU
    dn, de, dd = waypoint.offset_ned_m
    return north + dn, east + de, -up + dd


def polar_in_arm_plane(position_m: tuple[float, float, float]) -> tuple[float, float]:
    """(p, α) of a point in the planar arm's frame: distance from its base and angle from its axis."""
    x, y = position_m[0], position_m[1]
    return math.hypot(x, y), math.atan2(y, x)
