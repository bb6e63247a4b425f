"""Tele-operation: keys and joystick axes mapped linearly to cable speeds (the paper's drone arm).

Pure functions, no terminal and no fleet: `TeleopMap` says which key and axis drives which cable,
`TeleopState` is the operator's virtual stick (one position in [-1, 1] per cable), `apply_key` /
`apply_axis` / `apply_button` update it, `cable_commands` turns it into the fleet's cable commands
(speed = position × the cable's max speed; a positive position pulls the cable in, which is a
negative cable speed). The terminal loop is `spirob_fleet.commands.teleop`.

Keys: for cable i, `pull_keys[i]` pulls (one press moves its stick one `step` towards pull) and
`pay_keys[i]` pays out; space holds (every stick to zero, speed 0 — the motors hold still), `r`
relaxes every cable (no torque), `q` quits. A joystick's axis i drives cable i directly (its
position, after a dead band, is the stick position); button 0 holds, button 1 relaxes.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Any

from spirob_fleet.errors import ConfigError

JS_EVENT_FORMAT = "<IhBB"
"""Linux joystick event (linux/joystick.h struct js_event): time ms u32, value s16, type u8, number u8."""
JS_EVENT_SIZE = struct.calcsize(JS_EVENT_FORMAT)
JS_EVENT_BUTTON = 0x01
JS_EVENT_AXIS = 0x02
JS_EVENT_INIT = 0x80
JS_AXIS_MAX = 32767

DEFAULT_PULL_KEYS = "asdf"
DEFAULT_PAY_KEYS = "zxcv"


class TeleopError(ConfigError):
    """A tele-operation mapping that cannot work (too many cables, clashing keys, bad limits)."""


class Drive(StrEnum):
    """What the cables are told: follow the sticks (speed), hold still, or relax."""

    SPEED = "speed"
    HOLD = "hold"
    RELAX = "relax"


@dataclass(frozen=True, slots=True)
class TeleopMap:
    """Which keys drive which cable, and each cable's full-stick speed (m/s)."""

    cables: tuple[str, ...]
    max_speed_m_s: tuple[float, ...]
    step: float = 0.25
    pull_keys: str = DEFAULT_PULL_KEYS
    pay_keys: str = DEFAULT_PAY_KEYS
    dead_band: float = 0.08

    def __post_init__(self) -> None:
        n = len(self.cables)
        if n == 0:
            raise TeleopError("a tele-operation map needs at least one cable")
        if len(self.max_speed_m_s) != n:
            raise TeleopError(f"{n} cables but {len(self.max_speed_m_s)} max speeds",
                              hint="give one max speed per cable")
        if n > min(len(self.pull_keys), len(self.pay_keys)):
            raise TeleopError(f"{n} cables but keys for only {min(len(self.pull_keys), len(self.pay_keys))}",
                              hint="give one pull key and one pay-out key per cable")
        if any(not (v > 0) for v in self.max_speed_m_s):
            raise TeleopError(f"max speeds must be positive, got {self.max_speed_m_s}")
        if not (0 < self.step <= 1):
            raise TeleopError(f"step {self.step} must be in (0, 1]",
                              hint="e.g. 0.25: four presses to full speed")
        if not (0 <= self.dead_band < 1):
            raise TeleopError(f"dead band {self.dead_band} must be in [0, 1)")
        keys = self.pull_keys[:n] + self.pay_keys[:n]
        if len(set(keys)) != len(keys) or set(keys) & set(" rq"):
            raise TeleopError(f"keys {keys!r} clash (with each other or with space, r, q)",
                              hint="use distinct keys other than space, r and q")

    @classmethod
    def from_limits(cls, cables: list[dict[str, Any]], **options: Any) -> TeleopMap:
        """From a device's `info()["cables"]` ([{name, max_speed_m_s, …}, …]; limits may be nested)."""
        names = tuple(str(c["name"]) for c in cables)
        speeds = tuple(float(c.get("max_speed_m_s", c.get("limits", {}).get("max_speed_m_s", 0.0)))
                       for c in cables)
        return cls(names, speeds, **options)

    def help_text(self) -> str:
        """One line saying which key does what."""
        pairs = ", ".join(f"{self.pull_keys[i]}/{self.pay_keys[i]} {c} pull/pay out"
                          for i, c in enumerate(self.cables))
        return f"{pairs}; space hold, r relax, q quit"


@dataclass(frozen=True, slots=True)
class TeleopState:
    """The operator's sticks (one per cable, −1 pays out fully … +1 pulls fully) and the drive mode."""

    sticks: tuple[float, ...]
    drive: Drive = Drive.HOLD
    quit: bool = False

    @classmethod
    def initial(cls, keymap: TeleopMap) -> TeleopState:
        """Every stick centred, cables holding."""
        return cls(tuple(0.0 for _ in keymap.cables))


def _clamp(x: float) -> float:
    return max(-1.0, min(1.0, x))


def apply_key(state: TeleopState, key: str, keymap: TeleopMap) -> TeleopState:
    """The state after one key press (unknown keys change nothing)."""
    if key == "q":
        return replace(state, quit=True)
    if key == " ":
        return replace(state, sticks=tuple(0.0 for _ in state.sticks), drive=Drive.HOLD)
    if key == "r":
        return replace(state, sticks=tuple(0.0 for _ in state.sticks), drive=Drive.RELAX)
    n = len(keymap.cables)
    for i in range(n):
        delta = keymap.step if key == keymap.pull_keys[i] else 0.0
        if key == keymap.pay_keys[i]:
            delta = -keymap.step
        if delta:
            sticks = list(state.sticks)
            sticks[i] = _clamp(round(sticks[i] + delta, 9))
            return replace(state, sticks=tuple(sticks), drive=Drive.SPEED)
    return state


def axis_position(raw: int, dead_band: float) -> float:
    """A joystick axis value (−32767…32767) as a stick position in [-1, 1], zero inside the dead band.

    Up (negative raw on most sticks) pulls: the sign is flipped so that pushing the stick forward pays
    out and pulling it back pulls the cable in. Outside the dead band the map is linear and reaches
    ±1 at the axis' ends.
    """
    x = _clamp(-raw / JS_AXIS_MAX)
    if abs(x) <= dead_band:
        return 0.0
    sign = 1.0 if x > 0 else -1.0
    return sign * (abs(x) - dead_band) / (1.0 - dead_band)


def apply_axis(state: TeleopState, axis: int, raw: int, keymap: TeleopMap) -> TeleopState:
    """The state after a joystick axis moved (axes beyond the cables change nothing)."""
    if not 0 <= axis < len(keymap.cables):
        return state
    sticks = list(state.sticks)
    sticks[axis] = axis_position(raw, keymap.dead_band)
    return replace(state, sticks=tuple(sticks), drive=Drive.SPEED)


def apply_button(state: TeleopState, button: int, pressed: bool, keymap: TeleopMap) -> TeleopState:
    """The state after a joystick button: 0 holds, 1 relaxes (on press; releases change nothing)."""
    if not pressed:
        return state
    if button == 0:
        return apply_key(state, " ", keymap)
    if button == 1:
        return apply_key(state, "r", keymap)
    return state


def cable_speeds_m_s(state: TeleopState, keymap: TeleopMap) -> tuple[float, ...]:
    """Each cable's speed: stick × max speed, pulling (stick > 0) is a negative cable speed."""
    if state.drive is not Drive.SPEED:
        return tuple(0.0 for _ in keymap.cables)
    return tuple(-s * v for s, v in zip(state.sticks, keymap.max_speed_m_s, strict=True))


def cable_commands(state: TeleopState, keymap: TeleopMap) -> list[dict[str, Any]]:
    """The fleet's cable commands for the state (speed mode; relaxed when relaxing)."""
    if state.drive is Drive.RELAX:
        return [{"cable": c, "mode": "relaxed", "setpoint": 0.0} for c in keymap.cables]
    speeds = cable_speeds_m_s(state, keymap)
    return [{"cable": c, "mode": "speed", "setpoint": v} for c, v in zip(keymap.cables, speeds, strict=True)]


@dataclass(frozen=True, slots=True)
class JsEvent:
    """One Linux joystick event."""

    time_ms: int
    value: int
    kind: int
    number: int

    @property
    def is_axis(self) -> bool:
        """An axis moved (or its initial value)."""
        return bool(self.kind & JS_EVENT_AXIS)

    @property
    def is_button(self) -> bool:
        """A button changed (or its initial value)."""
        return bool(self.kind & JS_EVENT_BUTTON)


def parse_js_events(data: bytes) -> tuple[list[JsEvent], bytes]:
    """The whole events in `data` and the bytes left over (a partial event, for the next read)."""
    whole = len(data) - len(data) % JS_EVENT_SIZE
    events = [JsEvent(*struct.unpack_from(JS_EVENT_FORMAT, data, k)) for k in range(0, whole, JS_EVENT_SIZE)]
    return events, data[whole:]


def apply_js_event(state: TeleopState, event: JsEvent, keymap: TeleopMap) -> TeleopState:
    """The state after one joystick event (initial button states are ignored)."""
    if event.is_axis:
        return apply_axis(state, event.number, event.value, keymap)
    if event.is_button and not event.kind & JS_EVENT_INIT:
        return apply_button(state, event.number, event.value != 0, keymap)
    return state


def status_line(state: TeleopState, keymap: TeleopMap) -> str:
    """A one-line view of the sticks and speeds, for the terminal."""
    speeds = cable_speeds_m_s(state, keymap)
    parts = [f"{c} {s:+.2f} ({v * 1000:+.0f} mm/s)"
             for c, s, v in zip(keymap.cables, state.sticks, speeds, strict=True)]
    return f"[{state.drive.value:5}] " + "  ".join(parts)
