"""DroneRecorder: the drone's trajectory, attitude, mode and arming, batched like cable telemetry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import rerun as rr

from spirob_fleet.recording import paths
from spirob_fleet.recording.device import FLUSH_INTERVAL_S
from spirob_fleet.recording.errors import RecordingError
from spirob_fleet.recording.stream import ProcessRecorder


def quat_to_rpy_deg(q_xyzw: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw in degrees (ZYX convention) of N×4 quaternions xyzw."""
    x, y, z, w = (q_xyzw[:, i] for i in range(4))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.degrees(np.stack([roll, pitch, yaw], axis=1))


class DroneRecorder(ProcessRecorder):
    """Records a drone: pose as Transform3D + trajectory points + attitude series; mode/armed changes."""

    def __init__(self, run_dir: Path, recording_id: str, drone: str = "drone", *,
                 flush_interval_s: float = FLUSH_INTERVAL_S, process: str | None = None) -> None:
        self.drone = paths.check_name(drone, "drone")
        super().__init__(run_dir, recording_id, process or f"drone-{self.drone}")
        self.flush_interval_s = float(flush_interval_s)
        self._rows: list[tuple[float, ...]] = []
        self._next_flush_s = -math.inf
        self._mode: str | None = None
        self._armed: bool | None = None

    def pose(self, position_m: tuple[float, float, float], quat_xyzw: tuple[float, float, float, float],
             wall_s: float) -> None:
        """One pose sample (local frame, z up, m; attitude as quaternion xyzw), buffered."""
        self._rows.append((wall_s, *position_m, *quat_xyzw))
        if wall_s >= self._next_flush_s:
            if self._next_flush_s == -math.inf:
                self._next_flush_s = wall_s + self.flush_interval_s
            else:
                self.flush()

    def status(self, mode: str, armed: bool, wall_s: float) -> None:
        """Flight mode and arming; logged as an event when either changes, armed also as a 0/1 series."""
        if mode == self._mode and armed == self._armed:
            return
        text = f"mode {mode}, {'armed' if armed else 'disarmed'}"
        data = {"mode": mode, "armed": bool(armed), "previous_mode": self._mode}
        self._log_event(paths.drone_events(self.drone), "mode", text, wall_s, None, data, "INFO")
        self._log(paths.drone_armed(self.drone), wall_s, None, rr.Scalars(1.0 if armed else 0.0))
        self._mode, self._armed = mode, armed

    def flush(self) -> None:
        """Send the buffered pose samples now."""
        rows = self._rows
        if not rows or self._closed:
            return
        self._rows = []
        a = np.asarray(rows, np.float64)
        if a.shape[1] != 8 or not np.all(np.isfinite(a)):
            raise RecordingError(f"{self.drone}: poses must be finite 3-vectors and quaternions")
        times = [rr.TimeColumn(paths.WALL_TIMELINE, timestamp=a[:, 0])]
        rpy = quat_to_rpy_deg(a[:, 4:8])
        with self._lock:
            pose = rr.Transform3D.columns(translation=a[:, 1:4], quaternion=a[:, 4:8])
            self.stream.send_columns(paths.drone_pose(self.drone), indexes=times, columns=pose)
            self.stream.send_columns(paths.drone_trajectory(self.drone), indexes=times,
                                     columns=rr.Points3D.columns(positions=a[:, 1:4]))
            for i, axis in enumerate(("roll", "pitch", "yaw")):
                self.stream.send_columns(paths.drone_attitude(self.drone, axis), indexes=times,
                                         columns=rr.Scalars.columns(scalars=rpy[:, i]))
        self._next_flush_s = a[-1, 0] + self.flush_interval_s

    def close(self) -> None:
        """Flush the last batch, then close the file."""
        if not self._closed:
            self.flush()
        super().close()
