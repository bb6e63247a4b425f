"""The recorders plugged into the real DeviceAgent: its `record` op over Zenoh, and a pose mount."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest

from spirob_fleet.backends import create_backend
from spirob_fleet.device_config import load_device_file
from spirob_fleet.fleet.agent import DeviceAgent
from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session
from spirob_fleet.recording import paths
from spirob_fleet.recording.reader import RrdFile
from spirob_fleet.recording.recorder import MountRecorder, agent_recorder
from spirob_fleet.recording.runs import Run
from spirob_fleet.recording.summary import summarize_run

DEVICES = Path(__file__).resolve().parents[2] / "devices"


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_agent_records_through_its_record_op(tmp_path):
    config = load_device_file(DEVICES / "planar_arm.yaml").model_copy(update={"backend": "ideal"})
    endpoint = f"tcp/127.0.0.1:{_port()}"
    session = open_session(FleetNetwork(mode=ZenohMode.PEER, listen=(endpoint,), connect=()))
    run = Run.create(tmp_path, wall_s=time.time(), mission="record_op", devices=())
    try:
        agent = DeviceAgent(config, create_backend(config), session, recorder_factory=agent_recorder,
                            telemetry_hz=500, runs_dir=tmp_path)
        with agent, FleetClient.connect(FleetNetwork(mode=ZenohMode.PEER, connect=(endpoint,))) as client:
            client.wait_for_devices([config.name], timeout_s=10)
            rid = run.manifest.recording_id
            client.command(config.name, "record", run_dir=str(run.dir), recording_id=rid)
            client.activate(config.name)
            client.set_cable(config.name, "left", "speed", -0.05)
            time.sleep(1.5)
            client.command(config.name, "record_stop")
    finally:
        session.close()
    m = run.manifest
    assert m.files == {f"agent-{config.name}": f"agent-{config.name}.rrd"} and m.devices == (config.name,)
    f = RrdFile(run.dir / m.files[f"agent-{config.name}"])
    assert f.complete and f.recording_id == m.recording_id
    _, _, length = f.series(paths.telemetry(config.name, "length_m"))
    assert len(length) >= 300  # ~1.5 s at 500 Hz, under load
    assert length[-1, 0] < length[0, 0] - 0.01  # the left cable was pulled in
    lifecycle = [e for e in f.events(paths.device_events(config.name)) if e.kind == "lifecycle"]
    assert lifecycle and lifecycle[0].data["to"] == "active"
    assert all("from" in e.data for e in lifecycle)  # the agent's own events, none added by the recorder
    (dev,) = summarize_run(run.dir).devices
    assert dev.samples == len(length) and dev.cables == ["left", "right"]


def test_mount_recorder_on_the_mount_sim(tmp_path):
    config = load_device_file(DEVICES / "rigid_arm.yaml")
    mount = create_backend(config)
    run = Run.create(tmp_path, wall_s=1.8e9, mission="mount")
    rec = agent_recorder(run.dir, run.manifest.recording_id, mount.info)
    assert isinstance(rec, MountRecorder)
    try:
        for i in range(300):
            rec.state(mount.poll(i * 0.01), 1.8e9 + i * 0.01)
        rec.event("arrived", "at home", 1.8e9 + 2.0, {"position_m": [0.3, 0.0, 0.5]})
    finally:
        mount.close()
        rec.close()
    (dev,) = summarize_run(run.dir).devices
    assert dev.device == "rigid_arm" and dev.samples == 300
    assert dev.device_span_s == pytest.approx((0.0, 2.99))
    assert dev.event_counts == {"arrived": 1}
