"""ProcessRecorder: one rerun recording stream of one process, saved to runs/<run_id>/<process>.rrd."""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path
from typing import Any

import rerun as rr

from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import RecordingError
from spirob_fleet.recording.runs import APPLICATION_ID, MANIFEST, Run

LEVELS = ("TRACE", "DEBUG", "INFO", "WARN", "ERROR", "CRITICAL")
"""rerun TextLog levels accepted by the recorders."""


def to_json(data: dict[str, Any] | None) -> str:
    """Compact JSON of an event's data; values json cannot hold become strings."""
    return json.dumps(data or {}, default=str, separators=(",", ":"), allow_nan=True)


class ProcessRecorder:
    """One process's rerun stream: file sink, no viewer, shared recording id; a context manager."""

    def __init__(self, run_dir: Path, recording_id: str, process: str, *, device: str | None = None,
                 application_id: str = APPLICATION_ID) -> None:
        paths.check_name(process, "process")
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.path = self.run_dir / f"{process}.rrd"
        self.process = process
        self.recording_id = recording_id
        self.stream = rr.RecordingStream(application_id, recording_id=recording_id)
        self.stream.save(self.path)
        self._lock = threading.Lock()
        self._closed = False
        if (self.run_dir / MANIFEST).exists():
            Run(self.run_dir).add_file(process, self.path.name, device)

    def _check_open(self) -> None:
        if self._closed:
            raise RecordingError(f"recorder of {self.process} is closed", hint="open a new recorder")

    def _log(self, entity: str, wall_s: float, device_s: float | None, *archetypes: Any) -> None:
        """Log archetypes at wall time (and device time when known); thread-safe."""
        self._check_open()
        if not math.isfinite(wall_s):
            raise RecordingError(f"wall_s must be finite, got {wall_s}")
        with self._lock:
            self.stream.reset_time()
            self.stream.set_time(paths.WALL_TIMELINE, timestamp=wall_s)
            if device_s is not None:
                self.stream.set_time(paths.DEVICE_TIMELINE, duration=device_s)
            self.stream.log(entity, *archetypes)

    def _log_event(self, entity: str, kind: str, message: str, wall_s: float, device_s: float | None,
                   data: dict[str, Any] | None, level: str) -> None:
        if level not in LEVELS:
            raise RecordingError(f"unknown log level {level!r}", hint=f"one of {', '.join(LEVELS)}")
        self._log(entity, wall_s, device_s, rr.TextLog(f"[{kind}] {message}", level=level),
                  rr.AnyValues(kind=kind, data_json=to_json(data)))

    def _log_static(self, entity: str, *archetypes: Any) -> None:
        self._check_open()
        with self._lock:
            self.stream.log(entity, *archetypes, static=True)

    def flush(self) -> None:
        """Write what is buffered to the file now."""
        if not self._closed:
            self.stream.flush()

    def close(self) -> None:
        """Flush, write the file's footer and detach the sink; later calls raise RecordingError."""
        if self._closed:
            return
        self.flush()
        self._closed = True
        self.stream.disconnect()

    def __enter__(self) -> ProcessRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
