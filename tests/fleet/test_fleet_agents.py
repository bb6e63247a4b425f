"""Agents in their own processes, a client in this one, a router between: real Zenoh on loopback."""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import pytest
import yaml
from fleetproc import DEVICES, stop_process

from spirob_fleet.cable.models import CableMode, Lifecycle
from spirob_fleet.errors import DeviceFault, LifecycleError, ReadOnlyDevice, SetpointOutOfRange, UnknownDevice
from spirob_fleet.fleet.codec import NotSupported

FLEET = ("planar_arm", "micro_gripper", "rigid_arm")


WATCHDOG_S = 1.0
"""planar_arm's watchdog here: longer than the file's 0.5 s so keep-alives survive a loaded machine."""


@pytest.fixture(scope="module")
def fleet(spawn, client, tmp_path_factory):
    """planar_arm and micro_gripper on the ideal backend, rigid_arm on mount_sim."""
    data = yaml.safe_load((DEVICES / "planar_arm.yaml").read_text())
    planar = tmp_path_factory.mktemp("devices") / "planar_arm.yaml"
    planar.write_text(yaml.safe_dump({**data, "watchdog_s": WATCHDOG_S}))
    spawn(planar, "--backend", "ideal")
    spawn(DEVICES / "micro_gripper.yaml", "--backend", "ideal")
    spawn(DEVICES / "rigid_arm.yaml")
    client.wait_for_devices(FLEET, timeout_s=30)
    return client


def test_discovery_and_telemetry(fleet):
    assert set(FLEET) <= set(fleet.devices())
    state = fleet.state("planar_arm")
    assert state.lifecycle is Lifecycle.CONFIGURED
    assert len(state.cables) == 2
    assert state.cables[0].motor_temp_c == pytest.approx(25.0, abs=5)  # GM6020 reports temperature
    before = fleet.stats["planar_arm"].received
    time.sleep(0.3)
    assert fleet.stats["planar_arm"].received - before > 50  # 500 Hz device
    assert fleet.state("rigid_arm").position_m == pytest.approx((0.3, 0.0, 0.5))


def test_info_describes_limits(fleet):
    info = fleet.info("planar_arm")
    assert [c["name"] for c in info["cables"]] == ["left", "right"]
    assert info["cables"][0]["max_tension_n"] == 100.0
    assert info["watchdog_s"] == WATCHDOG_S


def test_commands_before_activation_are_refused(fleet):
    with pytest.raises(LifecycleError, match="activate"):
        fleet.set_cable("planar_arm", "left", "position", -0.05)


def test_command_ack_and_telemetry_follow(fleet):
    fleet.activate("planar_arm")
    fleet.drive("planar_arm")
    try:
        ack = fleet.set_cable("planar_arm", "left", "position", -0.1)
        assert ack["watchdog_s"] == WATCHDOG_S
        state = fleet.wait_for_state(
            "planar_arm", lambda s: abs(s.cables[0].length_m + 0.1) < 1e-3, timeout_s=5, what="left at -0.1 m"
        )
        assert state.modes[0] is CableMode.POSITION
        assert state.lifecycle is Lifecycle.ACTIVE
        # ideal spring: 500 N/m · 0.1 m = 50 N; current = tension · r / kt (GM6020 0.741 N·m/A, r 15 mm)
        assert state.cables[0].tension_n == pytest.approx(50.0, rel=0.02)
        assert state.cables[0].motor_current_a == pytest.approx(50.0 * 0.015 / 0.741, rel=0.02)
    finally:
        fleet.release("planar_arm")
        fleet.deactivate("planar_arm")


def test_out_of_range_and_unknown_cable_are_typed_errors(fleet):
    fleet.activate("planar_arm")
    try:
        with pytest.raises(SetpointOutOfRange, match=r"outside \[-0.25, 0.05\] m"):
            fleet.set_cable("planar_arm", "left", "position", -0.5)
        with pytest.raises(SetpointOutOfRange, match="outside"):
            fleet.set_cable("planar_arm", "right", "force", 150.0)
        with pytest.raises(SetpointOutOfRange, match="no cable 'middle'"):
            fleet.set_cable("planar_arm", "middle", "speed", 0.01)
    finally:
        fleet.deactivate("planar_arm")


def test_read_only_device_refuses_commands(fleet):
    fleet.activate("micro_gripper")
    with pytest.raises(ReadOnlyDevice, match="read-only"):
        fleet.set_cable("micro_gripper", "left", "position", -0.01)
    assert fleet.state("micro_gripper").cables[0].length_m == 0.0


def test_unknown_device_and_unsupported_op(fleet):
    with pytest.raises(UnknownDevice, match="no device 'ghost'"):
        fleet.command("ghost", "info", timeout_s=0.5)
    with pytest.raises(NotSupported, match="add_object"):
        fleet.command("planar_arm", "add_object", spec={"kind": "sphere"})


def test_watchdog_makes_a_silent_clients_device_safe(fleet):
    fleet.activate("planar_arm")
    since = fleet.event_count
    fleet.set_cable("planar_arm", "right", "speed", -0.05)  # pulling in, then the client falls silent
    event = fleet.wait_for_event("planar_arm", "watchdog", timeout_s=5, since=since)
    assert event["data"]["safe_action"] == "hold"
    state = fleet.wait_for_state(
        "planar_arm", lambda s: s.lifecycle is Lifecycle.INACTIVE, timeout_s=2, what="planar_arm inactive"
    )
    assert state.modes == (CableMode.POSITION, CableMode.POSITION)  # hold: position mode where it was
    held = state.cables[1].length_m
    assert held < -0.01  # it did pull for ~1 s before the watchdog
    time.sleep(0.2)
    assert fleet.state("planar_arm").cables[1].length_m == pytest.approx(held, abs=2e-3)


def test_keepalive_keeps_a_driven_device_active(fleet):
    fleet.activate("planar_arm")
    fleet.set_cable("planar_arm", "left", "position", -0.05)
    fleet.drive("planar_arm")
    try:
        time.sleep(2.5 * WATCHDOG_S)
        assert fleet.state("planar_arm").lifecycle is Lifecycle.ACTIVE
    finally:
        fleet.release("planar_arm")
        fleet.deactivate("planar_arm")


def test_mount_moves_and_publishes_its_pose(fleet, router_endpoint):
    poses: list[dict] = []
    sub = fleet._session.declare_subscriber(
        fleet.keys.pose("rigid_arm"), lambda s: poses.append(json.loads(s.payload.to_bytes()))
    )
    try:
        fleet.activate("rigid_arm")
        fleet.drive("rigid_arm")
        with pytest.raises(SetpointOutOfRange, match="outside the workspace"):
            fleet.move("rigid_arm", [2.0, 0.0, 0.5])
        duration = fleet.move("rigid_arm", [0.3, 0.1, 0.5], speed_m_s=0.2)["duration_s"]
        assert duration == pytest.approx(0.5, rel=0.01)
        fleet.wait_for_state("rigid_arm", lambda s: not s.moving and s.position_m[1] > 0.099, timeout_s=5)
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and not (poses and poses[-1]["position_m"][1] > 0.1 - 1e-9):
            time.sleep(0.01)
        assert poses and set(poses[-1]) == {"frame", "position_m", "quat_wxyz", "stamp_s"}
        assert poses[-1]["frame"] == "enu"
        assert poses[-1]["position_m"] == pytest.approx([0.3, 0.1, 0.5], abs=1e-6)
    finally:
        fleet.release("rigid_arm")
        sub.undeclare()


def test_killed_agent_is_seen_gone(spawn, fleet):
    proc = spawn(DEVICES / "drone_arm.yaml", "--backend", "ideal")
    fleet.wait_for_devices(["drone_arm"], timeout_s=30)
    gone = threading.Event()
    seen: list[float] = []

    def on_alive(device: str, alive: bool, t: float) -> None:
        if device == "drone_arm" and not alive:
            seen.append(t)
            gone.set()

    fleet.on_alive(on_alive)
    t_kill = time.perf_counter()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    # The latency (a few ms) is measured in benchmarks/fleet_latency.py; here: it arrives, and soon.
    assert gone.wait(5.0), "the killed agent's liveliness token was never seen gone"
    assert seen[0] - t_kill < 2.0
    assert "drone_arm" not in fleet.devices()
    stop_process(proc)


def test_estop_stops_every_device_until_reset(fleet):
    fleet.activate("planar_arm")
    fleet.activate("rigid_arm")
    since = fleet.event_count
    fleet.estop("test")
    for name in ("planar_arm", "rigid_arm"):
        state = fleet.wait_for_state(name, lambda s: s.lifecycle is Lifecycle.FAULT, timeout_s=3)
        assert state.fault == "emergency stop: test"
    fleet.wait_for_event("planar_arm", "estop", timeout_s=3, since=since)
    with pytest.raises(DeviceFault, match="emergency stop"):
        fleet.activate("planar_arm")
    for name in FLEET:
        fleet.reset(name)
    state = fleet.wait_for_state("planar_arm", lambda s: s.lifecycle is Lifecycle.INACTIVE, timeout_s=3)
    assert state.fault is None
    fleet.activate("planar_arm")
    fleet.deactivate("planar_arm")


def test_garbage_on_fleet_keys_is_ignored_with_a_warning(fleet, caplog):
    caplog.set_level("WARNING", logger="spirob_fleet.fleet.client")
    events = fleet.event_count
    fleet._session.put(fleet.keys.state("planar_arm"), b"\x00garbage")
    fleet._session.put(fleet.keys.event("planar_arm"), b"[1, 2]")
    received = fleet.stats["planar_arm"].received
    fleet.wait_until(lambda: fleet.stats["planar_arm"].received > received + 10, 5, "more telemetry")
    messages = " ".join(r.getMessage() for r in caplog.records)
    assert "ignored a bad state sample" in messages and "ignored a bad event" in messages
    assert all(isinstance(e, dict) and "kind" in e for _, e in list(fleet.events)[events:])
