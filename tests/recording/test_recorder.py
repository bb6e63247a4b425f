"""The recorders write what they are given: read back with rerun's own RrdReader."""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa
import pytest
from recording_factory import (
    DEVICE_CLOCK_OFFSET_S,
    DURATION_S,
    RATE_HZ,
    arm_info,
    arm_state,
    tension_left_n,
)
from rerun.chunk import RrdReader

from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import RecordingError
from spirob_fleet.recording.reader import RrdFile
from spirob_fleet.recording.recorder import DeviceRecorder, MissionRecorder
from spirob_fleet.recording.runs import read_manifest


def _chunks(path, entity):
    return [c.to_record_batch() for c in RrdReader(path).stream().filter(content=entity) if not c.is_static]


def _ns(col: pa.Array) -> np.ndarray:
    return col.cast(pa.int64()).to_numpy() / 1e9


def test_all_files_share_the_run_recording_id(written_run):
    m = read_manifest(written_run.run.dir)
    assert set(m.files) == {"mission", "agent-arm2", "drone-hexa"}
    for name in m.files.values():
        (rec,) = RrdReader(written_run.run.dir / name).recordings()
        assert rec.recording_id == m.recording_id
        assert rec.application_id == "spirob_fleet"


def test_tension_series_on_both_timelines(written_run):
    path = written_run.run.dir / "agent-arm2.rrd"
    batches = _chunks(path, paths.telemetry("arm2", "tension_n"))
    assert len(batches) > 1, "telemetry is written in several flushed batches"
    dev = np.concatenate([_ns(b.column(paths.DEVICE_TIMELINE)) for b in batches])
    wall = np.concatenate([_ns(b.column(paths.WALL_TIMELINE)) for b in batches])
    vals = np.concatenate([b.column("Scalars:scalars").flatten().to_numpy() for b in batches]).reshape(-1, 2)
    order = np.argsort(dev)
    dev, wall, vals = dev[order], wall[order], vals[order]
    n = int(DURATION_S * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    assert len(dev) == n
    np.testing.assert_allclose(dev, t + DEVICE_CLOCK_OFFSET_S, atol=1e-9)
    np.testing.assert_allclose(wall - written_run.start_wall_s, t, atol=1e-6)  # ns timestamps of 1.8e9 s
    np.testing.assert_allclose(vals[:, 0], [tension_left_n(x) for x in t], rtol=1e-12)
    np.testing.assert_allclose(vals[:, 1], 0.2)


def test_every_field_is_written_and_temperature_only_when_reported(written_run, tmp_path):
    f = RrdFile(written_run.run.dir / "agent-arm2.rrd")
    found = {paths.parse_telemetry(e)[1] for e in f.entity_paths() if paths.parse_telemetry(e)}
    assert found == set(paths.CABLE_FIELDS)
    _, _, temp = f.series(paths.telemetry("arm2", "motor_temp_c"))
    assert temp[-1, 0] == pytest.approx(30.0 + (DURATION_S * RATE_HZ - 1) / RATE_HZ)
    info = arm_info("quiet").model_copy(update={"reports_temperature": False})
    with DeviceRecorder(tmp_path, "rid", info) as d:
        for i in range(10):
            d.state(arm_state(i * 1e-3), 1.0 + i)
    found = {paths.parse_telemetry(e)[1] for e in RrdFile(d.path).entity_paths() if paths.parse_telemetry(e)}
    assert "motor_temp_c" not in found and "tension_n" in found


def test_events_lifecycle_and_fault_read_back(written_run):
    events = RrdFile(written_run.run.dir / "agent-arm2.rrd").events(paths.device_events("arm2"))
    kinds = [e.kind for e in events]
    assert kinds.count("contact") == 1 and kinds.count("limit") == 1
    contact = next(e for e in events if e.kind == "contact")
    assert contact.data == {"cable": "left", "tension_n": 4.99}
    assert contact.wall_s - written_run.start_wall_s == pytest.approx(0.5, abs=1e-6)
    assert contact.device_s == pytest.approx(100.5, abs=1e-9)
    lifecycles = [e.data["lifecycle"] for e in events if e.kind == "lifecycle"]
    assert lifecycles == ["configured", "active", "fault"]
    (fault,) = [e for e in events if e.kind == "fault"]
    assert fault.level == "ERROR" and "over temperature" in fault.text
    assert fault.device_s == pytest.approx(101.9, abs=1e-9)


def test_body_is_line_strip_and_boxes(written_run):
    batches = _chunks(written_run.run.dir / "agent-arm2.rrd", paths.device_body("arm2"))
    rows = sum(len(b) for b in batches)
    assert rows == 100  # every 20th of 2000 samples
    last = batches[-1]
    strip = np.asarray(last.column("LineStrips3D:strips")[len(last) - 1].as_py()[0])
    assert strip.shape == (12, 3)
    centers = np.asarray(last.column("Boxes3D:centers")[len(last) - 1].as_py())
    np.testing.assert_allclose(centers, (strip[1:] + strip[:-1]) / 2, atol=1e-6)


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_telemetry_waits_for_the_flush_interval(tmp_path):
    d = DeviceRecorder(tmp_path, "rid", arm_info(), flush_interval_s=0.5)
    try:
        for i in range(400):  # 0.4 s of wall time: less than one interval
            d.state(arm_state(i * 1e-3), 10.0 + i * 1e-3)
        d.stream.flush()
        assert not _chunks(d.path, paths.telemetry("arm2", "tension_n"))
        for i in range(400, 700):
            d.state(arm_state(i * 1e-3), 10.0 + i * 1e-3)
        d.stream.flush()
        rows = sum(len(b) for b in _chunks(d.path, paths.telemetry("arm2", "tension_n")))
        assert 500 <= rows < 700
    finally:
        d.close()
    assert sum(len(b) for b in _chunks(d.path, paths.telemetry("arm2", "tension_n"))) == 700


def test_bad_input_is_a_typed_error(tmp_path):
    with pytest.raises(RecordingError, match="cannot be part of a rerun entity path"):
        DeviceRecorder(tmp_path, "rid", arm_info("arm 2/x"))
    with pytest.raises(RecordingError, match="flush_interval_s"):
        DeviceRecorder(tmp_path, "rid", arm_info(), flush_interval_s=0)
    d = DeviceRecorder(tmp_path, "rid", arm_info())
    three = arm_state(0.0)
    three = type(three)(three.stamp_s, three.lifecycle, three.modes * 2, (0.0,) * 3,
                        three.cables + three.cables[:1])
    with pytest.raises(RecordingError, match="state has 3 cables and 3 setpoints, the device has 2 cables"):
        d.state(three, 1.0)
    with pytest.raises(RecordingError, match="N×3"):
        d.body(np.zeros((5, 2)), 1.0)
    with pytest.raises(RecordingError, match="log level"):
        d.event("contact", "x", 1.0, level="LOUD")
    d.close()
    with pytest.raises(RecordingError, match="closed"):
        d.event("contact", "x", 1.0)
    with pytest.raises(RecordingError, match="closed"):  # at the first flush after closing
        for i in range(2000):
            d.state(arm_state(i * 1e-3), 2.0 + i * 1e-3)


def test_mission_steps_measured_and_scene(written_run):
    path = written_run.run.dir / "mission.rrd"
    events = RrdFile(path).events(f"{paths.MISSION_STEPS}/**")
    assert [(e.data["step"], e.kind) for e in events] == [
        ("approach", "started"), ("approach", "finished"), ("grasp", "started"), ("grasp", "finished")]
    assert events[3].data["outcome"] == "failure" and events[3].data["measured"] == {"peak_tension_n": 5.0}
    assert events[3].data["duration_s"] == pytest.approx(1.45, abs=1e-6)
    (meas,) = _chunks(path, paths.step_measured("approach", "height_m"))
    assert meas.column("Scalars:scalars").to_pylist() == [[0.5]]
    idx = np.concatenate([b.column("Scalars:scalars").flatten().to_numpy()
                          for b in _chunks(path, paths.MISSION_STEP_INDEX)])
    assert sorted(idx.tolist()) == [-1.0, -1.0, 0.0, 1.0]
    statics = {c.entity_path: c.to_record_batch().schema.names
               for c in RrdReader(path).stream().filter(is_static=True)}
    assert "Ellipsoids3D:half_sizes" in statics[paths.scene_object("ball")]
    assert "Boxes3D:half_sizes" in statics[paths.scene_object("table")]


def test_mission_recorder_rejects_misuse(tmp_path):
    with MissionRecorder(tmp_path, "rid", "m") as m:
        with pytest.raises(RecordingError, match="was not started"):
            m.step_finished("nope", "success", 1.0)
        m.step_started("a", "grasp", 1.0)
        with pytest.raises(RecordingError, match="already running"):
            m.step_started("a", "grasp", 2.0)
        with pytest.raises(RecordingError, match="shape 'cone'"):
            m.scene_object("x", "cone", (1.0,), (0, 0, 0))


def test_drone_pose_attitude_and_modes(written_run):
    path = written_run.run.dir / "drone-hexa.rrd"
    f = RrdFile(path)
    _, _, yaw = f.series(paths.drone_attitude("hexa", "yaw"))
    assert len(yaw) == 100
    np.testing.assert_allclose(yaw[:, 0], 90.0, atol=1e-9)  # quaternion of 90° about z
    pose = _chunks(path, paths.drone_pose("hexa"))
    z = np.concatenate([b.column("Transform3D:translation").flatten().flatten().to_numpy()[2::3]
                        for b in pose])
    assert z.max() == pytest.approx(1.98)
    modes = f.events(paths.drone_events("hexa"))
    assert [(e.data["mode"], e.data["armed"]) for e in modes] == [("GUIDED", True), ("LAND", False)]


def test_closed_files_have_a_footer(written_run):
    for name in ("mission.rrd", "agent-arm2.rrd", "drone-hexa.rrd"):
        f = RrdFile(written_run.run.dir / name)
        assert f.complete and not f.repaired
        assert math.isfinite(len(RrdReader(f.path).store()))


def test_log_changes_off_leaves_events_to_the_caller(tmp_path):
    from spirob_fleet.cable.models import Lifecycle

    with DeviceRecorder(tmp_path, "rid", arm_info(), log_changes=False) as d:
        d.state(arm_state(0.0, Lifecycle.CONFIGURED), 1.0)
        d.state(arm_state(0.001, Lifecycle.FAULT, "boom"), 1.001)
        d.event("fault", "boom", 1.001, {"fault": "boom"}, level="ERROR")
    events = RrdFile(d.path).events(paths.device_events("arm2"))
    assert [e.kind for e in events] == ["fault"]
