"""Observers of a mission run: progress on the terminal, steps into rerun."""

from __future__ import annotations

import re
import sys
import time
from typing import Any, TextIO

from spirob_fleet.mission.record import StepRecord

_MARK = {"success": "ok", "failure": "FAILED", "timeout": "TIMEOUT", "aborted": "aborted"}


class ProgressPrinter:
    """One line per step start and end, with its time and what decided it."""

    def __init__(self, stream: TextIO | None = None, *, leaves_only: bool = False) -> None:
        self.stream = stream or sys.stdout
        self.leaves_only = leaves_only
        self.t0 = time.monotonic()

    def _line(self, text: str) -> None:
        print(f"[{time.monotonic() - self.t0:7.2f} s] {text}", file=self.stream, flush=True)

    def step_started(self, record: StepRecord) -> None:
        if record.type in ("sequence", "cycle") and self.leaves_only:
            return
        self._line(f"> {record.path or '-'} {record.name}")

    def step_finished(self, record: StepRecord) -> None:
        mark = _MARK.get(record.status, record.status)
        if record.measured.get("skipped"):
            mark += " (skipped)"
        took = f" in {record.duration_s:.2f} s" if record.duration_s is not None else ""
        detail = f": {record.message}" if record.message else ""
        self._line(f"  {record.path or '-'} {record.name} {mark}{took}{detail}")

    def message(self, text: str) -> None:
        self._line(text)


def _scalars(measured: dict[str, Any]) -> dict[str, float]:
    return {
        k: float(v) for k, v in measured.items() if isinstance(v, int | float) and not isinstance(v, bool)
    }


class RecorderObserver:
    """Steps as rerun text log and timeline, through a `MissionRecorder`."""

    def __init__(self, recorder: Any) -> None:
        self.recorder = recorder

    def _key(self, record: StepRecord) -> str:
        """An entity-path-safe step key: its path in the mission tree and its name."""
        raw = f"{record.path or 'mission'}-{record.name}" if record.path else "mission"
        return re.sub(r"[^A-Za-z0-9_.\-]", "_", raw.replace("[", "_").replace("]", ""))

    def step_started(self, record: StepRecord) -> None:
        params = {"attempt": record.attempts}
        self.recorder.step_started(self._key(record), record.type, time.time(), params=params)

    def step_finished(self, record: StepRecord) -> None:
        self.recorder.step_finished(
            self._key(record),
            record.status,
            time.time(),
            measured=_scalars(record.measured),
            message=record.message,
        )

    def message(self, text: str) -> None:
        self.recorder.text(text, time.time())
