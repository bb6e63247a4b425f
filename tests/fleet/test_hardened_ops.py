"""Every request an agent gets is answered with an ack or a typed error, and inputs that would stall a
device are refused before they reach it. Raw payloads over real Zenoh sessions on loopback (an
outside program sends exactly these bytes), agents in this process so the tests can look inside."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fleetproc import DEVICES

from spirob_fleet.backends import create_backend
from spirob_fleet.cable.models import Lifecycle
from spirob_fleet.device_config import load_device_file
from spirob_fleet.errors import COMMAND_ERRORS
from spirob_fleet.fleet import codec
from spirob_fleet.fleet.agent import DeviceAgent
from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.network import FleetNetwork, open_session
from spirob_fleet.fleet.requests import MAX_TEXT_BYTES


class FileRecorder:
    """A recorder of the hook's shape that only creates its file (where it was allowed to)."""

    def __init__(self, run_dir: str, recording_id: str, group_info: object) -> None:
        Path(run_dir).mkdir(parents=True, exist_ok=True)
        self.path = Path(run_dir) / f"{recording_id}.txt"
        self.path.write_text("recording\n")

    def state(self, state: Any, wall_s: float) -> None: ...

    def event(self, kind: str, message: str, wall_s: float, data: dict) -> None: ...

    def close(self) -> None: ...


@pytest.fixture
def fleet(router_endpoint: str, tmp_path: Path, request) -> Iterator[tuple[DeviceAgent, FleetClient, Any]]:
    """(agent, client, raw session) for the device and backend named by the test's parameter."""
    name, backend = request.param
    config = load_device_file(DEVICES / f"{name}.yaml")
    config = config.model_copy(update={"backend": backend, "watchdog_s": 5.0})
    net = FleetNetwork(connect=(router_endpoint,))
    session = open_session(net)
    raw = open_session(net)
    try:
        agent = DeviceAgent(config, create_backend(config), session, recorder_factory=FileRecorder,
                            runs_dir=tmp_path / "runs")
        with agent, FleetClient.connect(net) as client:
            client.wait_for_devices([name], timeout_s=20)
            yield agent, client, raw
    finally:
        raw.close()
        session.close()


def send_raw(session: Any, key: str, payload: bytes, timeout_s: float = 10.0) -> tuple[bool, dict, float]:
    """(ok, decoded reply, seconds) of one raw query; fails the test unless exactly one reply came."""
    t0 = time.perf_counter()
    replies = list(session.get(key, payload=payload, timeout=timeout_s))
    elapsed = time.perf_counter() - t0
    assert len(replies) == 1, f"{len(replies)} replies to {payload[:80]!r}"
    reply = replies[0]
    if reply.ok is not None:
        return True, json.loads(reply.ok.payload.to_bytes()), elapsed
    text = reply.err.payload.to_bytes()
    assert text.strip().lower() != b"timeout", f"no answer to {payload[:80]!r}"
    return False, json.loads(text), elapsed


def _j(data: Any) -> bytes:
    return json.dumps(data).encode()


def raw_lease(session: Any, key: str) -> str:
    """Take the device's lease from a raw session (as an outside operator's program would)."""
    ok, reply, _ = send_raw(session, key, _j({"op": "drive", "holder": "raw operator"}))
    assert ok, reply
    return reply["result"]["lease"]


MALFORMED = [
    # (payload, what it is)
    (b"[" * 5000 + b"]" * 5000, "JSON nested 5000 deep (RecursionError in json)"),
    (_j({"op": "info", "id": [[[[[[[[[[[1]]]]]]]]]]]}), "nested past the depth limit"),
    (b'{"op": "info", "id": ' + b"9" * 5000 + b"}", "a 5000-digit integer (ValueError in json)"),
    (_j({"op": "cables", "commands": [{"cable": "left", "mode": "speed", "setpoint": 10**300}]}),
     "a huge integer setpoint (OverflowError as a float)"),
    (b'{"op": "cables", "commands": [{"cable": "left", "mode": "speed", "setpoint": 1e400}]}',
     "an infinite setpoint"),
    (_j({"op": "cables", "commands": [{"cable": True, "mode": "speed", "setpoint": -0.01}]}),
     "a boolean cable (used to drive cable 1)"),
    (_j({"op": "cables", "commands": [{"cable": "left", "mode": "speed", "setpoint": True}]}),
     "a boolean setpoint"),
    (_j({"op": "safe", "action": []}), "safe with an empty action list"),
    (_j({"op": "safe", "action": "explode"}), "safe with an unknown action"),
    (b'{"op": "contact_threshold", "current_a": Infinity}', "an infinite threshold"),
    (_j({"op": "contact_threshold", "current_a": True}), "a boolean threshold"),
    (_j({"op": "cables", "commands": [{"cable": "left", "mode": "relaxed"}] * 100_000}),
     "a 100 000-entry cables list (over the size limit)"),
    (_j({"op": "cables", "commands": [{"cable": "left", "mode": "relaxed"}] * 65}), "65 cable commands"),
    (_j({"op": "info", "id": "x" * 300}), "a 300-byte id"),
    (_j({"op": "info", "surprise": 1}), "an unknown field"),
    (b'{"op": "info", "op": "activate"}', "a key given twice (found by fuzzing: the last one won)"),
    (_j({"op": 5}), "an op that is not a string"),
    (_j({"nothing": "here"}), "no op"),
    (_j([1, 2, 3]), "not an object"),
    (b"\xff\xfe\x00garbage", "not UTF-8"),
    (b"", "empty"),
    (_j({"op": "move", "position_m": [0, 0, 0]}), "move on a cable group"),
    (_j({"op": "add_object", "spec": {"kind": "sphere", "position_m": [float("nan"), 0, 0]}}),
     "add_object on a backend without a scene"),
]


@pytest.mark.parametrize("fleet", [("planar_arm", "ideal")], indirect=True)
def test_every_malformed_request_gets_a_typed_error_and_the_agent_lives_on(fleet):
    agent, client, raw = fleet
    key = client.keys.cmd(agent.name)
    for payload, what in MALFORMED:
        ok, reply, _ = send_raw(raw, key, payload)
        assert not ok, f"{what}: acked {reply}"
        assert reply["code"] in COMMAND_ERRORS, (what, reply)
        assert reply["device"] == agent.name and reply["message"], (what, reply)
    assert agent.backend.lifecycle is Lifecycle.CONFIGURED  # nothing above drove it
    # a valid request after all that is still served, and telemetry still flows
    ok, reply, _ = send_raw(raw, key, _j({"op": "info", "id": 7}))
    assert ok and reply["id"] == 7
    seen = client.stats[agent.name].received
    client.wait_until(lambda: client.stats[agent.name].received > seen + 10, 5.0, "more telemetry")


@pytest.mark.parametrize("fleet", [("planar_arm", "ideal")], indirect=True)
def test_boolean_cable_is_refused_where_an_index_is_served(fleet):
    agent, client, raw = fleet
    key = client.keys.cmd(agent.name)
    client.activate(agent.name)
    client.release(agent.name)
    lease = raw_lease(raw, key)
    ok, reply, _ = send_raw(raw, key, _j({"op": "cables", "lease": lease, "commands": [
        {"cable": True, "mode": "speed", "setpoint": -0.01}]}))
    assert not ok and reply["code"] == "bad_request" and "cable" in reply["message"]
    time.sleep(0.05)
    assert agent.latest.modes[1].value != "speed"  # cable 1 was not driven
    ok, _, _ = send_raw(raw, key, _j({"op": "cables", "lease": lease, "commands": [
        {"cable": 1, "mode": "speed", "setpoint": -0.01}]}))
    assert ok


@pytest.mark.parametrize("fleet", [("planar_arm", "ideal")], indirect=True)
def test_a_huge_estop_reason_is_capped_in_telemetry(fleet):
    agent, client, raw = fleet
    raw.put(client.keys.estop, _j({"reason": "é" * 500_000}))  # 1 MB of UTF-8
    state = client.wait_for_state(agent.name, lambda s: s.fault is not None, 5.0, "the e-stop")
    assert state.lifecycle is Lifecycle.FAULT
    assert len(state.fault.encode()) <= MAX_TEXT_BYTES + len("emergency stop: ")
    assert state.fault.startswith("emergency stop: éé")
    # any payload at all still stops the fleet: garbage and deep JSON included
    client.reset(agent.name)
    raw.put(client.keys.estop, b"[" * 5000)
    client.wait_for_state(agent.name, lambda s: s.lifecycle is Lifecycle.FAULT, 5.0, "the second e-stop")


@pytest.mark.parametrize("fleet", [("planar_arm", "ideal")], indirect=True)
def test_record_writes_only_under_the_runs_folder(fleet, tmp_path):
    agent, client, raw = fleet
    key = client.keys.cmd(agent.name)
    outside = tmp_path / "elsewhere"
    lease = raw_lease(raw, key)
    for run_dir in [str(outside), str(tmp_path / "runs" / ".." / "elsewhere"), "/etc/spirob", "../x"]:
        ok, reply, _ = send_raw(raw, key, _j({"op": "record", "run_dir": run_dir, "recording_id": "r1",
                                              "lease": lease}))
        assert not ok and "outside the agent's runs folder" in reply["message"], run_dir
    assert not outside.exists()
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "a_file").write_text("not a folder")
    ok, reply, _ = send_raw(raw, key, _j({"op": "record", "run_dir": str(tmp_path / "runs" / "a_file"),
                                          "recording_id": "r1", "lease": lease}))
    assert not ok and "is not a folder" in reply["message"]
    ok, reply, _ = send_raw(raw, key, _j({"op": "record", "run_dir": "run_1", "recording_id": "r1",
                                          "lease": lease}))
    assert ok and reply["result"]["run_dir"] == str((tmp_path / "runs" / "run_1").resolve())
    assert (tmp_path / "runs" / "run_1" / "r1.txt").exists()


@pytest.mark.parametrize("fleet", [("planar_arm", "sim")], indirect=True)
def test_nan_and_infinite_objects_are_refused_and_an_unstable_sim_is_recovered_by_reset(fleet):
    agent, client, raw = fleet
    name, key = agent.name, client.keys.cmd(agent.name)
    bad_specs = [
        {"kind": "sphere", "diameter_m": 0.04, "position_m": [float("nan"), 0.3, 0.02]},
        {"kind": "sphere", "diameter_m": 0.04, "position_m": [0.3, 0.3, 0.02], "mass_kg": float("inf")},
        {"kind": "sphere", "diameter_m": 0.04, "position_m": [1e300, 0.3, 0.02]},
        {"kind": "sphere", "diameter_m": 0.04, "position_m": [0.3, 0.3, 0.02], "quat_wxyz": [0, 0, 0, 0]},
        {"kind": "sphere", "diameter_m": 1e-320, "position_m": [0.3, 0.3, 0.02]},  # (found by fuzzing)
    ]
    lease = raw_lease(raw, key)
    for spec in bad_specs:
        ok, reply, _ = send_raw(raw, key, _j({"op": "add_object", "spec": spec, "lease": lease}))
        assert not ok and reply["code"] in COMMAND_ERRORS, spec
    assert agent.backend.world.object_names() == []  # none reached MuJoCo
    ok, reply, _ = send_raw(raw, key, _j({"op": "add_object", "lease": lease, "spec": {
        "kind": "sphere", "diameter_m": 0.04, "position_m": [0.4, 0.4, 0.02], "fixed": True}}))
    assert ok and reply["result"]["name"] == "sphere0"  # the scene still takes a good one
    assert send_raw(raw, key, _j({"op": "remove_object", "lease": lease, "name": "sphere0"}))[0]
    assert agent.backend.lifecycle is Lifecycle.CONFIGURED
    assert send_raw(raw, key, _j({"op": "release", "lease": lease}))[0]
    # a blow-up the checks cannot foresee (here: the state itself made NaN) faults the device ...
    client.activate(name)
    client.set_cable(name, "left", "speed", -0.02)
    with agent._lock:
        agent.backend.world.data.qvel[:] = float("nan")
    state = client.wait_for_state(name, lambda s: s.lifecycle is Lifecycle.FAULT, 10.0, "the fault")
    assert "unstable" in state.fault
    seen = client.stats[name].received
    client.wait_until(lambda: client.stats[name].received > seen + 20, 5.0, "telemetry while in fault")
    # ... and reset recovers it: inactive, then active and driven again, with finite readings
    client.reset(name)
    assert agent.backend.lifecycle is Lifecycle.INACTIVE
    client.activate(name)
    client.set_cable(name, "left", "speed", -0.02)
    start = client.state(name).cables[0].length_m
    moved = client.wait_for_state(
        name, lambda s: s.cables[0].length_m < start - 0.002 and s.lifecycle is Lifecycle.ACTIVE, 10.0,
        "the cable pulling in after the reset")
    assert all(math.isfinite(c.length_m) and math.isfinite(c.tension_n) for c in moved.cables)


@pytest.mark.parametrize("fleet", [("drone_arm", "sim")], indirect=True)
def test_a_nan_mount_pose_is_refused_before_the_simulation(fleet):
    agent, client, raw = fleet
    key = client.keys.pose("drone")
    bad = [
        {"position_m": [float("nan"), 0.0, 2.0], "quat_wxyz": [1.0, 0.0, 0.0, 0.0], "stamp_s": 0.1},
        {"position_m": [0.0, 0.0, 2.0], "quat_wxyz": [float("inf"), 0.0, 0.0, 0.0], "stamp_s": 0.2},
        {"position_m": [0.0, 0.0, 2.0], "quat_wxyz": [0.0, 0.0, 0.0, 0.0], "stamp_s": 0.3},
        {"position_m": [0.0, 0.0], "quat_wxyz": [1.0, 0.0, 0.0, 0.0]},
    ]
    for pose in bad:
        raw.put(key, json.dumps(pose).encode())
    raw.put(key, b"[" * 5000)
    time.sleep(1.0)
    assert len(agent._mount_poses) == 0 and agent.backend._mount_path is None
    state = client.state(agent.name)
    assert state.lifecycle is Lifecycle.CONFIGURED and state.fault is None
    # a good pose (with an unknown, NaN velocity, as the drone sends before its EKF settles) is taken
    good = {"position_m": [0.0, 0.0, 2.0], "quat_wxyz": [1.0, 0.0, 0.0, 0.0], "stamp_s": 0.4,
            "velocity_m_s": [float("nan")] * 3, "mode": "guided"}
    raw.put(key, json.dumps(good).encode())
    client.wait_until(lambda: agent.backend._mount_path is not None, 5.0, "the good pose")


@pytest.mark.parametrize("fleet", [("planar_arm", "ideal")], indirect=True)
def test_telemetry_declares_its_encoding_and_decodes_with_the_documented_layout(fleet, router_endpoint):
    import struct

    import zenoh

    agent, client, raw = fleet
    got: list[Any] = []
    sub = raw.declare_subscriber(client.keys.state(agent.name), lambda s: got.append(
        (str(s.encoding), s.payload.to_bytes())))
    try:
        client.wait_until(lambda: len(got) > 3, 5.0, "samples")
    finally:
        sub.undeclare()
    encoding, payload = got[-1]
    assert encoding == codec.STATE_ENCODING == str(zenoh.Encoding(codec.STATE_ENCODING))
    # the layout of deploy/telemetry.md, decoded with the standard library alone
    magic, version, life, n, _seq, _stamp_s, wall_s = struct.unpack_from("<cBBBIdd", payload)
    assert (magic, version, n) == (b"S", 1, 2)
    values = struct.unpack_from("<" + "B" * n + "d" * 6 * n, payload, struct.calcsize("<cBBBIdd"))
    assert ["configured", "active", "inactive", "fault"][life] == "configured"
    assert abs(wall_s - time.time()) < 5.0 and values[n + 1] == pytest.approx(0.0, abs=0.01)
    assert send_raw(raw, client.keys.cmd(agent.name), b'{"op": "info"}')[0]
