"""Homing: where a cable's length 0 ("arm straight") is, found once and kept across restarts.

A device file declares its method under `homing`:
- `operator`: the operator straightens the arm and confirms it; the cables' present lengths become 0;
- `hard_stop`: each cable moves at `speed_m_s` (pulling in or paying out) until its tension (the
  motor current through the transmission) reaches `tension_n`: the stop, which lies at
  `stop_length_m` in home coordinates;
- `slack_to_taut`: each cable pays out `slack_m` (so it is slack), then pulls in at `speed_m_s` until
  its tension reaches `tension_n`: the point where it just turns taut on the straight arm, at
  `stop_length_m` (usually 0).

`HomingRun` is the search, a small state machine stepped by the group's poll on the backend's own
(raw) lengths; the group applies the home it finds as an offset, so limits count from the home.
`HomeStore` persists a device's home with the motors' multi-turn positions (see the dji_can backend
for how they are checked against the encoders when the agent comes back).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from spirob_fleet.atomic import write_bytes_atomic
from spirob_fleet.cable.models import CableMode, CableReading
from spirob_fleet.errors import ConfigError

ARRIVED_M = 0.001
SETTLED_M_S = 0.002
"""The pay-out phase is over once the cable is this close to its target and this slow."""
UNDER_WAY_M = 0.002
"""A search counts tension only once under way (this far, or at half its speed): starting from rest
takes a kick of current against stiction that is no stop. So a search must start off its stop."""
CONFIRM_S = 0.1
"""The tension must stay at or above the threshold this long (device clock) to mark the stop, and a
pay-out must stay settled this long: a transient of the loop (a stalled host, a noisy sample) does not."""


class HomingMethod(StrEnum):
    """How a device finds its cables' zero."""

    OPERATOR = "operator"
    HARD_STOP = "hard_stop"
    SLACK_TO_TAUT = "slack_to_taut"


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class HomingSpec(_Frozen):
    """`homing` in a device file."""

    method: HomingMethod
    speed_m_s: float = Field(0.005, gt=0, le=0.05, description="search speed")
    search: Literal["pull_in", "pay_out"] = Field("pull_in", description="hard_stop: which way the stop is")
    tension_n: float = Field(5.0, gt=0, le=500, description="tension that marks the stop (or taut)")
    stop_length_m: float = Field(0.0, ge=-1, le=1, description="the found point's length from home")
    slack_m: float = Field(0.01, ge=0, le=0.2, description="slack_to_taut: pay out this much first")
    max_travel_m: float = Field(0.1, gt=0, le=1.0, description="give up after this much search travel")
    tolerance_rotor_ticks: int = Field(
        512, ge=1, le=4095, description="restart: how far (rotor encoder ticks, 8192 a turn) a motor may "
                                        "have turned while the agent was down and the home still be kept")
    state_file: str | None = Field(None, description="where the home persists (default: "
                                                     "$XDG_STATE_HOME/spirob-fleet/<device>.home.json)")

    def state_path(self, device: str) -> Path:
        """The file the device's home persists in."""
        if self.state_file is not None:
            return Path(self.state_file).expanduser()
        base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
        return Path(base) / "spirob-fleet" / f"{device}.home.json"


class HomeCable(_Frozen):
    """One cable's persisted home: its raw length at home and the motor's last multi-turn position."""

    name: str
    home_raw_m: float
    last_rotor_ticks: int


class HomeRecord(_Frozen):
    """A device's persisted home."""

    device: str
    method: HomingMethod
    saved_unix_s: float
    cables: tuple[HomeCable, ...]


class HomeStore:
    """Reads and writes one device's home record (atomically: a crash never leaves half a file)."""

    def __init__(self, path: Path, device: str) -> None:
        self.path, self.device = path, device

    def load(self) -> HomeRecord | None:
        """The record, None if there is none; ConfigError if the file is not a home record."""
        try:
            text = self.path.read_text()
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise ConfigError(f"cannot read the home of {self.device!r} from {self.path}: {exc}",
                              hint="check the file's permissions, or delete it and home the device again") \
                from None
        try:
            record = HomeRecord.model_validate_json(text)
        except ValidationError as exc:
            raise ConfigError(f"{self.path} is not a home record: {exc.errors()[0]['msg']}",
                              hint="delete it and home the device again") from None
        if record.device != self.device:
            raise ConfigError(f"{self.path} holds the home of {record.device!r}, not {self.device!r}",
                              hint="give each device its own homing.state_file")
        return record

    def save(self, method: HomingMethod, cables: Sequence[HomeCable]) -> None:
        """Persist the home and the motors' present multi-turn positions."""
        record = HomeRecord(device=self.device, method=method, saved_unix_s=time.time(), cables=tuple(cables))
        write_bytes_atomic(self.path, (json.dumps(record.model_dump(mode="json"), indent=1) + "\n").encode())

    def clear(self) -> None:
        """Forget the home (it no longer matches the motors)."""
        self.path.unlink(missing_ok=True)


class HomingRun:
    """The search for every cable's home, stepped with the group's raw readings."""

    def __init__(self, spec: HomingSpec, start: Sequence[CableReading]) -> None:
        if spec.method is HomingMethod.OPERATOR:
            raise ValueError("the operator method has no search: confirm the arm is straight instead")
        self.spec = spec
        n = len(start)
        pay_out_first = spec.method is HomingMethod.SLACK_TO_TAUT and spec.slack_m > 0
        self._phase = ["payout" if pay_out_first else "search"] * n
        self._target = [r.length_m + spec.slack_m for r in start]
        self._search_from = [r.length_m for r in start]
        self._since_s: list[float | None] = [None] * n  # when the condition the phase waits for began
        self._under_way = [False] * n  # the search reached half its speed: stiction's kick is behind it
        self.homes_raw_m: list[float | None] = [None] * n
        self.failure: str | None = None

    @property
    def done(self) -> bool:
        """Every cable found its home."""
        return all(h is not None for h in self.homes_raw_m)

    def _held(self, i: int, condition: bool, now_s: float) -> bool:
        """Whether `condition` has held for CONFIRM_S on cable i."""
        if not condition:
            self._since_s[i] = None
            return False
        if self._since_s[i] is None:
            self._since_s[i] = now_s
        return now_s - self._since_s[i] >= CONFIRM_S  # type: ignore[operator]

    def step(self, readings: Sequence[CableReading], names: Sequence[str],
             now_s: float) -> list[tuple[int, CableMode, float]]:
        """The commands (raw lengths) this poll asks for; sets `failure` or `homes_raw_m` as it goes."""
        spec = self.spec
        out: list[tuple[int, CableMode, float]] = []
        pull_in = spec.method is HomingMethod.SLACK_TO_TAUT or spec.search == "pull_in"
        speed = -spec.speed_m_s if pull_in else spec.speed_m_s
        for i, r in enumerate(readings):
            phase = self._phase[i]
            if phase == "payout":
                settled = abs(r.length_m - self._target[i]) < ARRIVED_M and abs(r.speed_m_s) < SETTLED_M_S
                if self._held(i, settled, now_s):
                    self._since_s[i] = None
                    if r.tension_n >= spec.tension_n:
                        self.failure = (f"{names[i]}: still taut ({r.tension_n:.1f} N) after paying out "
                                        f"{spec.slack_m * 1000:.0f} mm")
                        return []
                    self._phase[i], self._search_from[i] = "search", r.length_m
                    out.append((i, CableMode.SPEED, speed))
                else:
                    out.append((i, CableMode.POSITION, self._target[i]))
            elif phase == "search":
                travelled_m = abs(r.length_m - self._search_from[i])
                if abs(r.speed_m_s) >= 0.5 * spec.speed_m_s or travelled_m > UNDER_WAY_M:
                    self._under_way[i] = True
                if self._held(i, self._under_way[i] and r.tension_n >= spec.tension_n, now_s):
                    self._phase[i] = "found"
                    self.homes_raw_m[i] = r.length_m - spec.stop_length_m
                    out.append((i, CableMode.POSITION, r.length_m))
                elif abs(r.length_m - self._search_from[i]) > spec.max_travel_m:
                    what = "stop" if spec.method is HomingMethod.HARD_STOP else "taut"
                    self.failure = (f"{names[i]}: no {what} found within {spec.max_travel_m * 1000:.0f} mm "
                                    f"(tension {r.tension_n:.1f} N, threshold {spec.tension_n:g} N)")
                    return []
                else:
                    out.append((i, CableMode.SPEED, speed))
        return out
