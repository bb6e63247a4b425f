"""How `spirob-fleet up` (or any composition root) starts a drone: the sim process and the link."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from spirob_fleet.device_config import load_device_file
from spirob_fleet.drone.config import DroneSettings, drone_settings


def load_drone(device_file: str | Path) -> DroneSettings:
    """Read and validate a `kind: drone` device file (ConfigError naming file, line and field)."""
    path = Path(device_file)
    return drone_settings(load_device_file(path), base_dir=path.parent)


def sim_argv(
    device_file: str | Path,
    *,
    fleet: str = "default",
    zenoh_connect: Sequence[str] = (),
    extra: Sequence[str] = (),
) -> list[str] | None:
    """The command line that runs the device's built-in vehicle sim, or None if its backend is not `sim`.

    With `zenoh_connect` the sim also takes the payload (mass/force under it) from Zenoh.
    """
    settings = load_drone(device_file)
    if settings.backend != "sim":
        return None
    argv = [
        sys.executable,
        "-m",
        "spirob_fleet.drone.vehicle_sim",
        "--device",
        str(device_file),
        "--fleet",
        fleet,
        "--name",
        settings.name,
    ]
    for endpoint in zenoh_connect:
        argv += ["--zenoh-connect", endpoint]
    return argv + list(extra)
