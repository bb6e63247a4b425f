"""What the multi-host tests and benchmark read back: gathered recordings and the probe's lines."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from spirob_fleet.recording import paths
from spirob_fleet.recording.query import query_series
from spirob_fleet.recording.reader import Event, RrdFile


def events(run_dir: Path, device: str, kind: str) -> list[Event]:
    """The `kind` events of a device in its (gathered) agent recording."""
    f = RrdFile(Path(run_dir) / f"agent-{device}.rrd")
    return [e for e in f.events(paths.device_events(device)) if e.kind == kind]


def telemetry_wall_s(run_dir: Path, device: str) -> np.ndarray:
    """Wall times of a cable group's recorded telemetry samples, sorted."""
    table = query_series(Path(run_dir), device, "length_m", timeline="wall")
    return np.sort(table.column("wall_time_s").to_numpy())


def missing_samples(wall_s: np.ndarray, rate_hz: float, from_s: float, to_s: float) -> int:
    """Samples short of the nominal rate in [from_s, to_s] (gaps longer than 1.5 periods, summed)."""
    inside = wall_s[(wall_s >= from_s) & (wall_s <= to_s)]
    edges = np.concatenate([[from_s], inside, [to_s]])
    gaps = np.diff(edges) * rate_hz
    return int(np.sum(np.where(gaps > 1.5, np.round(gaps) - 1, 0)))


def probe_lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def seen_again_s(lines: list[dict], device: str, after_wall_s: float) -> float | None:
    """Seconds after `after_wall_s` until the probe saw `device` alive with a sample sent after it."""
    for line in lines:
        if (line["wall_s"] >= after_wall_s and device in line["alive"]
                and line["last_wall_s"].get(device, 0.0) > after_wall_s):
            return line["wall_s"] - after_wall_s
    return None
