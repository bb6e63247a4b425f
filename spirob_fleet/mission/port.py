"""What the mission engine needs of a fleet, and its live implementation over `FleetClient`.

`FleetPort` is the engine's only view of the devices. `LiveFleet` drives real agents over Zenoh on
the wall clock; `LocalFleet` (local.py) runs the same backends in-process on simulated time, for
benchmarks and tests of the strategies that would take too long in real time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol

from spirob_fleet.cable.models import CableMode, GroupState
from spirob_fleet.errors import SpirobError


class FleetPort(Protocol):
    """The fleet as the mission engine sees it."""

    def now_s(self) -> float: ...

    def sleep(self, duration_s: float) -> None: ...

    def devices(self) -> list[str]: ...

    def state(self, device: str) -> Any: ...

    def device_clock_s(self, device: str) -> float | None:
        """The device's clock now, where its simulation may lag behind it (the agent's telemetry
        stamp plus its `sim_lag_s`); None where there is no lag to tell: hardware, or in-process
        devices on one simulated clock (mission/device_sync.py)."""
        ...

    def cable_names(self, device: str) -> list[str]: ...

    def is_simulated(self, device: str) -> bool: ...

    def activate(self, device: str) -> None: ...

    def safe(self, device: str, action: str | None = None) -> None: ...

    def set_cables(self, device: str, commands: list[dict[str, Any]]) -> None: ...

    def move(self, device: str, position_m: list[float], speed_m_s: float | None = None) -> float: ...

    def add_object(self, device: str, spec: dict[str, Any]) -> str: ...

    def remove_object(self, device: str, name: str) -> None: ...

    def object_poses(self, device: str) -> dict[str, Any]: ...

    def contact_force_n(self, device: str, name: str) -> float: ...

    def body_points(self, device: str) -> list[list[float]]:
        """Simulated devices: world position (m) of each unit's joint, tip first (arms in turn)."""
        ...

    def drive(self, *devices: str) -> None: ...

    def release(self, *devices: str) -> None: ...

    def on_device_lost(self, handler: Callable[[str], None]) -> None: ...


def cable_reading(state: GroupState, index: int, field: str) -> float:
    """One telemetry field of one cable."""
    return float(getattr(state.cables[index], field))


def cable_index(names: list[str], cable: str | int) -> int:
    """Index of a cable by name or index; KeyError names the cables there are."""
    if isinstance(cable, int) and 0 <= cable < len(names):
        return cable
    if isinstance(cable, str) and cable in names:
        return names.index(cable)
    raise KeyError(f"no cable {cable!r} (cables: {', '.join(names)})")


def cable_command(cable: str | int, mode: CableMode | str, setpoint: float = 0.0) -> dict[str, Any]:
    """The wire form of one cable command."""
    return {"cable": cable, "mode": CableMode(mode).value, "setpoint": float(setpoint)}


class LiveFleet:
    """FleetPort over a `FleetClient` (Zenoh), on the wall clock."""

    realtime = True

    def __init__(self, client: Any) -> None:
        self.client = client
        self._infos: dict[str, dict[str, Any]] = {}

    def now_s(self) -> float:
        return time.monotonic()

    def sleep(self, duration_s: float) -> None:
        time.sleep(max(0.0, duration_s))

    def devices(self) -> list[str]:
        return self.client.devices()

    def state(self, device: str) -> Any:
        return self.client.state(device)

    def device_clock_s(self, device: str) -> float | None:
        try:
            reply = self.client.command(device, "state")
        except SpirobError:
            return None
        lag = reply.get("sim_lag_s")
        return None if lag is None else float(reply["stamp_s"]) + float(lag)

    def _info(self, device: str) -> dict[str, Any]:
        if device not in self._infos:
            self._infos[device] = self.client.info(device)
        return self._infos[device]

    def cable_names(self, device: str) -> list[str]:
        return [c["name"] for c in self._info(device).get("cables", [])]

    def is_simulated(self, device: str) -> bool:
        return "add_object" in self._info(device).get("scene_ops", [])

    def activate(self, device: str) -> None:
        self.client.activate(device)

    def safe(self, device: str, action: str | None = None) -> None:
        self.client.safe(device, action)

    def set_cables(self, device: str, commands: list[dict[str, Any]]) -> None:
        self.client.set_cables(device, commands)

    def move(self, device: str, position_m: list[float], speed_m_s: float | None = None) -> float:
        return float(self.client.move(device, list(position_m), None, speed_m_s)["duration_s"])

    def add_object(self, device: str, spec: dict[str, Any]) -> str:
        return self.client.command(device, "add_object", spec=spec)["name"]

    def remove_object(self, device: str, name: str) -> None:
        self.client.command(device, "remove_object", name=name)

    def object_poses(self, device: str) -> dict[str, Any]:
        return self.client.command(device, "object_poses")["value"]

    def contact_force_n(self, device: str, name: str) -> float:
        return float(self.client.command(device, "contact_force", name=name)["force_n"])

    def body_points(self, device: str) -> list[list[float]]:
        return [list(map(float, p)) for p in self.client.command(device, "body_points")["value"]]

    def drive(self, *devices: str) -> None:
        self.client.drive(*devices)

    def release(self, *devices: str) -> None:
        self.client.release(*devices)

    def on_device_lost(self, handler: Callable[[str], None]) -> None:
        self.client.on_alive(lambda device, up, _t: None if up else handler(device))
