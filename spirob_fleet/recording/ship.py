"""Every host's recordings of a run, gathered into the mission host's run folder after the run.

Each process writes its `.rrd` on its own disk (an agent started with `--runs-dir DIR` records a
mission's run into DIR/<run_id>/, see `local_run_dir`). One `spirob-fleet logs serve` per host
answers two queries on `spirob/<fleet>/logs/<host>/…`:

    list   {"run_id"}                          → {"host", "files": {name: size_bytes}}
    chunk  {"run_id", "file", "offset", "size"} → the bytes (at most size, fewer at the end)

`spirob-fleet logs pull RUN` (on the mission host) asks every host's `list`, fetches what it lacks
in chunks into a temporary file, renames it into the run folder and registers it in the manifest.
Nothing streams during the run, so a partition loses nothing: what a host recorded arrives when it
is reachable again (pull again; files already complete are skipped).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import RecordingError
from spirob_fleet.recording.runs import Run

log = logging.getLogger(__name__)

CHUNK_BYTES = 256 * 1024
"""Bytes per `chunk` reply (a few Zenoh batches; a 20 s run of a 200 Hz agent is ~1 MB)."""
QUERY_TIMEOUT_S = 3.0
AGENT_PREFIX = "agent-"
"""The file stem of an agent's recording is agent-<device> (recording/device.py)."""


def local_run_dir(runs_dir: Path, mission_run_dir: str | Path) -> Path:
    """Where an agent with its own runs folder records the mission's run: runs_dir/<run_id>/."""
    run_id = Path(mission_run_dir).name
    try:
        paths.check_name(run_id, "run id")
    except RecordingError:
        raise RecordingError(f"run folder {str(mission_run_dir)!r} has no usable run id",
                             hint="the mission sends runs/<run_id>") from None
    return Path(runs_dir) / run_id


def _run_files(runs_dir: Path, run_id: str) -> dict[str, int]:
    run_dir = Path(runs_dir) / paths.check_name(run_id, "run id")
    if not run_dir.is_dir():
        return {}
    return {p.name: p.stat().st_size for p in sorted(run_dir.glob("*.rrd")) if p.is_file()}


def _read_chunk(runs_dir: Path, run_id: str, name: str, offset: int, size: int) -> bytes:
    paths.check_name(run_id, "run id")
    paths.check_name(name, "file")
    if not name.endswith(".rrd"):
        raise RecordingError(f"{name!r} is not a recording (.rrd)")
    with open(Path(runs_dir) / run_id / name, "rb") as f:
        f.seek(max(0, int(offset)))
        return f.read(max(0, min(int(size), CHUNK_BYTES)))


class LogServer:
    """Serve one host's run files on `spirob/<fleet>/logs/<host>/…` until closed."""

    def __init__(self, session: Any, keys: FleetKeys, host: str, runs_dir: Path) -> None:
        self.host, self.runs_dir, self.keys = host, Path(runs_dir), keys
        self.served_bytes = 0
        self._queryable = session.declare_queryable(keys.logs(host), self._on_query)

    def _on_query(self, query: Any) -> None:
        leaf = str(query.key_expr).rsplit("/", 1)[-1]
        try:
            req = json.loads(query.payload.to_bytes()) if query.payload is not None else {}
            run_id = str(req["run_id"])
            if leaf == "list":
                answer = {"host": self.host, "files": _run_files(self.runs_dir, run_id)}
                query.reply(self.keys.logs(self.host, "list"), json.dumps(answer).encode())
            elif leaf == "chunk":
                data = _read_chunk(self.runs_dir, run_id, str(req["file"]), req["offset"], req["size"])
                self.served_bytes += len(data)
                query.reply(self.keys.logs(self.host, "chunk"), data)
            else:
                query.reply_err(json.dumps({"message": f"unknown logs query {leaf!r}"}).encode())
        except (KeyError, ValueError, TypeError, OSError, RecordingError) as exc:
            query.reply_err(json.dumps({"message": f"{type(exc).__name__}: {exc}"}).encode())

    def close(self) -> None:
        """Undeclare the queryable."""
        self._queryable.undeclare()


@dataclass
class PullReport:
    """What one pull did: files fetched (host → names), skipped as complete, hosts that answered."""

    hosts: list[str] = field(default_factory=list)
    fetched: dict[str, list[str]] = field(default_factory=dict)
    complete: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    bytes: int = 0


def _get(session: Any, key: str, payload: dict[str, Any], timeout_s: float) -> list[Any]:
    import zenoh

    return list(session.get(key, payload=json.dumps(payload).encode(), timeout=timeout_s,
                            target=zenoh.QueryTarget.ALL,
                            consolidation=zenoh.ConsolidationMode.NONE))


def _error_of(reply: Any) -> str:
    try:
        return json.loads(reply.err.payload.to_bytes())["message"]
    except (ValueError, KeyError):
        return reply.err.payload.to_bytes().decode(errors="replace")


def _fetch(session: Any, keys: FleetKeys, host: str, run_id: str, name: str, size: int,
           out: Path, timeout_s: float) -> int:
    tmp = out.with_name(f".{out.name}.part")
    offset = 0
    with open(tmp, "wb") as f:
        while offset < size:
            req = {"run_id": run_id, "file": name, "offset": offset, "size": CHUNK_BYTES}
            replies = _get(session, keys.logs(host, "chunk"), req, timeout_s)
            if not replies:
                raise RecordingError(f"{host} did not answer for {name} at byte {offset}",
                                     hint="is its `logs serve` running and the host reachable? pull again")
            if replies[0].ok is None:
                raise RecordingError(f"{host} refused {name}: {_error_of(replies[0])}")
            data = replies[0].ok.payload.to_bytes()
            if not data:
                raise RecordingError(f"{host}: {name} shrank below {offset} bytes while pulled")
            f.write(data)
            offset += len(data)
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(out)
    return offset


def close_recordings(client: Any, run_dir: Path, wait_s: float = 1.0) -> list[str]:
    """Ask the run's devices that are alive to close their recording of this run (not a newer one):
    an agent cut off when the mission ended still records it. The devices that closed one."""
    from spirob_fleet.errors import SpirobError

    manifest = Run(run_dir).manifest
    # a device not alive now has nothing to close here; its host serves what it wrote
    with contextlib.suppress(SpirobError, TimeoutError):
        client.wait_for_devices(manifest.devices, timeout_s=wait_s)
    closed = []
    for device in manifest.devices:
        if device not in client.alive:
            continue
        try:
            if client.command(device, "record_stop", recording_id=manifest.recording_id)["was_recording"]:
                closed.append(device)
        except SpirobError as exc:
            log.info("%s did not close its recording: %s", device, exc.message)
    return closed


def pull_run(
    session: Any, keys: FleetKeys, run_dir: Path, *, timeout_s: float = QUERY_TIMEOUT_S
) -> PullReport:
    """Fetch every host's files of the run in `run_dir` that this folder lacks (or has shorter)."""
    run = Run(run_dir)
    run_id = run.manifest.run_id
    report = PullReport()
    for reply in _get(session, keys.all_logs("list"), {"run_id": run_id}, timeout_s):
        if reply.ok is None:
            report.failed[f"listing {len(report.failed) + 1}"] = _error_of(reply)
            continue
        listing = json.loads(reply.ok.payload.to_bytes())
        host = str(listing["host"])
        report.hosts.append(host)
        for name, size in sorted(listing["files"].items()):
            out = Path(run_dir) / paths.check_name(name, "file")
            if out.is_file() and out.stat().st_size >= size:
                report.complete.append(name)
                continue
            try:
                report.bytes += _fetch(session, keys, host, run_id, name, int(size), out, timeout_s)
            except RecordingError as exc:
                report.failed[f"{host}/{name}"] = exc.message
                continue
            stem = name.removesuffix(".rrd")
            device = stem.removeprefix(AGENT_PREFIX) if stem.startswith(AGENT_PREFIX) else None
            run.add_file(stem, name, device)
            report.fetched.setdefault(host, []).append(name)
    return report


def missing_devices(run_dir: Path) -> list[str]:
    """The run's devices with no recording in its folder yet (their host did not answer a pull)."""
    from spirob_fleet.recording.runs import run_files

    names = set(run_files(run_dir))
    return [d for d in Run(run_dir).manifest.devices if not any(d in n for n in names)]
