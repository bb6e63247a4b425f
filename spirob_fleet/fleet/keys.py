"""The Zenoh key space of a fleet, built in one place.

    spirob/<fleet>/<device>/state   telemetry samples
    spirob/<fleet>/<device>/cmd     commands (queries, answered with an ack or a typed error)
    spirob/<fleet>/<device>/event   contact, limit, fault, mode-change events
    spirob/<fleet>/<device>/alive   liveliness token
    spirob/<fleet>/<device>/pose    pose of a mount (drone, rigid arm) for the devices it carries
    spirob/<fleet>/estop            fleet-wide emergency stop
    spirob/<fleet>/mission/control  the running mission: pause, resume, abort, status
    spirob/<fleet>/logs/<host>/**   a host's recorded run files (`logs serve`, fetched by `logs pull`)
"""

from __future__ import annotations

import re
from dataclasses import dataclass

ROOT = "spirob"
_SEGMENT = re.compile(r"^[a-z][a-z0-9_]*$")


def _check(segment: str, what: str) -> str:
    if not _SEGMENT.match(segment):
        raise ValueError(
            f"{what} {segment!r} must be lowercase letters, digits and '_', starting with a letter"
        )
    return segment


@dataclass(frozen=True, slots=True)
class FleetKeys:
    """Key expressions of one fleet."""

    fleet: str = "default"

    def __post_init__(self) -> None:
        _check(self.fleet, "fleet name")

    @property
    def prefix(self) -> str:
        return f"{ROOT}/{self.fleet}"

    def device(self, device: str, leaf: str) -> str:
        return f"{self.prefix}/{_check(device, 'device name')}/{leaf}"

    def state(self, device: str) -> str:
        return self.device(device, "state")

    def cmd(self, device: str) -> str:
        return self.device(device, "cmd")

    def event(self, device: str) -> str:
        return self.device(device, "event")

    def alive(self, device: str) -> str:
        return self.device(device, "alive")

    def pose(self, device: str) -> str:
        return self.device(device, "pose")

    @property
    def estop(self) -> str:
        return f"{self.prefix}/estop"

    @property
    def mission_control(self) -> str:
        """Queryable of the running mission engine: pause, resume, abort, status."""
        return f"{self.prefix}/mission/control"

    def logs(self, host: str, leaf: str = "**") -> str:
        """Queryable of one host's run files (`logs serve`): `…/logs/<host>/list` and `…/chunk`."""
        return f"{self.prefix}/logs/{_check(host, 'host name')}/{leaf}"

    def all_logs(self, leaf: str) -> str:
        """Every host's `leaf` under …/logs (what `logs pull` asks)."""
        return f"{self.prefix}/logs/*/{leaf}"

    def all(self, leaf: str) -> str:
        """Wildcard over every device's `leaf`, e.g. all('alive')."""
        return f"{self.prefix}/*/{leaf}"

    def device_of(self, key: str) -> str:
        """The device segment of a key of this fleet."""
        parts = str(key).split("/")
        if len(parts) < 4 or parts[0] != ROOT or parts[1] != self.fleet:
            raise ValueError(f"{key!r} is not a device key of fleet {self.fleet!r}")
        return parts[2]
