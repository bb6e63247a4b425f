"""Run inspection entry points: list runs, merge their files with rerun's own merge, open the viewer."""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from spirob_fleet.recording.errors import ConfigError, CorruptRun, RecordingError, RunNotFound
from spirob_fleet.recording.runs import MANIFEST, RunManifest, read_manifest, run_files
from spirob_fleet.recording.summary import format_summary, summarize_run, summary_dict

__all__ = ["RunRow", "format_runs", "format_summary", "list_runs", "merge_runs", "summarize_run",
           "summary_dict", "view_run"]


@dataclass(frozen=True)
class RunRow:
    """One line of `logs ls`: from the manifest, or marked as unreadable."""

    run_id: str
    manifest: RunManifest | None
    rrd_files: int
    problem: str | None = None


def list_runs(runs_dir: Path) -> list[RunRow]:
    """Every run folder under runs_dir, oldest first; a folder without a good manifest is listed too."""
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise RunNotFound(f"no runs folder {runs_dir}", hint="pass --runs-dir or run a mission first")
    rows = []
    for d in sorted(p for p in runs_dir.iterdir() if p.is_dir() and not p.name.startswith(".")):
        n = len(list(d.glob("*.rrd")))
        if not (d / MANIFEST).exists() and n == 0:
            continue
        try:
            rows.append(RunRow(d.name, read_manifest(d), n))
        except CorruptRun as exc:
            rows.append(RunRow(d.name, None, n, problem=exc.message))
    return rows


def format_runs(rows: list[RunRow]) -> str:
    """`logs ls` as a text table."""
    out = [f"{'run':<28} {'started (UTC)':<20} {'mission':<20} {'outcome':<9} {'duration':>9}  devices"]
    for r in rows:
        m = r.manifest
        if m is None:
            out.append(f"{r.run_id:<28} {'?':<20} {'?':<20} {'?':<9} {'?':>9}  ({r.problem}; "
                       f"{r.rrd_files} .rrd files)")
            continue
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(m.started_wall_s))
        dur = f"{m.duration_s:.1f} s" if m.duration_s is not None else "-"
        out.append(f"{r.run_id:<28} {started:<20} {(m.mission or '-'):<20} {(m.outcome or 'running?'):<9} "
                   f"{dur:>9}  {', '.join(m.devices) or '-'}")
    if not rows:
        out.append("(no runs)")
    return "\n".join(out)


def _rerun_cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "rerun", *args]


def merge_runs(run_dirs: list[Path], out: Path) -> Path:
    """One .rrd of all files of the runs, via `rerun rrd merge` (each run stays its own recording)."""
    out = Path(out)
    if out.suffix != ".rrd":
        raise ConfigError(f"--out {out} must end in .rrd")
    files = [p for d in run_dirs for p in run_files(d).values()]
    if not files:
        raise CorruptRun(f"no .rrd files in {', '.join(str(d) for d in run_dirs)}")
    if any(out.resolve().parent == Path(d).resolve() for d in run_dirs):
        raise ConfigError(f"--out {out} is inside a run folder",
                          hint="write the merged file elsewhere, or it would be read as part of the run")
    out.parent.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(_rerun_cli("rrd", "merge", "--continue-on-error", *map(str, files), "-o", str(out)),
                          capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join(proc.stderr.strip().splitlines()[-3:])
        raise RecordingError(f"rerun rrd merge failed: {tail}",
                             hint="check the inputs with `rerun rrd verify`")
    return out


def has_display(env: dict[str, str] | None = None) -> bool:
    """Whether a native viewer window can open here (X11/Wayland, or macOS/Windows)."""
    env = dict(os.environ) if env is None else env
    return sys.platform in ("darwin", "win32") or bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def view_run(run_dir: Path, *, open_viewer: bool | None = None) -> tuple[bool, str]:
    """Open the rerun viewer on a run's files if there is a display, else say how; (opened, text)."""
    files = [str(p) for p in run_files(run_dir).values()]
    if not files:
        raise CorruptRun(f"{run_dir}: no .rrd files to view")
    shown = os.path.relpath(run_dir)
    shown = shown if not shown.startswith("..") else os.path.abspath(run_dir)
    rel = f"{shlex.quote(shown)}/*.rrd"
    if open_viewer is None:
        open_viewer = has_display()
    if open_viewer:
        subprocess.Popen(_rerun_cli(*files), start_new_session=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return True, f"opened the rerun viewer on {len(files)} file(s) of {Path(run_dir).name}"
    name = Path(run_dir).name
    return False, "\n".join([
        f"no display here (DISPLAY/WAYLAND_DISPLAY unset), so no viewer was opened. To look at run {name}:",
        "  on a machine with a display and rerun-sdk 0.41 (pip install rerun-sdk==0.41.0):",
        f"    rerun {rel}",
        "  (copy the run folder there first, e.g. scp -r <this-host>:" + os.path.abspath(run_dir) + " .)",
        "  or serve a web viewer from here and open the printed URL in a browser:",
        f"    rerun --web-viewer --bind 0.0.0.0 {rel}",
    ])
