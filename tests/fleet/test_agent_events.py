"""Agent behaviour best seen in one process: contact/limit/mode events, the recorder hook, scene ops
and mount following on the MuJoCo backend. Real Zenoh sessions through a real router on loopback."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fleetproc import DEVICES

from spirob_fleet.backends import create_backend
from spirob_fleet.cable.models import Lifecycle
from spirob_fleet.device_config import load_device_file
from spirob_fleet.errors import BadRequest, CommandError
from spirob_fleet.fleet.agent import DeviceAgent
from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.codec import NotSupported, state_to_dict
from spirob_fleet.fleet.network import FleetNetwork, open_session


class JsonlRecorder:
    """A recorder of the hook's shape that writes JSON lines into the run folder."""

    def __init__(self, run_dir: str, recording_id: str, group_info: object) -> None:
        self.path = Path(run_dir) / f"{recording_id}.jsonl"
        self.file = self.path.open("w")
        self.file.write(json.dumps({"device": group_info.device}) + "\n")

    def state(self, state, wall_s: float) -> None:
        self.file.write(json.dumps({"state": state_to_dict(state), "wall_s": wall_s}) + "\n")

    def event(self, kind: str, message: str, wall_s: float, data: dict) -> None:
        self.file.write(json.dumps({"event": kind, "message": message, "data": data}) + "\n")

    def close(self) -> None:
        self.file.close()


@pytest.fixture
def agent_and_client(router_endpoint: str, request, tmp_path) -> Iterator[tuple[DeviceAgent, FleetClient]]:
    """One in-process agent (device file and backend options from the test's marker) and a client."""
    name, backend, options = request.param
    config = load_device_file(DEVICES / f"{name}.yaml")
    # a long watchdog: keep-alives must not be what a loaded machine makes these tests fail on
    backends = {**config.backends, backend: options}
    config = config.model_copy(update={"backend": backend, "backends": backends, "watchdog_s": 5.0})
    net = FleetNetwork(connect=(router_endpoint,))
    session = open_session(net)
    try:
        agent = DeviceAgent(config, create_backend(config), session, recorder_factory=JsonlRecorder,
                            runs_dir=tmp_path)
        with agent, FleetClient.connect(net) as client:
            client.wait_for_devices([name], timeout_s=10)
            yield agent, client
    finally:
        session.close()


CONTACT = ("array_gripper", "ideal", {"stiffness_n_m": 200.0, "contact_length_m": {"outer": -0.05}})


@pytest.mark.parametrize("agent_and_client", [CONTACT], indirect=True)
def test_contact_limit_and_mode_events_and_recording(agent_and_client, tmp_path):
    agent, client = agent_and_client
    name = agent.name
    client.command(name, "record", run_dir=str(tmp_path), recording_id="run1")
    # free travel to -0.05 m takes 10 N · 0.012 m / 0.18 N·m/A = 0.67 A; the object then adds 5000 N/m
    client.set_contact_threshold(name, 1.5, cable="outer")
    client.activate(name)
    client.drive(name)
    since = client.event_count
    client.set_cable(name, "outer", "speed", -0.05)
    contact = client.wait_for_event(name, "contact", timeout_s=5, since=since)
    assert contact["data"]["cable"] == "outer"
    assert contact["data"]["length_m"] < -0.05  # only after the object was touched
    assert contact["data"]["motor_current_a"] > 1.5
    limit = client.wait_for_event(name, "limit", timeout_s=5, since=since)
    assert limit["data"]["limit"] == "max_tension_n"
    mode = client.wait_for_event(
        name, "mode", timeout_s=2, since=since, where=lambda e: e["data"]["modes"][0] == "speed"
    )
    assert mode["data"]["setpoints"][0] == pytest.approx(-0.05)
    client.release(name)
    client.command(name, "record_stop")
    lines = [json.loads(x) for x in (tmp_path / "run1.jsonl").read_text().splitlines()]
    assert lines[0] == {"device": name}
    assert sum("state" in x for x in lines) > 20
    assert {"contact", "limit", "mode"} <= {x.get("event") for x in lines}


@pytest.mark.parametrize("agent_and_client", [("planar_arm", "ideal", {})], indirect=True)
def test_bad_requests_are_typed_errors(agent_and_client):
    agent, client = agent_and_client
    with pytest.raises(BadRequest, match="unknown op 'fly'"):
        client.command(agent.name, "fly")
    with pytest.raises(BadRequest, match="commands: List should have at least 1 item"):
        client.command(agent.name, "cables", commands=[])
    with pytest.raises(BadRequest, match=r"bad 'cables' request: commands\.0\.mode"):
        client.command(agent.name, "cables", commands=[{"cable": "left", "mode": "warp"}])
    with pytest.raises(NotSupported, match="pose mount"):
        client.move(agent.name, [0.0, 0.0, 0.0])
    with pytest.raises(BadRequest, match="current_a"):
        client.set_contact_threshold(agent.name, -1.0)


SIM = ("array_gripper", "sim", {})
SLOW_S = 15.0  # scene edits rebuild the MuJoCo model: seconds on a loaded 2-core machine


@pytest.mark.parametrize("agent_and_client", [SIM], indirect=True)
def test_sim_backend_serves_scene_ops_and_follows_its_mount(agent_and_client, router_endpoint):
    agent, client = agent_and_client
    name = agent.name
    info = client.command(name, "info", timeout_s=SLOW_S)
    assert info["follows_mount"] and "add_object" in info["scene_ops"]
    obj = client.command(
        name,
        "add_object",
        timeout_s=SLOW_S,
        spec={"kind": "sphere", "diameter_m": 0.04, "position_m": [0.5, 0.5, 0.02], "fixed": True},
    )["name"]
    poses = client.command(name, "object_poses", timeout_s=SLOW_S)["value"]
    assert poses[obj][0] == pytest.approx([0.5, 0.5, 0.02], abs=1e-3)
    assert client.command(name, "contact_force", name=obj, timeout_s=SLOW_S)["force_n"] == pytest.approx(
        0.0, abs=1e-6
    )
    with pytest.raises(CommandError):
        client.command(name, "add_object", timeout_s=SLOW_S, spec={"kind": "dragon"})
    before = client.command(name, "body_points", timeout_s=SLOW_S)["value"]
    # a pose on the mount's key moves the simulated gripper with it
    session = open_session(FleetNetwork(connect=(router_endpoint,)))
    pose = {"frame": "enu", "position_m": [0.0, 0.0, 1.2], "quat_wxyz": [1.0, 0.0, 0.0, 0.0], "stamp_s": 0.0}
    mean_z = [sum(p[2] for p in before) / len(before)] * 2
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and mean_z[1] - mean_z[0] < 0.5:
            session.put(client.keys.pose("rigid_arm"), json.dumps(pose).encode())
            time.sleep(0.1)
            after = client.command(name, "body_points", timeout_s=SLOW_S)["value"]
            mean_z[1] = sum(p[2] for p in after) / len(after)
    finally:
        session.close()
    assert mean_z[1] - mean_z[0] > 0.5  # the mount rose from the sim's default height to 1.2 m
    client.command(name, "remove_object", name=obj, timeout_s=SLOW_S)
    assert obj not in client.command(name, "object_poses", timeout_s=SLOW_S)["value"]
    assert client.state(name).lifecycle is Lifecycle.CONFIGURED
