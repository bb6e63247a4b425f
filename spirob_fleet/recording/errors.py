"""Typed errors of the recording area: missing runs, unreadable files, unknown devices and fields."""

from __future__ import annotations

from spirob_fleet.errors import ConfigError, SpirobError


class RecordingError(SpirobError):
    """A recorder was used wrongly (bad entity name, state that does not match the device, closed)."""


class RunNotFound(ConfigError):
    """No run of that id (or prefix) under the runs folder."""


class CorruptRun(SpirobError):
    """A run's manifest or one of its .rrd files cannot be read."""


class UnknownRecordedDevice(ConfigError):
    """The run holds no telemetry of that device."""


class UnknownField(ConfigError):
    """The field asked for is not one the recorder writes (or not present for that device)."""
