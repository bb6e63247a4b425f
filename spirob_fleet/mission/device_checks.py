"""A mission checked against the fleet's device files before it runs: every device it names exists,
every cable it names is one of that device's, every setpoint lies within the cable's limits.

`mission validate` runs these next to the file's own validation; each problem is one line naming the
step, so a user fixes them all in one pass.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from spirob_fleet.device_config import DeviceConfig, load_device_file
from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.spec import CablesStep, MissionSpec, WaitStep, every_step


def load_devices(directory: Path) -> tuple[dict[str, DeviceConfig], list[str]]:
    """(device name → config, problems) for the device files of a folder (a bad file is a problem)."""
    devices: dict[str, DeviceConfig] = {}
    problems: list[str] = []
    for path in sorted(directory.glob("*.yaml")):
        try:
            config = load_device_file(path)
        except SpirobError as exc:
            problems.append(f"device file {exc.message}")
            continue
        devices[config.name] = config
    return devices, problems


def check_against_devices(spec: MissionSpec, devices: dict[str, DeviceConfig]) -> list[str]:
    """One line per problem of `spec` against the device files (none: it fits the fleet)."""
    problems = []
    known = ", ".join(sorted(devices)) or "none"
    for name in spec.devices():
        if name not in devices:
            problems.append(f"device {name!r} is in no device file (devices: {known})")
    for step in every_step(spec.steps):
        where = f"step {step.label()!r}"
        if isinstance(step, CablesStep):
            problems += _cable_settings(where, devices.get(step.device), step.set)
        elif isinstance(step, WaitStep) and step.until is not None:
            problems += _cable_names(where, devices.get(step.until.device), [step.until.cable])
        device = devices.get(getattr(step, "device", None) or getattr(step, "gripper", None) or "")
        for field, value in step:
            if field.endswith("_cable") or field.endswith("_cables"):
                values = value if isinstance(value, list) else [value]
                problems += _cable_names(f"{where} {field}", device, values)
    return problems


def _cable_names(where: str, config: DeviceConfig | None, cables: Iterable[Any]) -> list[str]:
    if config is None:
        return []  # an unknown device is reported once, above
    names = [c.name for c in config.cables]
    out = []
    for cable in cables:
        if isinstance(cable, str) and cable.startswith("${"):
            continue
        unknown = cable not in names if isinstance(cable, str) else not 0 <= cable < len(names)
        if unknown:
            cables = ", ".join(names) if names else f"none: it is a {config.kind.value}"
            out.append(f"{where}: {config.name} has no cable {cable!r} (its cables: {cables})")
    return out


def _cable_settings(where: str, config: DeviceConfig | None, settings: Iterable[Any]) -> list[str]:
    if config is None:
        return []
    settings = list(settings)
    out = _cable_names(where, config, [s.cable for s in settings])
    if out:
        return out
    for s in settings:
        if isinstance(s.cable, str) and s.cable.startswith("${"):
            continue
        index = s.cable if isinstance(s.cable, int) else [c.name for c in config.cables].index(s.cable)
        cable = config.cables[index]
        bounds = cable.limits.setpoint_range(s.mode)
        if bounds is None:
            continue
        low, high, unit = bounds
        value = s.setpoint
        if not low <= value <= high:
            out.append(f"{where}: {config.name}/{cable.name} {s.mode.value} setpoint {value:g} {unit} is "
                       f"outside its limits [{low:g}, {high:g}] {unit} (device file)")
    return out
