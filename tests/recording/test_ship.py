"""Every host's recordings gathered into one run (recording/ship.py), over Zenoh peers on loopback."""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path

import pytest

from spirob_fleet.backends import create_backend
from spirob_fleet.cli import main
from spirob_fleet.device_config import load_device_file
from spirob_fleet.fleet.agent import DeviceAgent
from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session
from spirob_fleet.recording import ship
from spirob_fleet.recording.errors import RecordingError
from spirob_fleet.recording.reader import RrdFile
from spirob_fleet.recording.recorder import agent_recorder
from spirob_fleet.recording.runs import Run, run_files

DEVICES = Path(__file__).resolve().parents[2] / "devices"
KEYS = FleetKeys("ship")


def _endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


@pytest.fixture
def peers():
    """A listening peer (the mission host) and a function opening more peers connected to it."""
    endpoint = _endpoint()
    opened = [open_session(FleetNetwork(fleet="ship", mode=ZenohMode.PEER, listen=(endpoint,), connect=()))]

    def another():
        opened.append(open_session(FleetNetwork(fleet="ship", mode=ZenohMode.PEER, connect=(endpoint,))))
        return opened[-1]

    try:
        yield opened[0], another
    finally:
        for s in reversed(opened):
            s.close()


def _wait_served(session, hosts: int) -> None:
    """Until `hosts` log servers answer a listing (a peer's queryable takes a moment to be routed)."""
    deadline = time.monotonic() + 10
    while len(ship._get(session, KEYS.all_logs("list"), {"run_id": "none"}, 2.0)) < hosts:
        assert time.monotonic() < deadline, "log servers not reachable"
        time.sleep(0.1)


def test_pull_gathers_every_hosts_files_in_chunks_and_registers_them(tmp_path, peers):
    mission_session, another = peers
    run = Run.create(tmp_path / "ops", wall_s=time.time(), mission="m")
    run_id = run.manifest.run_id
    big = os.urandom(ship.CHUNK_BYTES * 2 + 123)  # three chunks, the last one short
    files = (("drone_host", "agent-drone_arm.rrd", big), ("arm_host", "agent-planar_arm.rrd", b"x"))
    for host, name, data in files:
        (tmp_path / host / run_id).mkdir(parents=True)
        (tmp_path / host / run_id / name).write_bytes(data)
    servers = [ship.LogServer(another(), KEYS, h, tmp_path / h) for h in ("drone_host", "arm_host")]
    _wait_served(mission_session, hosts=2)
    report = ship.pull_run(mission_session, KEYS, run.dir)
    assert sorted(report.hosts) == ["arm_host", "drone_host"] and not report.failed
    assert (run.dir / "agent-drone_arm.rrd").read_bytes() == big
    assert report.bytes == len(big) + 1
    m = run.manifest
    assert m.files["agent-drone_arm"] == "agent-drone_arm.rrd"
    assert set(m.devices) == {"drone_arm", "planar_arm"}
    assert not list(run.dir.glob(".*.part"))
    # a second pull fetches nothing; a file that grew on its host (still recording then) is fetched again
    again = ship.pull_run(mission_session, KEYS, run.dir)
    assert again.fetched == {} and sorted(again.complete) == ["agent-drone_arm.rrd", "agent-planar_arm.rrd"]
    (tmp_path / "arm_host" / run_id / "agent-planar_arm.rrd").write_bytes(b"xyz")
    grown = ship.pull_run(mission_session, KEYS, run.dir)
    assert grown.fetched == {"arm_host": ["agent-planar_arm.rrd"]}
    assert (run.dir / "agent-planar_arm.rrd").read_bytes() == b"xyz"
    assert servers[0].served_bytes == len(big)


def test_server_serves_only_recordings_inside_its_runs_folder(tmp_path, peers):
    mission_session, another = peers
    (tmp_path / "host" / "r1").mkdir(parents=True)
    (tmp_path / "host" / "secret.rrd").write_bytes(b"s")
    (tmp_path / "host" / "r1" / "notes.txt").write_text("n")
    ship.LogServer(another(), KEYS, "host", tmp_path / "host")
    _wait_served(mission_session, hosts=1)
    bad = [{"run_id": "..", "file": "secret.rrd"}, {"run_id": "r1", "file": "../secret.rrd"},
           {"run_id": "r1", "file": "notes.txt"}, {"run_id": "r1", "file": "missing.rrd"}]
    for req in bad:
        chunk = {**req, "offset": 0, "size": 10}
        replies = ship._get(mission_session, KEYS.logs("host", "chunk"), chunk, 2.0)
        assert replies and replies[0].ok is None, req
        assert ship._error_of(replies[0])


def test_local_run_dir_takes_only_the_run_id(tmp_path):
    assert ship.local_run_dir(tmp_path, "/elsewhere/runs/20261217-x") == tmp_path / "20261217-x"
    for bad in ("/runs/..", "/", "/runs/.hidden"):
        with pytest.raises(RecordingError):
            ship.local_run_dir(tmp_path, bad)


def test_agent_records_on_its_own_host_and_closes_only_the_run_asked(tmp_path, peers):
    """The `--record-on-host` route: the agent writes runs/<run_id>/ locally; `record_stop` with another
    recording id (a pull of an older run) leaves the current recording alone."""
    agent_session, another = peers
    config = load_device_file(DEVICES / "drone_arm.yaml").model_copy(update={"backend": "ideal"})
    mission_run = Run.create(tmp_path / "ops", wall_s=time.time(), mission="m", devices=("drone_arm",))
    rid = mission_run.manifest.recording_id
    agent = DeviceAgent(config, create_backend(config), agent_session, keys=KEYS, telemetry_hz=200,
                        recorder_factory=agent_recorder, runs_dir=tmp_path / "drone_host",
                        record_on_host=True)
    with agent, FleetClient(another(), keys=KEYS) as client:
        client.wait_for_devices(["drone_arm"], timeout_s=10)
        client.command("drone_arm", "record", run_dir=str(mission_run.dir), recording_id=rid)
        time.sleep(0.5)
        assert client.command("drone_arm", "record_stop", recording_id="other")["was_recording"] is False
        assert ship.close_recordings(client, mission_run.dir) == ["drone_arm"]
    local = tmp_path / "drone_host" / mission_run.dir.name / "agent-drone_arm.rrd"
    assert run_files(mission_run.dir) == {}  # nothing written on the mission host's disk
    f = RrdFile(local)
    assert f.complete and f.recording_id == rid


def test_cli_rejects_a_bad_host_name_without_a_traceback(tmp_path, capsys):
    code = main(["logs", "serve", "--host", "Arm-Host", "--runs-dir", str(tmp_path), "--mode", "peer",
                 "--connect", _endpoint()])
    err = capsys.readouterr().err
    assert code != 0 and "host name" in err and "Traceback" not in err


def test_missing_devices_names_the_run_devices_without_a_recording(tmp_path):
    run = Run.create(tmp_path, wall_s=time.time(), mission="m", devices=("drone_arm", "planar_arm"))
    (run.dir / "agent-planar_arm.rrd").write_bytes(b"x")
    assert ship.missing_devices(run.dir) == ["drone_arm"]
