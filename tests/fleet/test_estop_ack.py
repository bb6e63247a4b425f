"""The acknowledged e-stop: every live device acks it or is named as not reached; one name, one agent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from fleetproc import DEVICES, ROOT

from spirob_fleet.fleet.client import FleetClient

CLI = [sys.executable, "-m", "spirob_fleet.cli"]


def _wait_alive(client: FleetClient, names: set[str], timeout_s: float = 30.0) -> None:
    client.wait_until(lambda: names <= set(client.alive), timeout_s, f"devices {sorted(names)}")


def test_estop_reports_a_frozen_agent_as_not_reached(spawn, client: FleetClient,
                                                     router_endpoint: str) -> None:
    arm = spawn(DEVICES / "planar_arm.yaml", "--backend", "ideal")
    mount = spawn(DEVICES / "rigid_arm.yaml")
    _wait_alive(client, {"planar_arm", "rigid_arm"})
    os.kill(mount.pid, signal.SIGSTOP)  # alive to Zenoh (its session's lease holds) but answering nothing
    try:
        out = subprocess.run([*CLI, "cmd", "all", "--connect", router_endpoint, "estop", "ack test"],
                             capture_output=True, text=True, timeout=30, cwd=ROOT)
    finally:
        os.kill(mount.pid, signal.SIGCONT)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "stopped      planar_arm" in out.stdout
    assert "NOT REACHED  rigid_arm" in out.stdout and "did not answer" in out.stdout
    assert "did not acknowledge" in out.stderr
    assert arm.poll() is None
    # the reached device is stopped (its fault latched); once thawed, the other acks a second stop
    assert client.command("planar_arm", "state")  # it still answers, in fault
    report = client.estop_acked("ack test again", timeout_s=3.0)
    assert set(report.stopped) >= {"planar_arm", "rigid_arm"} and not report.not_reached
    for device in ("planar_arm", "rigid_arm"):
        client.reset(device)


def test_an_agent_refuses_a_name_already_alive(spawn, client: FleetClient) -> None:
    if "planar_arm" not in client.alive:
        spawn(DEVICES / "planar_arm.yaml", "--backend", "ideal")
    _wait_alive(client, {"planar_arm"})
    twin = spawn(DEVICES / "planar_arm.yaml", "--backend", "ideal")
    out, _ = twin.communicate(timeout=30)
    assert twin.returncode == 2
    assert "a device named 'planar_arm' is already alive" in out and "hint:" in out
    time.sleep(0.2)
    assert "planar_arm" in client.alive  # the first one serves on
