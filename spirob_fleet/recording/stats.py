"""`logs stats`: success rates per mission and per device over time, from the runs' manifests, with an SVG."""

from __future__ import annotations

import html
import time
from dataclasses import dataclass, field
from pathlib import Path

from spirob_fleet.recording.errors import ConfigError, CorruptRun
from spirob_fleet.recording.runs import RunManifest, read_manifest

BUCKETS = {"hour": 3600.0, "day": 86400.0, "week": 7 * 86400.0}
"""Time buckets of `logs stats --bucket`."""


@dataclass
class Tally:
    """Finished runs and successes in one bucket (unfinished runs counted apart)."""

    finished: int = 0
    successes: int = 0
    unfinished: int = 0

    @property
    def rate(self) -> float | None:
        """Success rate of the finished runs, None if none finished."""
        return self.successes / self.finished if self.finished else None


@dataclass
class Stats:
    """Tallies by bucket start (epoch s) for each mission and each device, plus unreadable runs."""

    bucket_s: float
    missions: dict[str, dict[float, Tally]] = field(default_factory=dict)
    devices: dict[str, dict[float, Tally]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)


def _add(table: dict[str, dict[float, Tally]], key: str, bucket: float, m: RunManifest) -> None:
    t = table.setdefault(key, {}).setdefault(bucket, Tally())
    if m.outcome is None:
        t.unfinished += 1
    else:
        t.finished += 1
        t.successes += m.outcome == "success"


def collect_stats(runs_dir: Path, bucket: str = "day") -> Stats:
    """Tally every run under runs_dir by mission and by device (a run counts for each of its devices)."""
    if bucket not in BUCKETS:
        raise ConfigError(f"unknown bucket {bucket!r}", hint=f"one of {', '.join(BUCKETS)}")
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise ConfigError(f"no runs folder {runs_dir}", hint="pass --runs-dir")
    size = BUCKETS[bucket]
    stats = Stats(bucket_s=size)
    for d in sorted(p for p in runs_dir.iterdir() if p.is_dir() and not p.name.startswith(".")):
        try:
            m = read_manifest(d)
        except CorruptRun:
            stats.skipped.append(d.name)
            continue
        b = (m.started_wall_s // size) * size
        _add(stats.missions, m.mission or "(none)", b, m)
        for dev in m.devices:
            _add(stats.devices, dev, b, m)
    return stats


def _label(t: float, size: float) -> str:
    return time.strftime("%Y-%m-%d %H:00" if size < 86400 else "%Y-%m-%d", time.gmtime(t))


def format_stats(stats: Stats) -> str:
    """Per mission and device: total rate, then the rate in each bucket."""
    lines: list[str] = []
    for title, table in (("mission", stats.missions), ("device", stats.devices)):
        lines.append(f"{title:<22} {'runs':>5} {'ok':>5} {'rate':>6}  by {_bucket_name(stats.bucket_s)}")
        for key, buckets in sorted(table.items()):
            fin = sum(t.finished for t in buckets.values())
            ok = sum(t.successes for t in buckets.values())
            rate = f"{ok / fin:6.0%}" if fin else "     -"
            per = "  ".join(f"{_label(b, stats.bucket_s)} {t.successes}/{t.finished}"
                            + (f" (+{t.unfinished} unfinished)" if t.unfinished else "")
                            for b, t in sorted(buckets.items()))
            lines.append(f"{key:<22} {fin:>5} {ok:>5} {rate}  {per}")
        lines.append("")
    if stats.skipped:
        lines.append(f"skipped (no readable run.json): {', '.join(stats.skipped)}")
    return "\n".join(lines).rstrip()


def _bucket_name(size: float) -> str:
    return next(k for k, v in BUCKETS.items() if v == size)


_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")


def _panel(title: str, table: dict[str, dict[float, Tally]], x0: float, y0: float, w: float, h: float,
           t_min: float, t_max: float, size: float) -> list[str]:
    out = [f'<text x="{x0}" y="{y0 - 8}" font-size="14" font-weight="bold">{html.escape(title)}</text>',
           f'<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="none" stroke="#888"/>']
    for frac in (0.0, 0.5, 1.0):
        y = y0 + h * (1 - frac)
        out.append(f'<line x1="{x0}" y1="{y:.1f}" x2="{x0 + w}" y2="{y:.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{x0 - 6}" y="{y + 4:.1f}" font-size="11" text-anchor="end">{frac:.0%}</text>')
    span = max(t_max - t_min, size)

    def px(t: float) -> float:
        return x0 + w * ((t - t_min) / span if t_max > t_min else 0.5)

    for i, (key, buckets) in enumerate(sorted(table.items())):
        color = _COLORS[i % len(_COLORS)]
        pts = [(px(b), y0 + h * (1 - t.rate)) for b, t in sorted(buckets.items()) if t.rate is not None]
        if len(pts) > 1:
            d = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
            out.append(f'<polyline points="{d}" fill="none" stroke="{color}" stroke-width="2"/>')
        out.extend(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3.5" fill="{color}"/>' for x, y in pts)
        out.append(f'<text x="{x0 + w + 10}" y="{y0 + 14 + 16 * i}" font-size="12" fill="{color}">'
                   f'{html.escape(key)}</text>')
    out.append(f'<text x="{x0}" y="{y0 + h + 16}" font-size="11">{_label(t_min, size)}</text>')
    out.append(f'<text x="{x0 + w}" y="{y0 + h + 16}" font-size="11" text-anchor="end">'
               f'{_label(t_max, size)}</text>')
    return out


def render_svg(stats: Stats) -> str:
    """Two panels (missions, devices): success rate per bucket over time, one line per key."""
    times = [b for table in (stats.missions, stats.devices) for bk in table.values() for b in bk]
    t_min, t_max = (min(times), max(times)) if times else (0.0, 0.0)
    w, h = 560, 200
    body = _panel("Success rate per mission", stats.missions, 60, 40, w, h, t_min, t_max, stats.bucket_s)
    body += _panel("Success rate per device", stats.devices, 60, 320, w, h, t_min, t_max, stats.bucket_s)
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="820" height="570" font-family="sans-serif">'
            f'<rect width="100%" height="100%" fill="white"/>{"".join(body)}</svg>\n')
