"""A persistent per-device calibration store: one JSON file per device, `<dir>/<device>.json`.

Strategies read what a calibration mission measured (the contact-current threshold, the fitted
F1⁰ coefficients) from here. Files are replaced atomically (temp file, fsync, rename), so a reader
or a crash never sees half a file. Give the mission engine `calibration=store.get`; behaviours
that write calibration find the store behind `ctx.calibration` (see `store_of`).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from spirob_fleet.atomic import write_json_atomic
from spirob_fleet.errors import ConfigError

DEFAULT_DIR = Path("calibration")
"""Where the store lives when nothing says otherwise (relative to the working directory)."""

DIR_ENV = "SPIROB_CALIBRATION_DIR"
"""Environment variable that overrides DEFAULT_DIR (e.g. for a fleet's shared calibration folder)."""

_DEVICE = re.compile(r"^[a-z][a-z0-9_]*$")


class CalibrationError(ConfigError):
    """A calibration file cannot be read or written (corrupt JSON, bad device name, not a mapping)."""


class CalibrationStore:
    """Calibration values of each device, kept as JSON files in one directory."""

    def __init__(self, directory: str | Path | None = None) -> None:
        self.directory = Path(directory) if directory is not None else default_directory()

    def path(self, device: str) -> Path:
        """The file of one device."""
        if not isinstance(device, str) or not _DEVICE.match(device):
            raise CalibrationError(
                f"bad device name {device!r} for a calibration file",
                hint="device names are lower-case letters, digits and '_', starting with a letter",
            )
        return self.directory / f"{device}.json"

    def get(self, device: str) -> dict[str, Any]:
        """The device's calibration ({} if it has none yet)."""
        path = self.path(device)
        try:
            text = path.read_text()
        except FileNotFoundError:
            return {}
        except OSError as exc:
            raise CalibrationError(
                f"cannot read {path}: {exc}", hint="check the file's permissions"
            ) from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CalibrationError(
                f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})",
                hint="delete the file and run the calibration mission again",
            ) from None
        if not isinstance(data, dict):
            raise CalibrationError(
                f"{path}: expected a JSON object, found {type(data).__name__}",
                hint="delete the file and run the calibration mission again",
            )
        return data

    __call__ = get

    def update(self, device: str, values: dict[str, Any]) -> dict[str, Any]:
        """Merge `values` into the device's calibration, write it atomically, return the whole of it."""
        merged = {**self.get(device), **values}
        try:
            write_json_atomic(self.path(device), merged)
        except OSError as exc:
            raise CalibrationError(
                f"cannot write {self.path(device)}: {exc}", hint="check that the directory is writable"
            ) from None
        return merged

    def devices(self) -> list[str]:
        """Devices that have a calibration file."""
        if not self.directory.is_dir():
            return []
        return sorted(p.stem for p in self.directory.glob("*.json") if _DEVICE.match(p.stem))


def default_directory() -> Path:
    """$SPIROB_CALIBRATION_DIR if set, else ./calibration."""
    value = os.environ.get(DIR_ENV)
    return Path(value) if value else DEFAULT_DIR


def store_of(calibration: Any) -> CalibrationStore:
    """The store behind a context's `calibration` callable, or the default store if it has none."""
    if isinstance(calibration, CalibrationStore):
        return calibration
    owner = getattr(calibration, "__self__", None)
    if isinstance(owner, CalibrationStore):
        return owner
    return CalibrationStore()
