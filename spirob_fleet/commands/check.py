"""`spirob-fleet check devices/`: validate device files, alone and together (buses shared across files)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from spirob_fleet.errors import ConfigError, SpirobError


def device_files(paths: list[str]) -> list[Path]:
    """The device files named, a folder standing for its *.yaml files."""
    files: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            found = sorted(path.glob("*.yaml"))
            if not found:
                raise ConfigError(f"no device files (*.yaml) in {path}", hint="name a folder of device files")
            files += found
        elif path.is_file():
            files.append(path)
        else:
            raise ConfigError(f"no such device file or folder: {path}")
    return files


def check_devices(files: list[Path]) -> tuple[list[Any], list[str]]:
    """(the loaded (path, config) pairs, every problem found, each naming its file(s))."""
    from spirob_fleet.backends.bus_plan import cross_file_conflicts
    from spirob_fleet.device_config import load_device_file

    loaded, problems = [], []
    for path in files:
        try:
            config = load_device_file(path)
        except SpirobError as exc:
            problems.append(f"{path}: {exc.message}")
            continue
        loaded.append((path, config))
        if "dji_can" in config.backends:
            from spirob_fleet.backends import dji_can

            try:
                dji_can.parse_options(config)
                dji_can.check_bus(config)
            except SpirobError as exc:
                problems.append(f"{path}: {exc.message}")
    names: dict[str, Path] = {}
    for path, config in loaded:
        if config.name in names:
            problems.append(f"{names[config.name]} and {path} both name a device {config.name!r}")
        names.setdefault(config.name, path)
    problems += cross_file_conflicts(loaded)
    return loaded, problems


def _cmd_check(args: argparse.Namespace) -> int:
    files = device_files(args.paths)
    loaded, problems = check_devices(files)
    if problems:
        raise ConfigError(f"{len(problems)} problem(s) in {len(files)} device file(s):\n  "
                          + "\n  ".join(problems),
                          hint="fix the files named; motors on one bus need distinct ids "
                               "(see deploy/HARDWARE.md)")
    print(f"ok: {len(loaded)} device files, no conflicts")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `check`."""
    p = sub.add_parser("check", help="validate device files and the CAN buses they share")
    p.add_argument("paths", nargs="+", metavar="PATH", help="device files or folders (e.g. devices/)")
    p.set_defaults(func=_cmd_check)
