"""`LocalFleet`: the fleet's backends in this process, on simulated time.

The same backends the agents run (by default MuJoCo `sim`), stepped as fast as the machine allows.
The mission engine runs unchanged on it; benchmarks use it to run many grasp trials. A mounted
device follows its mount's pose at every tick, as the agents do over Zenoh.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from spirob_fleet.backends import create_backend
from spirob_fleet.cable.models import CableCommand, SafeAction
from spirob_fleet.device_config import DeviceConfig, DeviceKind, load_device_file
from spirob_fleet.errors import CommandError, ConfigError, UnknownDevice


class LocalFleet:
    """FleetPort over in-process backends; `sleep` advances every backend's simulated clock."""

    realtime = False

    def __init__(self, configs: Iterable[DeviceConfig], vehicles: dict[str, Any] | None = None) -> None:
        self.configs: dict[str, DeviceConfig] = {}
        self.vehicles: dict[str, Any] = dict(vehicles or {})
        """drone name → a vehicle on this clock (drone.sim_time.SimTimeDrone): stepped at every tick,
        its mount pose followed by the devices that hang from it."""
        self.backends: dict[str, Any] = {}
        self._now_s = 0.0
        self._lost_handlers: list[Callable[[str], None]] = []
        self.latest: dict[str, Any] = {}
        try:
            for config in configs:
                if config.kind is DeviceKind.DRONE:
                    continue  # flown over MAVLink, not an in-process backend
                self.configs[config.name] = config
                self.backends[config.name] = create_backend(config)
            self._poll(0.0)
        except BaseException:
            self.close()
            raise

    @classmethod
    def from_files(cls, paths: Iterable[str | Path], backend: str | None = None) -> LocalFleet:
        """A local fleet from device files (optionally all on one backend, e.g. 'ideal')."""
        configs = []
        for path in paths:
            config = load_device_file(path)
            if backend is not None and config.kind is DeviceKind.CABLE_GROUP:
                config = config.model_copy(update={"backend": backend})
            configs.append(config)
        if not configs:
            raise ConfigError("a local fleet needs at least one device file")
        return cls(configs)

    def close(self) -> None:
        """Close every backend."""
        for backend in self.backends.values():
            backend.close()
        self.backends.clear()

    def __enter__(self) -> LocalFleet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- time ------------------------------------------------------------------------------------
    def now_s(self) -> float:
        return self._now_s

    def sleep(self, duration_s: float) -> None:
        self._poll(self._now_s + max(0.0, duration_s))

    def _poll(self, t_s: float) -> None:
        for name, vehicle in self.vehicles.items():
            vehicle.advance(t_s)
            self.latest[name] = vehicle.mount_pose()
        mounts = {n for n, c in self.configs.items() if c.kind is DeviceKind.POSE_MOUNT}
        for name in sorted(self.backends, key=lambda n: n not in mounts):  # mounts first
            config = self.configs[name]
            backend = self.backends[name]
            if config.mount in self.latest and hasattr(backend, "set_mount_pose"):
                pose = self.latest[config.mount]
                # a waypoint at t_s: the simulation moves the mount smoothly there over the ticks up to
                # t_s (as an agent's stamped poses do), not in one jump per poll, which the arm's carrier
                # (welded to the mount) would follow at a speed no drone flies
                backend.set_mount_pose(tuple(pose.position_m), tuple(pose.quat_wxyz), at_s=t_s)
            self.latest[name] = backend.poll(t_s)
        self._now_s = t_s

    # --- devices ---------------------------------------------------------------------------------
    def _backend(self, device: str) -> Any:
        try:
            return self.backends[device]
        except KeyError:
            raise UnknownDevice(
                f"no device {device!r} in the local fleet (devices: {', '.join(sorted(self.backends))})",
                device=device,
            ) from None

    def kill(self, device: str) -> None:
        """Take a device away as if its agent died (for tests of mission failure handling)."""
        self._backend(device).close()
        del self.backends[device]
        self.latest.pop(device, None)
        for handler in self._lost_handlers:
            handler(device)

    def devices(self) -> list[str]:
        return sorted(self.backends)

    def state(self, device: str) -> Any:
        self._backend(device)
        return self.latest[device]

    def device_clock_s(self, device: str) -> float | None:
        """None: every backend here steps on the one simulated clock, so none lags behind it."""
        self._backend(device)
        return None

    def cable_names(self, device: str) -> list[str]:
        return [c.name for c in self.configs[device].cables]

    def is_simulated(self, device: str) -> bool:
        return hasattr(self._backend(device), "add_object")

    def activate(self, device: str) -> None:
        self._backend(device).activate()

    def safe(self, device: str, action: str | None = None) -> None:
        self._backend(device).make_safe(SafeAction(action) if action else None)

    def set_cables(self, device: str, commands: list[dict[str, Any]]) -> None:
        backend = self._backend(device)
        if not hasattr(backend, "command"):
            raise CommandError(f"{device} is not a cable group", device=device)
        backend.command([CableCommand.model_validate(c) for c in commands])

    def move(self, device: str, position_m: list[float], speed_m_s: float | None = None) -> float:
        backend = self._backend(device)
        if not hasattr(backend, "move_to"):
            raise CommandError(f"{device} is not a pose mount", device=device)
        return float(backend.move_to(list(position_m), None, speed_m_s))

    def _scene(self, device: str, method: str) -> Any:
        fn = getattr(self._backend(device), method, None)
        if fn is None:
            raise CommandError(
                f"{device}: its backend has no {method!r}",
                device=device,
                hint="scene operations need the simulated backend (sim)",
            )
        return fn

    def add_object(self, device: str, spec: dict[str, Any]) -> str:
        return self._scene(device, "add_object")(spec)

    def remove_object(self, device: str, name: str) -> None:
        self._scene(device, "remove_object")(name)

    def object_poses(self, device: str) -> dict[str, Any]:
        return self._scene(device, "object_poses")()

    def contact_force_n(self, device: str, name: str) -> float:
        return float(self._scene(device, "contact_force_n")(name))

    def body_points(self, device: str) -> list[list[float]]:
        return [list(map(float, p)) for p in self._scene(device, "body_points")()]

    def drive(self, *devices: str) -> None:
        """No watchdog in-process: nothing to keep alive."""

    def release(self, *devices: str) -> None:
        """No watchdog in-process."""

    def on_device_lost(self, handler: Callable[[str], None]) -> None:
        self._lost_handlers.append(handler)
