"""`logs query`: one device's field as a table (per cable), cut to a time window, as text, CSV or Parquet."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow as pa

from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import ConfigError, CorruptRun, UnknownField, UnknownRecordedDevice
from spirob_fleet.recording.reader import RrdFile
from spirob_fleet.recording.runs import read_manifest, run_files

TIMELINES = ("device", "wall")
"""`--timeline device`: --from/--to on the device clock (s); `wall`: seconds since the run started."""
FORMATS = ("table", "csv", "parquet")
"""Output formats of `logs query`."""


def _device_file(run_dir: Path, device: str) -> tuple[RrdFile, list[str]]:
    seen: list[str] = []
    for path in run_files(run_dir).values():
        f = RrdFile(path)
        ents = f.entity_paths()
        found = {paths.parse_telemetry(e) for e in ents} - {None}
        seen.extend(sorted({d for d, _ in found}))
        fields = sorted(fld for d, fld in found if d == device)
        if fields:
            return f, fields
    raise UnknownRecordedDevice(f"run {run_dir.name} holds no telemetry of device {device!r}",
                                hint=f"devices in this run: {', '.join(sorted(set(seen))) or 'none'}")


def query_series(run_dir: Path, device: str, field: str, *, timeline: str = "device",
                 from_s: float | None = None, to_s: float | None = None) -> pa.Table:
    """Columns device_time_s, wall_time_s, run_time_s and one `<cable>_<field>` column per cable."""
    if timeline not in TIMELINES:
        raise ConfigError(f"unknown timeline {timeline!r}", hint=f"one of {', '.join(TIMELINES)}")
    if field not in paths.CABLE_FIELDS:
        raise UnknownField(f"unknown field {field!r}", hint=f"fields: {', '.join(paths.CABLE_FIELDS)}")
    run_dir = Path(run_dir)
    f, fields = _device_file(run_dir, device)
    if field not in fields:
        raise UnknownField(f"device {device!r} has no {field!r} series in run {run_dir.name}",
                           hint=f"its fields: {', '.join(fields)}")
    cables = [c for c in str(f.static_values(paths.device_root(device)).get("cables") or "").split(",") if c]
    dev, wall, vals = f.series(paths.telemetry(device, field))
    try:
        start = read_manifest(run_dir).started_wall_s
    except CorruptRun:  # a folder without a readable manifest: count from the first sample
        start = float(wall[0]) if len(wall) else 0.0
    run_t = wall - start
    t = dev if timeline == "device" else run_t
    keep = np.ones(len(t), bool)
    if from_s is not None:
        keep &= t >= from_s
    if to_s is not None:
        keep &= t <= to_s
    if from_s is not None and to_s is not None and to_s < from_s:
        raise ConfigError(f"--to {to_s} is before --from {from_s}")
    order = np.argsort(t[keep], kind="stable")
    cols: dict[str, np.ndarray] = {"device_time_s": dev[keep][order], "wall_time_s": wall[keep][order],
                                   "run_time_s": run_t[keep][order]}
    names = cables if vals.ndim == 2 and len(cables) == vals.shape[1] else [
        f"cable{i}" for i in range(vals.shape[1] if vals.ndim == 2 else 0)]
    for i, name in enumerate(names):
        cols[f"{name}_{field}"] = vals[keep][order][:, i]
    return pa.table(cols)


def format_table(table: pa.Table, limit: int = 40) -> str:
    """A fixed-width text rendering: the first and last rows when there are more than `limit`."""
    names = table.column_names
    data = {n: table.column(n).to_numpy() for n in names}
    n = table.num_rows
    rows = list(range(n)) if n <= limit else [*range(limit // 2), -1, *range(n - limit // 2, n)]
    width = max(14, *(len(c) + 1 for c in names))
    out = ["".join(f"{c:>{width}}" for c in names)]
    for r in rows:
        if r == -1:
            out.append(f"{'…':>{width}} ({n - limit} rows not shown; use --format csv --out FILE)")
            continue
        out.append("".join(f"{_num(data[c][r]):>{width}}" for c in names))
    out.append(f"{n} rows")
    return "\n".join(out)


def _num(v: float) -> str:
    return "nan" if math.isnan(v) else (f"{v:.6f}" if abs(v) < 1e6 else f"{v:.3f}")


def write_table(table: pa.Table, fmt: str, out: Path | None) -> str | None:
    """Write the table as fmt to out (or return text for stdout); parquet needs a file."""
    if fmt not in FORMATS:
        raise ConfigError(f"unknown format {fmt!r}", hint=f"one of {', '.join(FORMATS)}")
    if fmt == "parquet":
        if out is None:
            raise ConfigError("parquet needs a file", hint="add --out FILE.parquet")
        import pyarrow.parquet as pq

        pq.write_table(table, out)
        return None
    if fmt == "csv":
        import pyarrow.csv as pcsv

        if out is None:
            sink = pa.BufferOutputStream()
            pcsv.write_csv(table, sink)
            return sink.getvalue().to_pybytes().decode()
        pcsv.write_csv(table, out)
        return None
    text = format_table(table)
    if out is not None:
        Path(out).write_text(text + "\n")
        return None
    return text
