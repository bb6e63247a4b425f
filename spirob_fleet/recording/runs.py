"""Run folders: runs/<run_id>/ with a manifest run.json and one .rrd per process.

The manifest is rewritten atomically (temp file + rename) under a lock file, so several processes
of one run can register their files while the run goes on. It holds no absolute paths: a run
folder copied to another machine reads the same.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import secrets
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from spirob_fleet.atomic import write_bytes_atomic
from spirob_fleet.recording.errors import CorruptRun, RecordingError, RunNotFound

MANIFEST = "run.json"
"""File name of a run's manifest inside its folder."""
APPLICATION_ID = "spirob_fleet"
"""rerun application id of every spirob-fleet recording."""


class RunManifest(BaseModel):
    """What a run is: ids, mission, devices, times, outcome and its per-process files."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    schema_version: int = 1
    run_id: str
    recording_id: str
    application_id: str = APPLICATION_ID
    mission: str | None = None
    devices: tuple[str, ...] = ()
    started_wall_s: float
    ended_wall_s: float | None = None
    outcome: str | None = Field(None, description="success, failure, aborted… None while running")
    files: dict[str, str] = Field(default_factory=dict, description="process name -> file name in the run")
    host: str | None = None

    @property
    def duration_s(self) -> float | None:
        """Wall-clock duration, or None while the run has not ended."""
        return None if self.ended_wall_s is None else self.ended_wall_s - self.started_wall_s


def new_run_id(wall_s: float) -> str:
    """A run id that sorts by start time: 20261213-074032-123-<6 hex>."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime(wall_s))
    return f"{stamp}-{int(wall_s * 1000) % 1000:03d}-{secrets.token_hex(3)}"


@contextlib.contextmanager
def _locked(run_dir: Path) -> Iterator[None]:
    with open(run_dir / ".run.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def read_manifest(run_dir: Path) -> RunManifest:
    """The manifest of a run folder; CorruptRun if it is missing or unreadable."""
    path = Path(run_dir) / MANIFEST
    try:
        return RunManifest.model_validate_json(path.read_bytes())
    except FileNotFoundError as exc:
        raise CorruptRun(f"{path}: no manifest", hint="is this a run folder? it needs a run.json") from exc
    except (ValidationError, ValueError) as exc:
        raise CorruptRun(f"{path}: unreadable manifest: {exc}", hint="fix or remove the file") from exc


def write_manifest(run_dir: Path, manifest: RunManifest) -> None:
    """Write a manifest atomically."""
    write_bytes_atomic(Path(run_dir) / MANIFEST, (manifest.model_dump_json(indent=2) + "\n").encode())


class Run:
    """A run folder and its manifest; `update` is safe across processes."""

    def __init__(self, run_dir: Path) -> None:
        self.dir = Path(run_dir)

    @classmethod
    def create(cls, runs_dir: Path, *, wall_s: float, mission: str | None = None,
               devices: tuple[str, ...] = (), host: str | None = None) -> Run:
        """Make runs_dir/<new id>/ with a fresh manifest and recording id."""
        run_id = new_run_id(wall_s)
        run_dir = Path(runs_dir) / run_id
        run_dir.mkdir(parents=True, exist_ok=False)
        write_manifest(run_dir, RunManifest(
            run_id=run_id, recording_id=str(uuid.uuid4()), mission=mission, devices=tuple(devices),
            started_wall_s=wall_s, host=host,
        ))
        return cls(run_dir)

    @property
    def manifest(self) -> RunManifest:
        """The manifest as it is on disk now."""
        return read_manifest(self.dir)

    def update(self, **changes: object) -> RunManifest:
        """Change manifest fields (read, modify, atomic write, under the run's lock)."""
        with _locked(self.dir):
            data = self.manifest.model_dump()
            data.update(changes)
            try:
                new = RunManifest.model_validate(data)
            except ValidationError as exc:
                raise RecordingError(f"bad manifest change {changes}: {exc}") from exc
            write_manifest(self.dir, new)
            return new

    def add_file(self, process: str, file_name: str, device: str | None = None) -> RunManifest:
        """Register a process's file (a name inside the run folder) and, if given, its device."""
        if "/" in file_name or "\\" in file_name:
            raise RecordingError(f"file {file_name!r} must be a plain name inside the run folder")
        with _locked(self.dir):
            m = self.manifest
            devices = m.devices if device is None or device in m.devices else (*m.devices, device)
            new = m.model_copy(update={"files": {**m.files, process: file_name}, "devices": devices})
            write_manifest(self.dir, new)
            return new

    def finish(self, outcome: str, wall_s: float) -> RunManifest:
        """Mark the run ended with an outcome."""
        return self.update(outcome=outcome, ended_wall_s=wall_s)


def find_run(runs_dir: Path, ref: str) -> Path:
    """The folder of run `ref`: an exact id, a unique id prefix, or 'latest'."""
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise RunNotFound(f"no runs folder {runs_dir}", hint="pass --runs-dir or run a mission first")
    ids = sorted(p.name for p in runs_dir.iterdir() if p.is_dir() and not p.name.startswith("."))
    if ref == "latest" and ids:
        return runs_dir / ids[-1]
    if ref in ids:
        return runs_dir / ref
    matches = [i for i in ids if i.startswith(ref)]
    if len(matches) == 1:
        return runs_dir / matches[0]
    if matches:
        raise RunNotFound(f"run {ref!r} is ambiguous in {runs_dir}: {', '.join(matches[:5])}",
                          hint="give more of the id")
    recent = ", ".join(ids[-3:]) or "none"
    raise RunNotFound(f"no run {ref!r} in {runs_dir}", hint=f"`spirob-fleet logs ls`; latest runs: {recent}")


def run_files(run_dir: Path) -> dict[str, Path]:
    """Process name -> .rrd path: the manifest's files that exist, plus any other .rrd in the folder."""
    run_dir = Path(run_dir)
    out: dict[str, Path] = {}
    with contextlib.suppress(CorruptRun):
        for process, name in read_manifest(run_dir).files.items():
            if (run_dir / name).is_file():
                out[process] = run_dir / name
    known = set(out.values())
    for p in sorted(run_dir.glob("*.rrd")):
        if p not in known:
            out[p.stem] = p
    return out


def manifest_json(manifest: RunManifest) -> str:
    """The manifest as compact JSON (for `logs ls --json`)."""
    return json.dumps(manifest.model_dump(mode="json"))
