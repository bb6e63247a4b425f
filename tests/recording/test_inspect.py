"""`spirob-fleet logs …` on a run copied to another folder (as if from another machine)."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pyarrow.csv as pcsv
import pyarrow.parquet as pq
import pytest
from recording_factory import write_run
from rerun.chunk import RrdReader

from spirob_fleet.cli import main
from spirob_fleet.recording.errors import CorruptRun, UnknownField, UnknownRecordedDevice
from spirob_fleet.recording.inspect import has_display, view_run
from spirob_fleet.recording.query import query_series
from spirob_fleet.recording.runs import read_manifest
from spirob_fleet.recording.summary import summarize_run


@pytest.fixture(scope="module")
def copied(tmp_path_factory):
    """Two runs written in one folder, then the folder copied elsewhere and the original removed."""
    src = tmp_path_factory.mktemp("machine_a") / "runs"
    first = write_run(src, start_wall_s=1.8e9)
    second = write_run(src, start_wall_s=1.8e9 + 90000, outcome="success", device="arm3")
    dst = tmp_path_factory.mktemp("machine_b") / "imported"
    shutil.copytree(src, dst)
    shutil.rmtree(src)
    return dst, first.run.dir.name, second.run.dir.name


def _run(capsys, *argv):
    code = main(["logs", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_manifest_has_no_absolute_paths(copied):
    runs, first, _ = copied
    text = (runs / first / "run.json").read_text()
    assert "/tmp" not in text and "machine_a" not in text
    assert read_manifest(runs / first).files["agent-arm2"] == "agent-arm2.rrd"


def test_ls(copied, capsys):
    runs, first, second = copied
    code, out, _ = _run(capsys, "ls", "--runs-dir", str(runs))
    assert code == 0
    lines = out.splitlines()
    assert first in lines[1] and "octopus_grasp" in lines[1] and "failure" in lines[1] and "2.0 s" in lines[1]
    assert second in lines[2] and "success" in lines[2] and "arm3" in lines[2]
    code, out, _ = _run(capsys, "ls", "--runs-dir", str(runs), "--json")
    assert [json.loads(x)["run_id"] for x in out.splitlines()] == [first, second]


def test_show_per_device_and_per_step(copied, capsys):
    runs, first, _ = copied
    code, out, _ = _run(capsys, "show", first[:15], "--runs-dir", str(runs))
    assert code == 0, out
    assert "peak tension left: 5.00 N at    0.524 s (device 100.524 s)" in out  # 3 + 2 sin(3t), t = pi/6
    assert "contact    0.500 s  [contact] left cable tension jump" in out
    assert "fault      1.900 s  [fault] motor left over temperature" in out
    assert "limit      0.800 s" in out
    assert "approach             drone        success   start    0.000 s   0.500 s  hexa  height_m=0.5" in out
    assert "grasp                grasp        failure   start    0.500 s   1.450 s  arm2" in out
    assert "slipped" in out and "max height 1.98 m" in out
    code, out, _ = _run(capsys, "show", first, "--runs-dir", str(runs), "--json")
    s = json.loads(out)
    (dev,) = s["devices"]
    assert dev["samples"] == 2000 and dev["event_counts"]["contact"] == 1
    assert dev["peaks"][0]["tension_n"] == pytest.approx(5.0, abs=1e-5)
    assert [st["outcome"] for st in s["steps"]] == ["success", "failure"]
    assert s["steps"][1]["duration_s"] == pytest.approx(1.45, abs=1e-6)


def test_query_table_csv_parquet(copied, capsys, tmp_path):
    runs, first, _ = copied
    code, out, _ = _run(capsys, "query", first, "--runs-dir", str(runs), "--device", "arm2",
                        "--field", "tension_n", "--from", "100.5", "--to", "100.6")
    assert code == 0 and "left_tension_n" in out and "101 rows" in out
    csv_path = tmp_path / "q.csv"
    code, _, _ = _run(capsys, "query", first, "--runs-dir", str(runs), "--device", "arm2", "--field",
                      "length_m", "--timeline", "wall", "--from", "1.0", "--to", "1.5", "--format", "csv",
                      "--out", str(csv_path))
    t = pcsv.read_csv(csv_path)
    assert t.column_names == ["device_time_s", "wall_time_s", "run_time_s", "left_length_m", "right_length_m"]
    run_t = t.column("run_time_s").to_numpy()
    assert t.num_rows == 501 and run_t.min() >= 1.0 - 1e-6 and run_t.max() <= 1.5 + 1e-6
    np.testing.assert_allclose(t.column("left_length_m").to_numpy(), 0.1 + 0.01 * run_t, atol=1e-6)
    pq_path = tmp_path / "q.parquet"
    code, _, _ = _run(capsys, "query", first, "--runs-dir", str(runs), "--device", "arm2", "--field",
                      "tension_n", "--format", "parquet", "--out", str(pq_path))
    assert code == 0 and pq.read_table(pq_path).num_rows == 2000


def test_merge_one_and_several_runs(copied, capsys, tmp_path):
    runs, first, second = copied
    out_one = tmp_path / "one.rrd"
    code, out, _ = _run(capsys, "merge", first, "--runs-dir", str(runs), "--out", str(out_one))
    assert code == 0, out
    (rec,) = RrdReader(out_one).recordings()
    assert rec.recording_id == read_manifest(runs / first).recording_id
    ents = {c.entity_path for c in RrdReader(out_one).stream()}
    assert {"/devices/arm2/telemetry/tension_n", "/mission/steps/grasp", "/drone/hexa/pose"} <= ents
    out_two = tmp_path / "two.rrd"
    code, _, _ = _run(capsys, "merge", first, second, "--runs-dir", str(runs), "--out", str(out_two))
    assert code == 0
    ids = {r.recording_id for r in RrdReader(out_two).recordings()}
    assert ids == {read_manifest(runs / r).recording_id for r in (first, second)}
    code, _, err = _run(capsys, "merge", first, "--runs-dir", str(runs), "--out", str(runs / first / "x.rrd"))
    assert code == 2 and "inside a run folder" in err


def test_view_says_how_without_a_display(copied, capsys):
    runs, first, _ = copied
    assert not has_display({}) and has_display({"DISPLAY": ":0"})
    opened, text = view_run(runs / first, open_viewer=False)
    assert not opened and f"{first}/*.rrd" in text and "rerun --web-viewer" in text
    code, out, _ = _run(capsys, "view", first, "--runs-dir", str(runs), "--print-only")
    assert code == 0 and "rerun " in out


def test_errors_are_typed_and_clear(copied, capsys, tmp_path):
    runs, first, _ = copied
    code, _, err = _run(capsys, "show", "nosuchrun", "--runs-dir", str(runs))
    assert code == 2 and "no run 'nosuchrun'" in err and "hint" in err
    code, _, err = _run(capsys, "show", "2027", "--runs-dir", str(runs))
    assert code == 2 and "ambiguous" in err
    with pytest.raises(UnknownField, match="fields: length_m"):
        query_series(runs / first, "arm2", "torque_nm")
    with pytest.raises(UnknownRecordedDevice, match="devices in this run: arm2"):
        query_series(runs / first, "arm9", "tension_n")
    bad = tmp_path / "runs" / "20270101-000000-000-bad"
    bad.mkdir(parents=True)
    (bad / "agent-x.rrd").write_bytes(b"not an rrd at all" * 10)
    with pytest.raises(CorruptRun, match=r"agent-x\.rrd"):
        summarize_run(bad)
    (bad / "run.json").write_text("{")
    code, out, _ = _run(capsys, "ls", "--runs-dir", str(tmp_path / "runs"))
    assert code == 0 and "unreadable manifest" in out


def test_run_without_manifest_and_file_cut_short(copied, tmp_path):
    runs, first, _ = copied
    run = tmp_path / first
    shutil.copytree(runs / first, run)
    os.remove(run / "run.json")
    agent = run / "agent-arm2.rrd"
    data = agent.read_bytes()
    agent.write_bytes(data[: len(data) * 2 // 3])  # as if the writer died mid-frame
    s = summarize_run(run)
    assert s.manifest is None
    assert s.files["agent-arm2"]["repaired"]
    (dev,) = s.devices
    assert 0 < dev.samples <= 2000
    assert dev.samples < 2000 or not dev.event_counts  # the frames after the cut are gone
