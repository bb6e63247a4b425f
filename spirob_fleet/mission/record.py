"""What a mission run produced: one record per step (a tree), and the result file."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from spirob_fleet.atomic import jsonable, write_json_atomic

__all__ = ["StepRecord", "write_json_atomic"]


@dataclass
class StepRecord:
    """One step's outcome: status, timings, attempts and the measured values that decided it."""

    path: str
    type: str
    name: str
    status: str = "pending"  # pending, running, success, failure, skipped, timeout, aborted
    started_s: float | None = None
    ended_s: float | None = None
    attempts: int = 0
    message: str = ""
    measured: dict[str, Any] = field(default_factory=dict)
    children: list[StepRecord] = field(default_factory=list)
    recovery: StepRecord | None = None

    @property
    def duration_s(self) -> float | None:
        if self.started_s is None or self.ended_s is None:
            return None
        return self.ended_s - self.started_s

    def to_dict(self) -> dict[str, Any]:
        out = {
            "path": self.path,
            "type": self.type,
            "name": self.name,
            "status": self.status,
            "started_s": self.started_s,
            "ended_s": self.ended_s,
            "duration_s": self.duration_s,
            "attempts": self.attempts,
            "message": self.message,
            "measured": jsonable(self.measured),
        }
        if self.children:
            out["children"] = [c.to_dict() for c in self.children]
        if self.recovery is not None:
            out["recovery"] = self.recovery.to_dict()
        return out

    def walk(self):
        """This record and every record below it."""
        yield self
        for child in self.children:
            yield from child.walk()
        if self.recovery is not None:
            yield from self.recovery.walk()
