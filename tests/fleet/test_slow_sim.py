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
