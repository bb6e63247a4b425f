"""DeviceRecorder: one device's cable telemetry, events and body, for its agent process."""

from __future__ import annotations

import math
from itertools import chain
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from spirob_fleet.cable.models import GroupInfo, GroupState
from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import RecordingError
from spirob_fleet.recording.stream import ProcessRecorder

FLUSH_INTERVAL_S = 1.0
"""Default batching interval of telemetry (wall time): a crash loses at most this much of it, plus
rerun's own file-writer latency (tests/recording/test_crash.py SIGKILLs a 1 kHz writer and checks).
Each flush costs about 1 ms of CPU whatever its size (six send_columns), so at 1 kHz a 1 s interval
keeps the recorder near 3-4 µs per sample; events and body poses are not batched by us (rerun's
own batcher writes them within its 200 ms tick)."""

_READING = attrgetter("length_m", "speed_m_s", "tension_n", "motor_current_a", "motor_temp_c")
_CABLES = attrgetter("cables")
_STAMP = attrgetter("stamp_s")
_SETPOINTS = attrgetter("setpoints")
_READING_FIELDS = ("length_m", "speed_m_s", "tension_n", "motor_current_a", "motor_temp_c")


class DeviceRecorder(ProcessRecorder):
    """Records a device: cable series batched with send_columns, events, lifecycle and the body in 3-D.

    `state()` only appends to a list (about a microsecond); every `flush_interval_s` of wall time the
    batch goes out as one send_columns per field, all cables in it, on both the device clock and wall time.
    Call `state`, `body` and `flush` from one thread (the telemetry loop); `event` from any thread.
    With `log_changes` (default) lifecycle, fault and mode changes seen in the states are logged as
    events; a caller that reports those through `event()` itself (the DeviceAgent) passes False.
    """

    def __init__(self, run_dir: Path, recording_id: str, group_info: GroupInfo, *,
                 flush_interval_s: float = FLUSH_INTERVAL_S, process: str | None = None,
                 log_changes: bool = True) -> None:
        if not (flush_interval_s > 0 and math.isfinite(flush_interval_s)):
            raise RecordingError(f"flush_interval_s must be > 0, got {flush_interval_s}")
        self.info = group_info
        self.device = paths.check_name(group_info.device, "device")
        self._cables = tuple(paths.check_name(c.name, "cable") for c in group_info.cables)
        self._n_cables = len(self._cables)
        self._fields = tuple(f for f in _READING_FIELDS
                             if f != "motor_temp_c" or group_info.reports_temperature)
        self._field_idx = [_READING_FIELDS.index(f) for f in self._fields]
        self._entities = [paths.telemetry(self.device, f) for f in (*self._fields, "setpoint")]
        super().__init__(run_dir, recording_id, process or f"agent-{self.device}", device=self.device)
        self.flush_interval_s = float(flush_interval_s)
        self.log_changes = log_changes
        self._states: list[GroupState] = []
        self._walls: list[float] = []
        self._next_flush_s = -math.inf
        self._last_stamp_s: float | None = None
        self._lifecycle: object = None
        self._fault: str | None = None
        self._modes: tuple = ()
        self._log_static(paths.device_root(self.device), rr.AnyValues(
            kind=group_info.kind, cables=",".join(self._cables), read_only=group_info.read_only))
        for entity in self._entities:
            self._log_static(entity, rr.SeriesLines(names=list(self._cables)))

    def state(self, state: GroupState, wall_s: float) -> None:
        """Buffer one telemetry sample; flushes when the interval has passed; logs lifecycle/fault changes."""
        n = self._n_cables
        if len(state.cables) != n or len(state.setpoints) != n:
            raise RecordingError(
                f"{self.device}: state has {len(state.cables)} cables and {len(state.setpoints)} setpoints, "
                f"the device has {n} cables", hint="record states of the device this recorder was opened for")
        self._states.append(state)
        self._walls.append(wall_s)
        self._last_stamp_s = state.stamp_s
        if self.log_changes and (state.lifecycle is not self._lifecycle or state.fault != self._fault
                                 or state.modes != self._modes):
            self._on_change(state, wall_s)
        if wall_s >= self._next_flush_s:
            if self._next_flush_s == -math.inf:
                self._next_flush_s = wall_s + self.flush_interval_s
            else:
                self.flush()

    def _on_change(self, state: GroupState, wall_s: float) -> None:
        if state.lifecycle is not self._lifecycle:
            self._log_event(paths.device_events(self.device), "lifecycle", f"lifecycle {state.lifecycle}",
                            wall_s, state.stamp_s, {"lifecycle": str(state.lifecycle),
                                                    "previous": None if self._lifecycle is None
                                                    else str(self._lifecycle)}, "INFO")
        if state.fault != self._fault and state.fault is not None:
            self._log_event(paths.device_events(self.device), "fault", state.fault, wall_s, state.stamp_s,
                            {"fault": state.fault, "lifecycle": str(state.lifecycle)}, "ERROR")
        if state.modes != self._modes:
            modes = {c: str(m) for c, m in zip(self._cables, state.modes, strict=False)}
            self._log_event(paths.device_events(self.device), "mode", ", ".join(f"{c}={m}" for c, m in
                            modes.items()), wall_s, state.stamp_s, {"modes": modes}, "DEBUG")
        self._lifecycle, self._fault, self._modes = state.lifecycle, state.fault, state.modes

    def flush(self) -> None:
        """Send the buffered telemetry now (one send_columns per field, all cables in it)."""
        states, walls = self._states, self._walls
        if states and self._closed:
            self._states, self._walls = [], []
            raise RecordingError(f"recorder of {self.device} is closed", hint="open a new recorder")
        if states:
            self._states, self._walls = [], []
            n, n_cables = len(states), len(self._cables)
            k = len(_READING_FIELDS)
            stamps = np.fromiter(map(_STAMP, states), np.float64, n)
            flat = chain.from_iterable(map(_READING, chain.from_iterable(map(_CABLES, states))))
            readings = np.fromiter(flat, np.float64, n * n_cables * k).reshape(n, n_cables, k)
            setpoints = np.fromiter(chain.from_iterable(map(_SETPOINTS, states)), np.float64,
                                    n * n_cables).reshape(n, n_cables)
            indexes = [rr.TimeColumn(paths.DEVICE_TIMELINE, duration=stamps),
                       rr.TimeColumn(paths.WALL_TIMELINE, timestamp=np.asarray(walls, np.float64))]
            lengths = [n_cables] * n
            with self._lock:
                for entity, f in zip(self._entities, self._field_idx, strict=False):
                    self.stream.send_columns(entity, indexes=indexes, columns=rr.Scalars.columns(
                        scalars=readings[:, :, f].ravel()).partition(lengths))
                self.stream.send_columns(self._entities[-1], indexes=indexes, columns=rr.Scalars.columns(
                    scalars=setpoints.ravel()).partition(lengths))
            self._next_flush_s = walls[-1] + self.flush_interval_s

    def event(self, kind: str, message: str, wall_s: float, data: dict[str, Any] | None = None,
              level: str = "INFO") -> None:
        """Log an event (contact, limit, fault, grasp…) at wall time and the latest device time."""
        paths.check_name(kind, "event kind")
        self._log_event(paths.device_events(self.device), kind, message, wall_s, self._last_stamp_s,
                        data, level)

    def body(self, points_m: np.ndarray, wall_s: float, widths_m: np.ndarray | float | None = None) -> None:
        """The arm's centre line (N×3 points, m) as a line strip, and its units as boxes between points."""
        pts = np.asarray(points_m, np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2 or not np.all(np.isfinite(pts)):
            raise RecordingError(f"{self.device}: body points must be a finite N×3 array with N ≥ 2, "
                                 f"got shape {pts.shape}")
        seg = np.diff(pts, axis=0)
        lengths = np.linalg.norm(seg, axis=1)
        if widths_m is None:
            widths = np.full(len(seg), max(float(lengths.mean()), 1e-4))
        else:
            widths = np.broadcast_to(np.asarray(widths_m, np.float64), (len(seg),))
        d = seg / np.maximum(lengths, 1e-12)[:, None]
        quats = np.stack([np.zeros(len(d)), -d[:, 2], d[:, 1], 1.0 + d[:, 0]], axis=1)  # x axis -> d
        flip = quats[:, 3] < 1e-9  # d is -x: turn half a turn about z
        quats[flip] = (0.0, 0.0, 1.0, 0.0)
        quats /= np.linalg.norm(quats, axis=1)[:, None]
        half = np.stack([lengths / 2, widths / 2, widths / 2], axis=1)
        self._log(paths.device_body(self.device), wall_s, self._last_stamp_s,
                  rr.LineStrips3D([pts]),
                  rr.Boxes3D(centers=pts[:-1] + seg / 2, half_sizes=half, quaternions=quats))

    def close(self) -> None:
        """Flush the last batch, then close the file."""
        if not self._closed:
            self.flush()
        super().close()
