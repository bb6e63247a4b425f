"""An agent whose simulation runs slower than real time keeps serving: real processes, real Zenoh.

drone_arm's simulation is made far costlier than real time here (many physics substeps per motor
tick), so its clock lags the wall clock. The agent must still answer every command, publish
telemetry, follow its mount's poses, and its watchdog must not stop the device while the client
keeps it alive; once the client falls silent, the watchdog must still fire. No timed assertions:
the lag is the premise (checked from what the agent reports), the rest are outcomes.
"""

from __future__ import annotations

import json
import threading
import time

import pytest
import yaml
from fleetproc import DEVICES

from spirob_fleet.cable.models import Lifecycle

SUBSTEPS = 10
"""Physics steps per 1 ms motor tick: ~10x the drone arm's normal cost, slower than real time."""
DRIVE_S = 4.0
"""How long the client drives the lagging device."""


@pytest.fixture(scope="module")
def slow_arm(spawn, client, tmp_path_factory):
    data = yaml.safe_load((DEVICES / "drone_arm.yaml").read_text())
    data["backends"]["sim"] = {**data["backends"]["sim"], "substeps": SUBSTEPS}
    path = tmp_path_factory.mktemp("devices") / "drone_arm.yaml"
    path.write_text(yaml.safe_dump(data))
    spawn(path)
    client.wait_for_devices(["drone_arm"], timeout_s=60)
    client.wait_until(lambda: "drone_arm" in client.latest, 30.0, "drone_arm telemetry")
    return client


def _publish_mount_poses(client, stop: threading.Event) -> None:
    """What the drone bridge does: the drone's pose at 30 Hz, here climbing slowly."""
    pub = client._session.declare_publisher(client.keys.pose("drone"))
    try:
        t0 = time.monotonic()
        while not stop.wait(1 / 30):
            z = 1.05 + 0.05 * min(1.0, time.monotonic() - t0)
            pub.put(json.dumps({"frame": "enu", "position_m": [0.0, 0.0, z],
                                "quat_wxyz": [0.7071068, 0.0, 0.0, 0.7071068], "stamp_s": 0.0,
                                "velocity_m_s": [0.0, 0.0, 0.05]}))
    finally:
        pub.undeclare()


def test_a_lagging_simulation_keeps_serving_and_its_watchdog_waits_for_the_client(slow_arm):
    fleet = slow_arm
    base_z0 = fleet.command("drone_arm", "body_points")["value"][-1][2]  # the arm's base, at its mount
    stop = threading.Event()
    poser = threading.Thread(target=_publish_mount_poses, args=(fleet, stop), daemon=True)
    poser.start()
    since = fleet.event_count
    acks = 0
    stamps = []
    try:
        fleet.activate("drone_arm")
        fleet.drive("drone_arm")
        t0 = time.monotonic()
        k = 0
        while time.monotonic() - t0 < DRIVE_S:
            setpoint = -0.002 * (k % 5)
            result = fleet.set_cables("drone_arm", [{"cable": c, "mode": "position", "setpoint": setpoint}
                                                    for c in ("c1", "c2", "c3")])
            assert result["watchdog_s"] == 0.5  # acked (a refusal or a timeout raises)
            acks += 1
            stamps.append(fleet.state("drone_arm").stamp_s)
            k += 1
            time.sleep(0.1)
        reply = fleet.command("drone_arm", "state")
        assert fleet.state("drone_arm").lifecycle is Lifecycle.ACTIVE
    finally:
        fleet.release("drone_arm")
        stop.set()
        poser.join()
    kinds = [e["kind"] for n, e in list(fleet.events) if n >= since and e.get("device") == "drone_arm"]
    # the premise: the simulation did fall behind real time, and the agent said so
    assert reply["sim_lag_s"] > 0.5, f"the simulation kept up ({reply['sim_lag_s']:.3f} s behind)"
    assert any(e["kind"] == "sim_lag" for _, e in list(fleet.events) if e.get("device") == "drone_arm")
    # the outcomes: served throughout, telemetry flowed (the sim's clock advanced), no watchdog stop
    assert acks >= 10
    assert stamps[-1] > stamps[0]
    assert "watchdog" not in kinds
    # a client that really falls silent is still caught
    fleet.set_cables("drone_arm", [{"cable": "c1", "mode": "position", "setpoint": 0.0}])
    event = fleet.wait_for_event("drone_arm", "watchdog", timeout_s=30, since=since)
    assert event["data"]["safe_action"] == "relax"
    fleet.wait_for_state("drone_arm", lambda s: s.lifecycle is Lifecycle.INACTIVE, timeout_s=30)
    # the simulation replays the mount poses it was sent on its own clock: once it has reached the
    # device time of the last one, the arm's base has gone up with them (from z = 1.026 m to 1.10 m)
    reply = fleet.command("drone_arm", "state")
    device_now_s = reply["stamp_s"] + reply["sim_lag_s"]
    fleet.wait_for_state("drone_arm", lambda s: s.stamp_s >= device_now_s, timeout_s=300,
                         what="the simulation at the time of the last pose")
    base_z = fleet.command("drone_arm", "body_points")["value"][-1][2]
    assert base_z > base_z0 + 0.05


def test_activate_returns_once_the_telemetry_shows_the_device_active(slow_arm):
    """A lagging simulation's tick is long, so the sample the client holds right after an `activate`
    may still say inactive; a mission step that judged the device by it failed at once with "stopped
    under the step" (CI, under load). The activation is answered with the first sample that shows it."""
    fleet = slow_arm
    fleet.deactivate("drone_arm")
    fleet.wait_for_state("drone_arm", lambda s: s.lifecycle is Lifecycle.INACTIVE, timeout_s=30)
    for _ in range(5):
        fleet.activate("drone_arm")
        assert fleet.state("drone_arm").lifecycle is Lifecycle.ACTIVE
        fleet.deactivate("drone_arm")
        fleet.wait_for_state("drone_arm", lambda s: s.lifecycle is Lifecycle.INACTIVE, timeout_s=30)


class _DeviceClockAtStart:
    """An observer: the device clock (the simulation's stamp plus its lag) when the named step starts."""

    def __init__(self, client, step_name: str) -> None:
        self.client, self.step_name = client, step_name
        self.device_s = self.lag_s = None

    def step_started(self, record) -> None:
        if record.name == self.step_name:
            reply = self.client.command("drone_arm", "state")
            self.device_s, self.lag_s = reply["stamp_s"] + reply["sim_lag_s"], reply["sim_lag_s"]

    def step_finished(self, record) -> None:
        pass

    def message(self, text: str) -> None:
        pass


def test_a_cables_step_acts_only_once_the_lagging_simulation_has_caught_up(slow_arm):
    """A release sent while the simulation still replays the drone's descent would drop the barrel in
    the air: the step's settings reach the arm at the device time the step started, not earlier in
    the simulation's past (mission/device_sync.py)."""
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.port import LiveFleet
    from tests.mission.conftest import mission

    fleet = slow_arm
    cables = ("c1", "c2", "c3")
    spec = mission(
        {"type": "activate", "devices": ["drone_arm"]},
        {"type": "cables", "device": "drone_arm", "hold_s": 0.1,
         "set": [{"cable": c, "mode": "position", "setpoint": 0.0} for c in cables]},
        {"type": "wait", "duration_s": 1.0},  # the simulation falls behind the device clock
        {"type": "cables", "name": "release", "device": "drone_arm", "hold_s": 0.1,
         "set": [{"cable": c, "mode": "relaxed"} for c in cables]})
    seen: list[tuple[float, tuple]] = []
    stop = threading.Event()

    def watch() -> None:  # every telemetry sample's stamp and modes, as the client receives them
        while not stop.wait(0.002):
            s = fleet.state("drone_arm")
            if not seen or s.stamp_s != seen[-1][0]:
                seen.append((s.stamp_s, tuple(getattr(m, "value", m) for m in s.modes)))

    fleet.command("drone_arm", "catch_up")  # as `mission run` does: not the backlog of the test before
    since = fleet.event_count
    at_start = _DeviceClockAtStart(fleet, "release")
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        result = MissionEngine(spec, LiveFleet(fleet), observers=[at_start]).run()
    finally:
        stop.set()
        watcher.join()
        fleet.release("drone_arm")
    events = [e for n, e in list(fleet.events) if n >= since and e.get("device") == "drone_arm"]
    assert result.outcome == "success", (result.reason, [(e["kind"], e.get("message")) for e in events])
    release = result.records("cables")[1]
    assert at_start.lag_s > 0.2  # the premise: the simulation lagged when the step started
    held = next(i for i, (_, modes) in enumerate(seen) if all(m == "position" for m in modes))
    relaxed_since = next(t for t, modes in seen[held:] if all(m == "relaxed" for m in modes))
    assert relaxed_since >= at_start.device_s  # the arm got the release only at the step's time
    assert release.measured["device_sync_s"] > 0  # the step waited for it
