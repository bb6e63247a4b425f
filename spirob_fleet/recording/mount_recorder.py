"""MountRecorder: a pose device (the rigid arm a gripper hangs from): its pose and trajectory, batched."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from spirob_fleet.recording import paths
from spirob_fleet.recording.device import FLUSH_INTERVAL_S
from spirob_fleet.recording.errors import RecordingError
from spirob_fleet.recording.stream import ProcessRecorder


class MountRecorder(ProcessRecorder):
    """Records a pose mount's states (stamp_s, position_m, quat_wxyz, lifecycle, moving, fault).

    Poses go out with send_columns every `flush_interval_s` on both timelines, as Transform3D at
    /devices/<dev>/pose and Points3D at /devices/<dev>/trajectory; events as for DeviceRecorder.
    """

    def __init__(self, run_dir: Path, recording_id: str, info: Any, *,
                 flush_interval_s: float = FLUSH_INTERVAL_S, process: str | None = None,
                 log_changes: bool = True) -> None:
        if not (flush_interval_s > 0 and math.isfinite(flush_interval_s)):
            raise RecordingError(f"flush_interval_s must be > 0, got {flush_interval_s}")
        self.device = paths.check_name(info.device, "device")
        super().__init__(run_dir, recording_id, process or f"agent-{self.device}", device=self.device)
        self.flush_interval_s = float(flush_interval_s)
        self.log_changes = log_changes
        self._rows: list[tuple[float, ...]] = []
        self._next_flush_s = -math.inf
        self._last_stamp_s: float | None = None
        self._lifecycle: object = None
        self._fault: str | None = None
        self._log_static(paths.device_root(self.device), rr.AnyValues(kind=info.kind, cables="", mount=True,
                                                                      read_only=info.read_only))

    def state(self, state: Any, wall_s: float) -> None:
        """Buffer one pose sample; flushes when the interval has passed."""
        p, q = state.position_m, state.quat_wxyz
        self._rows.append((state.stamp_s, wall_s, p[0], p[1], p[2], q[1], q[2], q[3], q[0]))
        self._last_stamp_s = state.stamp_s
        if self.log_changes and (state.lifecycle is not self._lifecycle or state.fault != self._fault):
            if state.lifecycle is not self._lifecycle:
                self._log_event(paths.device_events(self.device), "lifecycle", f"lifecycle {state.lifecycle}",
                                wall_s, state.stamp_s, {"lifecycle": str(state.lifecycle)}, "INFO")
            if state.fault is not None and state.fault != self._fault:
                self._log_event(paths.device_events(self.device), "fault", state.fault, wall_s,
                                state.stamp_s, {"fault": state.fault}, "ERROR")
            self._lifecycle, self._fault = state.lifecycle, state.fault
        if wall_s >= self._next_flush_s:
            if self._next_flush_s == -math.inf:
                self._next_flush_s = wall_s + self.flush_interval_s
            else:
                self.flush()

    def event(self, kind: str, message: str, wall_s: float, data: dict[str, Any] | None = None,
              level: str = "INFO") -> None:
        """Log an event at wall time and the latest device time."""
        paths.check_name(kind, "event kind")
        self._log_event(paths.device_events(self.device), kind, message, wall_s, self._last_stamp_s,
                        data, level)

    def flush(self) -> None:
        """Send the buffered poses now."""
        rows = self._rows
        if not rows or self._closed:
            return
        self._rows = []
        a = np.asarray(rows, np.float64)
        idx = [rr.TimeColumn(paths.DEVICE_TIMELINE, duration=a[:, 0]),
               rr.TimeColumn(paths.WALL_TIMELINE, timestamp=a[:, 1])]
        with self._lock:
            pose = rr.Transform3D.columns(translation=a[:, 2:5], quaternion=a[:, 5:9])
            self.stream.send_columns(paths.device_pose(self.device), indexes=idx, columns=pose)
            self.stream.send_columns(paths.device_trajectory(self.device), indexes=idx,
                                     columns=rr.Points3D.columns(positions=a[:, 2:5]))
        self._next_flush_s = a[-1, 1] + self.flush_interval_s

    def close(self) -> None:
        """Flush the last batch, then close the file."""
        if not self._closed:
            self.flush()
        super().close()
