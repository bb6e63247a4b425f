"""`logs show`: a run summarised per device (peak tension, contacts, faults…) and per mission step."""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import CorruptRun
from spirob_fleet.recording.reader import Event, RrdFile
from spirob_fleet.recording.runs import RunManifest, read_manifest, run_files

EVENT_GROUPS = {"contact": ("contact",), "limit": ("limit", "limit_hit"), "fault": ("fault", "estop"),
                "grasp": ("grasp", "grasp_done", "grasp_failed")}
"""Which event kinds `logs show` lists under each heading."""


@dataclass
class PeakTension:
    """Largest tension of one cable and when it happened."""

    cable: str
    tension_n: float
    wall_s: float
    device_s: float


@dataclass
class DeviceSummary:
    """One device of a run, from its agent's file."""

    device: str
    kind: str
    file: str
    complete: bool
    cables: list[str]
    samples: int = 0
    device_span_s: tuple[float, float] | None = None
    wall_span_s: tuple[float, float] | None = None
    peaks: list[PeakTension] = field(default_factory=list)
    event_counts: dict[str, int] = field(default_factory=dict)
    events: dict[str, list[Event]] = field(default_factory=dict)


@dataclass
class StepSummary:
    """One mission step: what it did, when, how it ended and what it measured."""

    step: str
    kind: str
    devices: list[str]
    started_wall_s: float
    finished_wall_s: float | None = None
    outcome: str | None = None
    message: str = ""
    measured: dict[str, float] = field(default_factory=dict)

    @property
    def duration_s(self) -> float | None:
        """Wall-clock duration, None if the step never finished."""
        return None if self.finished_wall_s is None else self.finished_wall_s - self.started_wall_s


@dataclass
class DroneSummary:
    """One drone: pose samples, height reached and its mode changes."""

    drone: str
    file: str
    samples: int
    max_height_m: float | None
    modes: list[Event]


@dataclass
class RunSummary:
    """Everything `logs show` prints about a run."""

    run_id: str
    manifest: RunManifest | None
    files: dict[str, dict[str, Any]]
    devices: list[DeviceSummary]
    steps: list[StepSummary]
    drones: list[DroneSummary]
    start_wall_s: float


def _mount_samples(f: RrdFile, s: DeviceSummary) -> None:
    dev: list[float] = []
    wall: list[float] = []
    for _, rb in f.batches(paths.device_pose(s.device), is_static=False):
        if "Transform3D:translation" in rb.schema.names:
            s.samples += len(rb)
            dev.extend(rb.column(paths.DEVICE_TIMELINE).cast("int64").to_numpy() / 1e9)
            wall.extend(rb.column(paths.WALL_TIMELINE).cast("int64").to_numpy() / 1e9)
    if dev:
        s.device_span_s, s.wall_span_s = (min(dev), max(dev)), (min(wall), max(wall))


def _device_summary(f: RrdFile, device: str, mount: bool = False) -> DeviceSummary:
    meta = f.static_values(paths.device_root(device))
    cables = [c for c in str(meta.get("cables") or "").split(",") if c]
    s = DeviceSummary(device=device, kind=str(meta.get("kind") or "?"), file=f.path.name,
                      complete=f.complete, cables=cables)
    if mount:
        _mount_samples(f, s)
        _add_events(f, s)
        return s
    dev, wall, vals = f.series(paths.telemetry(device, "tension_n"))
    if len(vals):
        s.samples = len(vals)
        s.device_span_s = (float(np.nanmin(dev)), float(np.nanmax(dev)))
        s.wall_span_s = (float(wall[0]), float(wall[-1]))
        names = cables if len(cables) == vals.shape[1] else [f"#{i}" for i in range(vals.shape[1])]
        for i, name in enumerate(names):
            col = vals[:, i]
            if np.all(np.isnan(col)):
                continue
            k = int(np.nanargmax(col))
            s.peaks.append(PeakTension(name, float(col[k]), float(wall[k]), float(dev[k])))
    _add_events(f, s)
    return s


def _add_events(f: RrdFile, s: DeviceSummary) -> None:
    for e in f.events(paths.device_events(s.device)):
        s.event_counts[e.kind] = s.event_counts.get(e.kind, 0) + 1
        for group, kinds in EVENT_GROUPS.items():
            if e.kind in kinds:
                s.events.setdefault(group, []).append(e)


def _steps(f: RrdFile) -> list[StepSummary]:
    steps: dict[str, StepSummary] = {}
    for e in f.events(f"{paths.MISSION_STEPS}/**"):
        name = str(e.data.get("step") or e.entity.rsplit("/", 1)[-1])
        if e.kind == "started":
            steps[name] = StepSummary(step=name, kind=str(e.data.get("step_kind") or "?"),
                                      devices=list(e.data.get("devices") or []), started_wall_s=e.wall_s)
        elif e.kind == "finished" and name in steps:
            st = steps[name]
            st.finished_wall_s, st.outcome = e.wall_s, str(e.data.get("outcome"))
            st.message = str(e.data.get("message") or "")
            st.measured = {k: float(v) for k, v in (e.data.get("measured") or {}).items()}
    return sorted(steps.values(), key=lambda s: s.started_wall_s)


def _drone_summary(f: RrdFile, drone: str) -> DroneSummary:
    samples = 0
    heights: list[float] = []
    for _, rb in f.batches(paths.drone_trajectory(drone), is_static=False):
        if "Points3D:positions" in rb.schema.names:
            pts = rb.column("Points3D:positions").flatten().flatten().to_numpy(zero_copy_only=False)
            samples += len(rb)
            if len(pts):
                heights.append(float(pts.reshape(-1, 3)[:, 2].max()))
    return DroneSummary(drone=drone, file=f.path.name, samples=samples,
                        max_height_m=max(heights) if heights else None,
                        modes=f.events(paths.drone_events(drone)))


def _summarize_file(path: Path) -> tuple[dict[str, Any], list[DeviceSummary], list[StepSummary],
                                          list[DroneSummary]]:
    f = RrdFile(path)
    ents = f.entity_paths()
    info = {"file": path.name, "bytes": path.stat().st_size, "complete": f.complete,
            "repaired": f.repaired, "recording_id": f.recording_id}
    cable_devs = {paths.parse_telemetry(e)[0] for e in ents if paths.parse_telemetry(e)}
    mounts = {paths.device_of(e) for e in ents if paths.device_of(e) and e.endswith("/pose")} - cable_devs
    devices = [_device_summary(f, dev, mount=dev in mounts) for dev in sorted(cable_devs | mounts)]
    steps = _steps(f) if any(e.startswith(paths.MISSION_STEPS) for e in ents) else []
    drone_names = sorted({e.split("/")[2] for e in ents if e.startswith("/drone/")})
    drones = [_drone_summary(f, d) for d in drone_names]
    return info, devices, steps, drones


def summarize_run(run_dir: Path) -> RunSummary:
    """Read every .rrd of a run and summarise it (tolerates crashed files; CorruptRun if unreadable).

    Files are read on a few threads: rerun's reader releases the GIL while it loads chunks.
    """
    run_dir = Path(run_dir)
    try:
        manifest: RunManifest | None = read_manifest(run_dir)
    except CorruptRun:
        manifest = None
    files = run_files(run_dir)
    if not files:
        raise CorruptRun(f"{run_dir}: no .rrd files", hint="did any process of the run start recording?")
    with ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as pool:
        results = list(pool.map(_summarize_file, files.values()))
    file_info = {process: r[0] for process, r in zip(files, results, strict=True)}
    devices = [d for r in results for d in r[1]]
    steps = sorted((st for r in results for st in r[2]), key=lambda st: st.started_wall_s)
    drones = [d for r in results for d in r[3]]
    walls = [d.wall_span_s[0] for d in devices if d.wall_span_s] + [s.started_wall_s for s in steps]
    start = manifest.started_wall_s if manifest else (min(walls) if walls else math.nan)
    return RunSummary(run_id=manifest.run_id if manifest else run_dir.name, manifest=manifest,
                      files=file_info, devices=devices, steps=steps, drones=drones, start_wall_s=start)


def summary_dict(s: RunSummary) -> dict[str, Any]:
    """The summary as plain JSON-able data."""
    out = asdict(s)
    out["manifest"] = s.manifest.model_dump(mode="json") if s.manifest else None
    for st, d in zip(s.steps, out["steps"], strict=True):
        d["duration_s"] = st.duration_s
    return out


def _t(wall_s: float, start: float) -> str:
    return f"{wall_s - start:8.3f} s"


def format_summary(s: RunSummary) -> str:
    """The summary as text for a terminal."""
    m = s.manifest
    lines = [f"run {s.run_id}"]
    if m:
        dur = f"{m.duration_s:.1f} s" if m.duration_s is not None else "not ended"
        lines.append(f"  mission {m.mission or '-'}, outcome {m.outcome or '-'}, duration {dur}, "
                     f"recording id {m.recording_id}")
    else:
        lines.append("  (no run.json: summarised from the .rrd files alone)")
    for info in s.files.values():
        state = "complete" if info["complete"] else ("cut short, repaired" if info["repaired"] else
                                                     "no footer (process did not close it)")
        lines.append(f"  file {info['file']:<28} {info['bytes'] / 1e6:8.2f} MB  {state}")
    for d in s.devices:
        cables = ", ".join(d.cables) or "?"
        lines.append(f"device {d.device} ({d.kind}, cables {cables}) — {d.samples} samples"
                     + (f", device clock {d.device_span_s[0]:.3f}…{d.device_span_s[1]:.3f} s"
                        if d.device_span_s else ""))
        for p in d.peaks:
            lines.append(f"  peak tension {p.cable}: {p.tension_n:.2f} N at {_t(p.wall_s, s.start_wall_s)}"
                         f" (device {p.device_s:.3f} s)")
        if d.event_counts:
            lines.append("  events: " + ", ".join(f"{k} {n}" for k, n in sorted(d.event_counts.items())))
        for group in EVENT_GROUPS:
            evs = d.events.get(group, [])
            for e in evs[:10]:
                lines.append(f"  {group:<7} {_t(e.wall_s, s.start_wall_s)}  {e.text}")
            if len(evs) > 10:
                lines.append(f"  {group:<7} … and {len(evs) - 10} more")
    if s.steps:
        lines.append("steps")
        for st in s.steps:
            dur = f"{st.duration_s:7.3f} s" if st.duration_s is not None else "   (did not finish)"
            meas = ", ".join(f"{k}={v:.4g}" for k, v in st.measured.items())
            lines.append(f"  {st.step:<20} {st.kind:<12} {st.outcome or '-':<9} start "
                         f"{_t(st.started_wall_s, s.start_wall_s)} {dur}  {','.join(st.devices)}"
                         + (f"  {meas}" if meas else "") + (f"  — {st.message}" if st.message else ""))
    for dr in s.drones:
        h = f", max height {dr.max_height_m:.2f} m" if dr.max_height_m is not None else ""
        lines.append(f"drone {dr.drone} — {dr.samples} pose samples{h}")
        for e in dr.modes[:20]:
            lines.append(f"  mode    {_t(e.wall_s, s.start_wall_s)}  {e.text}")
    return "\n".join(lines)
