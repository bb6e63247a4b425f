"""Which device files share a CAN bus, and whether their motors can: the check behind `up` and `check`.

One bus is one (host, interface, channel) of the files' `backends.dji_can`. Within a device the dji_can
backend already refuses colliding motors; across files the same rule (spirob_fleet.backends.
dji_protocol.bus_conflicts) is applied to every device that names the same bus, and each problem
names both files. A bus wired to another computer (the drone's) names its `host`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from spirob_fleet.backends.dji_protocol import bus_conflicts
from spirob_fleet.device_config import DeviceConfig


def bus_of(config: DeviceConfig) -> tuple[str, str, str] | None:
    """(host, interface, channel) of a device's dji_can section; None without one."""
    if "dji_can" not in config.backends:
        return None
    options = config.backends["dji_can"]
    return (str(options.get("host", "local")), str(options.get("interface", "socketcan")),
            str(options.get("channel", "can0")))


Placed = list[tuple[Path, DeviceConfig]]


def buses(devices: Sequence[tuple[Path, DeviceConfig]]) -> dict[tuple[str, str, str], Placed]:
    """The device files on each bus."""
    out: dict[tuple[str, str, str], Placed] = {}
    for path, config in devices:
        bus = bus_of(config)
        if bus is not None and any(c.motor for c in config.cables):
            out.setdefault(bus, []).append((path, config))
    return out


def cross_file_conflicts(devices: Sequence[tuple[Path, DeviceConfig]]) -> list[str]:
    """Motor collisions between devices of different files on one bus, each naming both files."""
    problems: list[str] = []
    for (host, interface, channel), members in buses(devices).items():
        for k, (path_b, cfg_b) in enumerate(members):
            for path_a, cfg_a in members[:k]:
                first = [(f"{path_a}: {cfg_a.name}/{c.name}", c.motor, c.bus_id) for c in cfg_a.cables
                         if c.motor and c.bus_id]
                second = [(f"{path_b}: {cfg_b.name}/{c.name}", c.motor, c.bus_id) for c in cfg_b.cables
                          if c.motor and c.bus_id]
                motors = [*first, *second]
                own = set(bus_conflicts(first)) | set(bus_conflicts(second))
                for problem in bus_conflicts(motors):
                    if problem not in own:
                        problems.append(f"{host} {interface}:{channel}: {problem}")
    return problems
