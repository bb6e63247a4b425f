"""Backends by name, imported lazily (a simulated fleet never imports python-can or pyserial).

Each backend module has `create(config: DeviceConfig) -> CableGroup` (or a pose device for mounts).
"""

from __future__ import annotations

import importlib
from typing import Any

from spirob_fleet.device_config import DeviceConfig
from spirob_fleet.errors import ConfigError

BACKENDS: dict[str, str] = {
    "sim": "spirob_fleet.backends.sim",  # MuJoCo simulation of the device (the embedded default)
    "ideal": "spirob_fleet.backends.ideal",  # ideal actuators, no physics (like ros2_control's mock)
    "dji_can": "spirob_fleet.backends.dji_can",  # DJI GM6020 / M2006 over python-can
    "pen_serial": "spirob_fleet.backends.pen_serial",  # the pen-handle micro gripper, read-only
    "mount_sim": "spirob_fleet.backends.mount_sim",  # simulated rigid robot arm (a pose device)
}


def create_backend(config: DeviceConfig, *, buses: Any = None) -> Any:
    """Build the backend the device file names; a clear ConfigError for an unknown or missing one.

    `buses` (spirob_fleet.backends.can_bus.BusOwners): the CAN bus owners of this process, shared
    by every dji_can device built with it (None: each device owns its bus alone).
    """
    name = config.backend
    if name not in BACKENDS:
        known = ", ".join(sorted(BACKENDS))
        raise ConfigError(f"device {config.name!r}: unknown backend {name!r}", hint=f"use one of: {known}")
    try:
        module = importlib.import_module(BACKENDS[name])
    except ImportError as exc:
        raise ConfigError(
            f"device {config.name!r}: backend {name!r} cannot be loaded: {exc}",
            hint="install the hardware extra: pip install 'spirob-fleet[hardware]'",
        ) from None
    if buses is not None and name == "dji_can":
        return module.create(config, buses)
    return module.create(config)
