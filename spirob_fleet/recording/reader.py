"""Read spirob-fleet .rrd files back with rerun's own reader (rerun.chunk.RrdReader).

A file closed cleanly has a footer and is opened as a LazyStore (only the chunks asked for are
loaded); a file without one (its process was killed) is read as a stream, which scans it whole.
A file whose last frame was cut short is first repaired into a temporary copy with rerun's own
`rerun rrd merge --continue-on-error`, which keeps every complete frame.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import CorruptRun

SCALARS = "Scalars:scalars"
"""Column of a Scalars archetype in a chunk's record batch."""


@dataclass(frozen=True, slots=True)
class Event:
    """One logged event read back (device, mission step or drone)."""

    entity: str
    wall_s: float
    device_s: float | None
    kind: str
    text: str
    level: str
    data: dict[str, Any] = field(default_factory=dict)


def _ns_to_s(col: pa.Array) -> np.ndarray:
    return col.view(pa.int64()).to_numpy(zero_copy_only=False) / 1e9


def _first(value: list | None) -> Any:
    return value[0] if value else None


class RrdFile:
    """One .rrd file opened for reading; raises CorruptRun if rerun cannot read it."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.repaired = False
        self._tmp: tempfile.TemporaryDirectory | None = None
        if not self.path.is_file():
            raise CorruptRun(f"{self.path}: no such file", hint="was the run folder copied whole?")
        try:
            recordings, caught = self._open(self.path)
        except RuntimeError as exc:
            recordings, caught = self._open_repaired(exc)
        if not recordings:
            raise CorruptRun(f"{self.path}: holds no recording", hint="was it written by spirob-fleet?")
        self.recording_id = recordings[0].recording_id
        self.application_id = recordings[0].application_id
        self.complete = not self.repaired and not any("footer" in str(w.message) for w in caught)
        self._store = None
        if self.complete or self.repaired:
            try:
                self._store = self._reader.store()
            except (ValueError, RuntimeError):
                self.complete = False

    def _open(self, path: Path) -> tuple[list, list]:
        from rerun.chunk import RrdReader

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            self._reader = RrdReader(path)
            recordings = self._reader.recordings()
        return recordings, caught

    def _open_repaired(self, error: Exception) -> tuple[list, list]:
        """Copy the complete frames of a file cut short (a killed writer) and open the copy."""
        self._tmp = tempfile.TemporaryDirectory(prefix="spirob-rrd-")
        fixed = Path(self._tmp.name) / self.path.name
        proc = subprocess.run([sys.executable, "-m", "rerun", "rrd", "merge", "--continue-on-error",
                               str(self.path), "-o", str(fixed)], capture_output=True, text=True)
        try:
            if proc.returncode != 0 or not fixed.is_file():
                raise RuntimeError(proc.stderr.strip().splitlines()[-1:] or "repair failed")
            self.repaired = True
            return self._open(fixed)
        except RuntimeError as exc:
            raise CorruptRun(f"{self.path}: rerun cannot read it: {error}",
                             hint="check it with `rerun rrd verify`; remove or replace the file") from exc

    def entity_paths(self) -> list[str]:
        """Entity paths in the file (cheap with a footer, a full scan without)."""
        if self._store is not None:
            return list(self._store.schema().entity_paths())
        return sorted({c.entity_path for c in self._stream(None)})

    def _stream(self, content: str | list[str] | None, **kw: Any):
        try:
            if self._store is not None:
                s = self._store.stream()
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    s = self._reader.stream()
            return s.filter(content=content, **kw) if content is not None or kw else s
        except (ValueError, RuntimeError) as exc:
            raise CorruptRun(f"{self.path}: {exc}") from exc

    def batches(self, content: str | list[str], **kw: Any) -> Iterator[tuple[str, pa.RecordBatch]]:
        """(entity path, record batch) of every chunk matching an entity filter."""
        try:
            for chunk in self._stream(content, **kw):
                yield chunk.entity_path, chunk.to_record_batch()
        except (ValueError, RuntimeError, OSError) as exc:
            raise CorruptRun(f"{self.path}: reading failed: {exc}",
                             hint="check the file with `rerun rrd verify`") from exc

    def static_values(self, entity: str) -> dict[str, Any]:
        """The static AnyValues of an entity as {component: first value}."""
        out: dict[str, Any] = {}
        for _, rb in self.batches(entity, is_static=True):
            for name in rb.schema.names:
                if not name.startswith("rerun.") and ":" not in name:
                    out[name] = _first(rb.column(name)[0].as_py())
        return out

    def series(self, entity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(device_time_s, wall_time_s, values rows×instances) of a Scalars entity, sorted by wall time."""
        batches = [rb for _, rb in self.batches(entity, is_static=False, components=SCALARS)
                   if len(rb) and SCALARS in rb.schema.names]
        if not batches:
            return np.empty(0), np.empty(0), np.empty((0, 0))
        values = pa.chunked_array([rb.column(SCALARS) for rb in batches]).combine_chunks()
        n = len(values)
        flat = values.flatten().to_numpy(zero_copy_only=False)
        vals = flat.reshape(n, len(flat) // n)

        def times(name: str) -> np.ndarray:
            if not all(name in rb.schema.names for rb in batches):
                return np.full(n, np.nan)
            # view, not cast: a cast is a compute call per chunk (~60 µs), a view is free
            return pa.chunked_array([rb.column(name).view(pa.int64()) for rb in batches]).to_numpy() / 1e9

        d, w = times(paths.DEVICE_TIMELINE), times(paths.WALL_TIMELINE)
        if np.all(np.diff(w) >= 0):
            return d, w, vals
        order = np.argsort(w, kind="stable")
        return d[order], w[order], vals[order]

    def events(self, content: str | list[str]) -> list[Event]:
        """TextLog events (with kind/data_json or step fields) of the matching entities, by wall time."""
        out: list[tuple[float, float, Event]] = []
        for entity, rb in self.batches(content, is_static=False):
            names = rb.schema.names
            if "TextLog:text" not in names:
                continue
            cols = {n: rb.column(n).to_pylist() for n in names
                    if not n.startswith("rerun.") and n not in (paths.WALL_TIMELINE, paths.DEVICE_TIMELINE,
                                                                  "log_time")}
            wall = _ns_to_s(rb.column(paths.WALL_TIMELINE)) if paths.WALL_TIMELINE in names else None
            dev = _ns_to_s(rb.column(paths.DEVICE_TIMELINE)) if paths.DEVICE_TIMELINE in names else None
            logged = _ns_to_s(rb.column("log_time")) if "log_time" in names else np.zeros(len(rb))
            for i in range(len(rb)):
                extra = {k: _first(v[i]) for k, v in cols.items() if not k.startswith("TextLog:")}
                data = json.loads(extra.pop("data_json", None) or "{}")
                for key in ("measured_json", "devices_json"):
                    if key in extra:
                        extra[key.removesuffix("_json")] = json.loads(extra.pop(key) or "null")
                data.update({k: v for k, v in extra.items() if k != "kind"})
                event = Event(
                    entity=entity, wall_s=float(wall[i]) if wall is not None else float("nan"),
                    device_s=None if dev is None or np.isnan(dev[i]) else float(dev[i]),
                    kind=str(extra.get("kind") or extra.get("event") or "log"),
                    text=str(_first(cols["TextLog:text"][i]) or ""),
                    level=str(_first(cols.get("TextLog:level", [None] * len(rb))[i]) or "INFO"),
                    data=data,
                )
                out.append((event.wall_s, float(logged[i]), event))
        out.sort(key=lambda x: (x[0], x[1]))  # same wall time: in the order they were logged
        return [e for _, _, e in out]
