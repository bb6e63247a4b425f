"""The generated ACL and usrpwd credentials, proved over real Zenoh sessions on loopback: every allow
and every deny of fleet/acl.py. A router (a Python session in router mode, as `up` runs it) applies
them; a real agent serves planar_arm; operators and an attacker holding an agent's password try
everything."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from spirob_fleet.backends import create_backend
from spirob_fleet.cable.models import Lifecycle
from spirob_fleet.device_config import load_device_file
from spirob_fleet.errors import ConfigError, DeviceTimeout, LeaseHeld, UnknownDevice
from spirob_fleet.fleet.agent import DeviceAgent
from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.credentials import OPERATOR_USER, agent_user
from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.fleet.network import FleetNetwork, open_session
from tests.security.secure_fleet import FLEET, SecureFleet

DEVICES = Path(__file__).resolve().parents[2] / "devices"
KEYS = FleetKeys(FLEET)
QUIET_S = 0.8
"""How long a denied message is given to arrive anyway (a loopback message takes < 5 ms)."""


@pytest.fixture(scope="module")
def secure(tmp_path_factory) -> Iterator[tuple[SecureFleet, DeviceAgent]]:
    fleet = SecureFleet(tmp_path_factory.mktemp("secure"), [("planar_arm", None), ("rigid_arm", None)])
    config = load_device_file(DEVICES / "planar_arm.yaml").model_copy(update={"backend": "ideal",
                                                                                "watchdog_s": 5.0})
    try:
        agent_session = fleet.session(agent_user("planar_arm"))
        with DeviceAgent(config, create_backend(config), agent_session, keys=KEYS) as agent:
            yield fleet, agent
    finally:
        fleet.close()


@pytest.fixture
def operator(secure) -> Iterator[FleetClient]:
    fleet, agent = secure
    with FleetClient.connect(fleet.net(OPERATOR_USER), holder="operator one") as client:
        client.wait_for_devices([agent.name], timeout_s=10)
        yield client
        with_reset(client, agent)


def with_reset(client: FleetClient, agent: DeviceAgent) -> None:
    """Leave the device as the next test expects it: no e-stop, no fault, inactive."""
    if agent.estop_reason is not None or agent.backend.lifecycle is Lifecycle.FAULT:
        client.reset(agent.name)


def heard(session: Any, key: str, action: Any, wait_s: float = QUIET_S) -> list[bytes]:
    """What `session` receives on `key` while `action()` runs."""
    got: list[bytes] = []
    sub = session.declare_subscriber(key, lambda s: got.append(s.payload.to_bytes()))
    try:
        time.sleep(0.2)
        action()
        time.sleep(wait_s)
    finally:
        sub.undeclare()
    return got


def answered(session: Any, key: str, payload: dict, timeout_s: float = QUIET_S) -> list[Any]:
    return [r for r in session.get(key, payload=json.dumps(payload).encode(), timeout=timeout_s) if r.ok]


def assert_no_ghost(impostor: Any, operator: FleetClient) -> None:
    """A liveliness token `impostor` declares for a device 'ghost' is seen by no operator."""
    token = impostor.liveliness().declare_token(KEYS.alive("ghost"))
    try:
        time.sleep(QUIET_S)
        assert "ghost" not in operator.devices()
    finally:
        token.undeclare()


def assert_cannot_answer_for(impostor: Any, watcher: Any, device: str) -> None:
    """A queryable `impostor` declares on `device`'s cmd answers nobody."""
    q = impostor.declare_queryable(KEYS.cmd(device), lambda query: query.reply(query.key_expr, b"{}"))
    try:
        time.sleep(0.2)
        assert answered(watcher, KEYS.cmd(device), {"op": "info"}) == []
    finally:
        q.undeclare()


# --- authentication -----------------------------------------------------------------------------------
def test_a_session_without_or_with_wrong_credentials_cannot_connect(secure, tmp_path):
    fleet, _ = secure
    with pytest.raises(ConfigError, match="cannot open a zenoh session"):
        open_session(fleet.net(None))
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"user": OPERATOR_USER, "password": "guess"}))
    wrong.chmod(0o600)
    with pytest.raises(ConfigError, match="cannot open a zenoh session"):
        open_session(FleetNetwork(fleet=FLEET, connect=(fleet.endpoint,), credentials=str(wrong)))
    stranger = tmp_path / "stranger.json"
    stranger.write_text(json.dumps({"user": "mallory", "password": "anything"}))
    stranger.chmod(0o600)
    with pytest.raises(ConfigError):
        open_session(FleetNetwork(fleet=FLEET, connect=(fleet.endpoint,), credentials=str(stranger)))


def test_credentials_are_private_files(secure):
    fleet, _ = secure
    folder = fleet.base / FLEET
    assert folder.stat().st_mode & 0o777 == 0o700
    for path in folder.iterdir():
        assert path.stat().st_mode & 0o777 == 0o600, path
    readable = folder / "operator.json"
    readable.chmod(0o644)
    try:
        with pytest.raises(ConfigError, match="readable by others"):
            open_session(fleet.net(OPERATOR_USER))
    finally:
        readable.chmod(0o600)


# --- what an operator may do ----------------------------------------------------------------------------
def test_an_operator_sees_and_drives_the_fleet(secure, operator):
    _, agent = secure
    name = agent.name
    assert name in operator.devices()
    seen = operator.stats[name].received
    operator.wait_until(lambda: operator.stats[name].received > seen + 10, 5.0, "telemetry")
    assert operator.info(name)["device"] == name
    operator.activate(name)
    operator.set_cable(name, "left", "speed", -0.01)
    operator.wait_for_state(name, lambda s: s.setpoints[0] == pytest.approx(-0.01), 5.0, "the setpoint")
    operator.deactivate(name)


def test_an_operator_cannot_command_a_device_another_operator_leases(secure, operator):
    fleet, agent = secure
    with FleetClient.connect(fleet.net(OPERATOR_USER), holder="operator two") as other:
        other.wait_for_devices([agent.name], timeout_s=10)
        operator.activate(agent.name)
        with pytest.raises(LeaseHeld, match="operator one") as exc:
            other.set_cable(agent.name, "left", "speed", -0.01)
        assert exc.value.holder == "operator one"
        operator.release(agent.name)
        other.deactivate(agent.name)  # free now: the other operator takes it
        assert operator.holder_of(agent.name) == "operator two"


def test_any_operator_can_estop_and_the_estop_reaches_the_agent(secure, operator):
    fleet, agent = secure
    with FleetClient.connect(fleet.net(OPERATOR_USER), holder="operator two") as other:
        other.wait_for_devices([agent.name], timeout_s=10)
        operator.activate(agent.name)
        other.estop("seen from the other bench")
        operator.wait_for_state(agent.name, lambda s: s.lifecycle is Lifecycle.FAULT, 5.0, "the e-stop")
        with pytest.raises(LeaseHeld):
            other.reset(agent.name)  # the holder resets, not any operator
    operator.reset(agent.name)


def test_an_operator_serves_and_queries_mission_control(secure):
    fleet, _ = secure
    engine_side, console = fleet.session(OPERATOR_USER), fleet.session(OPERATOR_USER)
    q = engine_side.declare_queryable(KEYS.mission_control,
                                      lambda query: query.reply(query.key_expr, b'{"state": "running"}'))
    try:
        time.sleep(0.2)
        assert len(answered(console, KEYS.mission_control, {"op": "status"}, timeout_s=2.0)) == 1
    finally:
        q.undeclare()


def test_an_operator_cannot_impersonate_a_device(secure, operator):
    fleet, _ = secure
    impostor, watcher = fleet.session(OPERATOR_USER), fleet.session(OPERATOR_USER)
    fake = heard(watcher, KEYS.state("rigid_arm"), lambda: impostor.put(KEYS.state("rigid_arm"), b"{}"))
    assert fake == []
    assert_no_ghost(impostor, operator)
    assert_cannot_answer_for(impostor, watcher, "rigid_arm")


# --- what an agent may do --------------------------------------------------------------------------------
def test_an_agent_publishes_its_own_keys_only(secure, operator):
    fleet, _ = secure
    attacker = fleet.session(agent_user("planar_arm"))  # its own password, stolen or misused
    watcher = fleet.session(OPERATOR_USER)
    # its own key passes (the real agent's telemetry does, and so would this) …
    own = heard(watcher, KEYS.event("planar_arm"), lambda: attacker.put(
        KEYS.event("planar_arm"), json.dumps({"device": "planar_arm", "kind": "note", "message": "x"})))
    assert own
    # … another device's keys do not, nor any key outside its own
    for key in [KEYS.state("rigid_arm"), KEYS.event("rigid_arm"), KEYS.pose("rigid_arm"),
                KEYS.state("ghost"), f"{KEYS.prefix}/anything"]:
        assert heard(watcher, key, lambda k=key: attacker.put(k, b'{"fault": "SPOOFED"}')) == [], key
    assert_no_ghost(attacker, operator)


def test_an_agent_cannot_command_estop_or_answer_for_another(secure, operator):
    fleet, agent = secure
    attacker = fleet.session(agent_user("planar_arm"))
    # no command: its queries get no answer
    assert answered(attacker, KEYS.cmd("planar_arm"), {"op": "info"}) == []
    client = FleetClient(attacker, keys=KEYS)
    try:
        with pytest.raises((DeviceTimeout, UnknownDevice)):  # it does not even see the device
            client.command("planar_arm", "info", timeout_s=0.5)
    finally:
        client.close()
    # no e-stop
    attacker.put(KEYS.estop, json.dumps({"reason": "agent attack"}).encode())
    time.sleep(QUIET_S)
    assert agent.estop_reason is None and operator.state("planar_arm").fault is None
    # no answering another device's commands
    assert_cannot_answer_for(attacker, fleet.session(OPERATOR_USER), "rigid_arm")


def test_an_agent_hears_the_estop_but_not_other_devices(secure, operator):
    fleet, agent = secure
    listener = fleet.session(agent_user("rigid_arm"))
    assert heard(listener, KEYS.state("planar_arm"), lambda: None) == []  # not rigid_arm's business
    got = heard(listener, KEYS.estop, lambda: operator.estop("heard by every agent"))
    assert len(got) == 1 and b"heard by every agent" in got[0]
    operator.wait_for_state(agent.name, lambda s: s.lifecycle is Lifecycle.FAULT, 5.0, "the e-stop")
