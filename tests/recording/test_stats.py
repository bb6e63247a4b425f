"""`logs stats`: success rates per mission and per device by time bucket, and the SVG plot."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from spirob_fleet.cli import main
from spirob_fleet.recording.errors import ConfigError
from spirob_fleet.recording.runs import Run
from spirob_fleet.recording.stats import collect_stats, render_svg

DAY = 86400.0
T0 = 1.8e9 - (1.8e9 % DAY)  # midnight UTC


@pytest.fixture
def runs(tmp_path):
    plan = [  # day, mission, devices, outcome
        (0, "grasp", ("arm1",), "success"), (0, "grasp", ("arm1",), "failure"),
        (0, "pick", ("arm1", "grip"), "success"), (1, "grasp", ("arm2",), "success"),
        (1, "grasp", ("arm1",), "success"), (1, "pick", ("grip",), None),
    ]
    for i, (day, mission, devices, outcome) in enumerate(plan):
        r = Run.create(tmp_path, wall_s=T0 + day * DAY + 60 * i, mission=mission, devices=devices)
        if outcome:
            r.finish(outcome, T0 + day * DAY + 60 * i + 30)
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "run.json").write_text("nope")
    return tmp_path


def test_rates_per_mission_and_device(runs):
    s = collect_stats(runs, "day")
    g = s.missions["grasp"]
    assert (g[T0].successes, g[T0].finished) == (1, 2) and g[T0].rate == 0.5
    assert (g[T0 + DAY].successes, g[T0 + DAY].finished) == (2, 2)
    p = s.missions["pick"]
    assert p[T0 + DAY].unfinished == 1 and p[T0 + DAY].rate is None
    a1 = s.devices["arm1"]
    assert (a1[T0].successes, a1[T0].finished) == (2, 3)
    assert (a1[T0 + DAY].successes, a1[T0 + DAY].finished) == (1, 1)
    assert s.skipped == ["broken"]
    week = collect_stats(runs, "week")
    assert sum(t.finished for t in week.missions["grasp"].values()) == 4
    with pytest.raises(ConfigError, match="bucket"):
        collect_stats(runs, "month")


def test_svg_plot_has_a_point_per_rated_bucket(runs):
    svg = render_svg(collect_stats(runs, "day"))
    root = ET.fromstring(svg)
    ns = "{http://www.w3.org/2000/svg}"
    circles = root.iter(f"{ns}circle")
    # missions: grasp 2 buckets + pick 1 rated; devices: arm1 2, grip 1 (day 1 unfinished), arm2 1
    assert len(list(circles)) == 7
    labels = {t.text for t in root.iter(f"{ns}text")}
    assert {"grasp", "pick", "arm1", "arm2", "grip"} <= labels


def test_cli_stats_writes_the_plot(runs, capsys, tmp_path):
    plot = tmp_path / "rates.svg"
    assert main(["logs", "stats", "--runs-dir", str(runs), "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "grasp" in out and "75%" in out and f"plot: {plot}" in out
    ET.fromstring(plot.read_text())
