"""Run folders: time-sortable ids, atomic manifest updates that survive concurrent writers."""

from __future__ import annotations

import multiprocessing as mp

import pytest

from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import CorruptRun, RecordingError, RunNotFound
from spirob_fleet.recording.runs import Run, find_run, new_run_id, read_manifest, run_files


def test_run_ids_sort_by_start_time():
    walls = [1.8e9 + x for x in (0.0, 0.001, 0.5, 59.0, 3600.0, 86400.0 * 40)]
    ids = [new_run_id(w) for w in walls]
    assert sorted(ids) == ids
    assert ids[0].startswith("20270115-080000-000-")


def test_create_update_finish(tmp_path):
    run = Run.create(tmp_path, wall_s=1.8e9, mission="array_pick", devices=("grip",))
    m = run.manifest
    assert m.mission == "array_pick" and m.devices == ("grip",) and m.outcome is None and m.duration_s is None
    run.add_file("agent-arm1", "agent-arm1.rrd", device="arm1")
    m = run.finish("success", 1.8e9 + 12.5)
    assert m.devices == ("grip", "arm1") and m.duration_s == 12.5
    assert read_manifest(run.dir) == m
    assert [p.name for p in run.dir.iterdir() if p.name.endswith(".tmp")] == []
    with pytest.raises(RecordingError, match="plain name"):
        run.add_file("x", "/abs/x.rrd")
    with pytest.raises(RecordingError, match="bad manifest change"):
        run.update(started_wall_s="soon")


def _register(run_dir: str, i: int) -> None:
    Run(run_dir).add_file(f"agent-d{i}", f"agent-d{i}.rrd", device=f"d{i}")


def test_concurrent_processes_all_register(tmp_path):
    run = Run.create(tmp_path, wall_s=1.8e9)
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_register, args=(str(run.dir), i)) for i in range(6)]
    try:
        for p in procs:
            p.start()
        for p in procs:
            p.join(60)
    finally:
        for p in procs:
            if p.is_alive():
                p.kill()
    m = run.manifest
    assert set(m.files) == {f"agent-d{i}" for i in range(6)}
    assert set(m.devices) == {f"d{i}" for i in range(6)}


def test_find_run(tmp_path):
    a = Run.create(tmp_path, wall_s=1.8e9).dir.name
    b = Run.create(tmp_path, wall_s=1.8e9 + 7200).dir.name
    assert find_run(tmp_path, a).name == a
    assert find_run(tmp_path, "latest").name == b
    assert find_run(tmp_path, b[:12]).name == b
    with pytest.raises(RunNotFound, match="ambiguous"):
        find_run(tmp_path, "2027")
    with pytest.raises(RunNotFound, match="no run 'x'"):
        find_run(tmp_path, "x")
    with pytest.raises(RunNotFound, match="no runs folder"):
        find_run(tmp_path / "nope", "latest")


def test_run_files_without_or_with_a_broken_manifest(tmp_path):
    run = Run.create(tmp_path, wall_s=1.8e9)
    (run.dir / "agent-a.rrd").write_bytes(b"")
    run.add_file("agent-a", "agent-a.rrd")
    (run.dir / "from-other-host.rrd").write_bytes(b"")
    run.add_file("gone", "gone.rrd")  # listed but not copied along: skipped
    assert set(run_files(run.dir)) == {"agent-a", "from-other-host"}
    (run.dir / "run.json").write_text('{"run_id": 3}')
    with pytest.raises(CorruptRun, match="unreadable manifest"):
        read_manifest(run.dir)
    assert set(run_files(run.dir)) == {"agent-a", "from-other-host"}


def test_entity_paths_round_trip_and_reject_bad_names():
    p = paths.telemetry("arm-1", "tension_n")
    assert p == "/devices/arm-1/telemetry/tension_n"
    assert paths.parse_telemetry(p) == ("arm-1", "tension_n")
    assert paths.parse_telemetry(paths.device_events("arm-1")) is None
    assert paths.device_of(paths.device_body("g.2")) == "g.2"
    for bad in ("", "a/b", "a b", "-x", "ü"):
        with pytest.raises(RecordingError, match="entity path"):
            paths.device_root(bad)
    with pytest.raises(RecordingError, match="unknown cable field"):
        paths.telemetry("a", "torque")
    with pytest.raises(RecordingError, match="attitude axis"):
        paths.drone_attitude("d", "heading")
