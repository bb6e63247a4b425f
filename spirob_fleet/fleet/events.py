"""Events found in a device's telemetry: contact (motor current over a threshold), limits, faults,
mode and lifecycle changes. Edge-triggered, so one contact is one event.

On `…/event` each is JSON: `{"device", "kind", "message", "stamp_s" (device clock), "wall_s", "data"}`.
Kinds and their data: contact {cable, motor_current_a, threshold_a, length_m, tension_n};
contact_end {cable, motor_current_a}; limit {cable, limit: min_length_m|max_length_m|max_tension_n,
length_m, tension_n}; fault {fault}; fault_cleared {fault}; mode {modes, setpoints}; lifecycle {from,
to}; and from the agent: watchdog {watchdog_s, safe_action}; estop {reason}; estop_cleared {reason};
arrived {position_m} (mounts); recorder_error {}.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from spirob_fleet.cable.models import GroupInfo, GroupState

LIMIT_MARGIN_M = 1e-4
"""A cable within this of a length limit is at the limit."""
TENSION_LIMIT_FRACTION = 0.98
"""A tension above this fraction of max_tension_n is at the limit."""
CONTACT_REARM_FRACTION = 0.8
"""A contact ends when the current falls below this fraction of its threshold (hysteresis)."""


@dataclass(frozen=True, slots=True)
class Event:
    """One event of a device: kind, message and data (JSON-friendly)."""

    kind: (
        str  # contact | contact_end | limit | fault | fault_cleared | mode | lifecycle | watchdog | estop | …
    )
    message: str
    data: dict[str, Any] = field(default_factory=dict)


class EventDetector:
    """Compares each state with the previous one and yields the events between them."""

    def __init__(self, info: GroupInfo) -> None:
        self._info = info
        n = len(info.cables)
        self.contact_threshold_a: list[float | None] = [None] * n
        self._in_contact = [False] * n
        self._at_limit: list[str | None] = [None] * n
        self._prev: GroupState | None = None

    def set_contact_threshold(self, current_a: float | None, cable: str | int | None = None) -> None:
        """Set (or clear with None) the contact current threshold of one cable or of every cable."""
        indices = range(len(self._info.cables)) if cable is None else [self._info.cable_index(cable)]
        for i in indices:
            self.contact_threshold_a[i] = current_a
            self._in_contact[i] = False

    def update(self, state: GroupState) -> list[Event]:
        """Events since the previous state."""
        events: list[Event] = []
        prev = self._prev
        self._prev = state
        if prev is not None and prev.lifecycle is not state.lifecycle:
            events.append(
                Event(
                    "lifecycle",
                    f"{prev.lifecycle.value} → {state.lifecycle.value}",
                    {"from": prev.lifecycle.value, "to": state.lifecycle.value},
                )
            )
        if prev is not None and prev.modes != state.modes:
            events.append(
                Event(
                    "mode",
                    "modes " + ", ".join(m.value for m in state.modes),
                    {"modes": [m.value for m in state.modes], "setpoints": list(state.setpoints)},
                )
            )
        if state.fault and (prev is None or prev.fault != state.fault):
            events.append(Event("fault", state.fault, {"fault": state.fault}))
        elif prev is not None and prev.fault and not state.fault:
            events.append(Event("fault_cleared", f"fault cleared ({prev.fault})", {"fault": prev.fault}))
        for i, reading in enumerate(state.cables):
            name = self._info.cables[i].name
            threshold = self.contact_threshold_a[i]
            if threshold is not None:
                current = abs(reading.motor_current_a)
                if not self._in_contact[i] and current > threshold:
                    self._in_contact[i] = True
                    events.append(
                        Event(
                            "contact",
                            f"{name}: motor current {current:.3f} A > {threshold:g} A",
                            {
                                "cable": name,
                                "motor_current_a": current,
                                "threshold_a": threshold,
                                "length_m": reading.length_m,
                                "tension_n": reading.tension_n,
                            },
                        )
                    )
                elif self._in_contact[i] and current < CONTACT_REARM_FRACTION * threshold:
                    self._in_contact[i] = False
                    events.append(
                        Event(
                            "contact_end",
                            f"{name}: motor current {current:.3f} A",
                            {"cable": name, "motor_current_a": current},
                        )
                    )
            limit = self._limit_of(i, reading.length_m, reading.tension_n)
            if limit != self._at_limit[i]:
                self._at_limit[i] = limit
                if limit is not None:
                    events.append(
                        Event(
                            "limit",
                            f"{name}: at {limit}",
                            {
                                "cable": name,
                                "limit": limit,
                                "length_m": reading.length_m,
                                "tension_n": reading.tension_n,
                            },
                        )
                    )
        return events

    def _limit_of(self, i: int, length_m: float, tension_n: float) -> str | None:
        limits = self._info.cables[i].limits
        if tension_n >= TENSION_LIMIT_FRACTION * limits.max_tension_n:
            return "max_tension_n"
        if length_m <= limits.min_length_m + LIMIT_MARGIN_M:
            return "min_length_m"
        if length_m >= limits.max_length_m - LIMIT_MARGIN_M:
            return "max_length_m"
        return None
