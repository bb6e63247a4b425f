"""The cable interface: one protocol for every actuator group, in the cable's own units."""

from spirob_fleet.cable.group import CableGroup, CableGroupBase
from spirob_fleet.cable.models import (
    CableCommand,
    CableInfo,
    CableLimits,
    CableMode,
    CableReading,
    GroupInfo,
    GroupState,
    Lifecycle,
    SafeAction,
)

__all__ = [
    "CableCommand",
    "CableGroup",
    "CableGroupBase",
    "CableInfo",
    "CableLimits",
    "CableMode",
    "CableReading",
    "GroupInfo",
    "GroupState",
    "Lifecycle",
    "SafeAction",
]
