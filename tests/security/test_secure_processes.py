"""Every fleet process joins a secured router with its own credentials: the drone bridge and the
vehicle sim included. The shipped deploy/acl.json5 is the one generated from devices/."""

from __future__ import annotations

import json
import queue
import subprocess
import sys
from pathlib import Path

from spirob_fleet.drone import DroneLink, LinkOptions
from spirob_fleet.fleet.acl import generate_acl
from spirob_fleet.fleet.credentials import OPERATOR_USER, agent_user
from spirob_fleet.fleet.keys import FleetKeys
from tests.security.secure_fleet import FLEET, SecureFleet

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "spirob_fleet.cli"]


def test_the_shipped_acl_is_the_one_generated_from_the_device_files():
    from spirob_fleet.commands.security import device_list

    text = (ROOT / "deploy" / "acl.json5").read_text()
    body = "\n".join(line for line in text.splitlines() if not line.startswith("//"))
    assert json.loads(body) == generate_acl("default", device_list(ROOT / "devices"))


def test_the_drone_bridge_and_vehicle_sim_join_a_secured_router(tmp_path, udp_port):
    fleet = SecureFleet(tmp_path, [("drone", None), ("drone_arm", "drone")])
    keys = FleetKeys(FLEET)
    procs: list[subprocess.Popen] = []
    joined = ["--fleet", FLEET, "--name", "drone", "--zenoh-mode", "client", "--zenoh-connect",
              fleet.endpoint, "--credentials", fleet.creds(agent_user("drone"))]
    log = (tmp_path / "drone.log").open("w")
    try:
        procs.append(subprocess.Popen([*CLI, "drone", "sim", "--listen", f"udpin:127.0.0.1:{udp_port}",
                                       "--prearm-delay", "0.2", "--gcs-failsafe", "0", *joined],
                                      stdout=log, stderr=subprocess.STDOUT, cwd=ROOT))
        url = f"udpout:127.0.0.1:{udp_port}"
        with DroneLink(url, LinkOptions(connect_timeout_s=30)) as link:
            link.wait_for(lambda s: False, 0.3)  # the sim runs: its Zenoh session is open
        poses: queue.Queue = queue.Queue()
        operator = fleet.session(OPERATOR_USER)
        operator.declare_subscriber(keys.pose("drone"), lambda s: poses.put(json.loads(s.payload.to_bytes())))
        procs.append(subprocess.Popen([*CLI, "drone", "bridge", "--url", url, "--timeout", "30", *joined],
                                      stdout=log, stderr=subprocess.STDOUT, cwd=ROOT))
        pose = poses.get(timeout=40)
        assert pose["frame"] == "enu" and len(pose["position_m"]) == 3
        assert all(p.poll() is None for p in procs), (tmp_path / "drone.log").read_text()
    finally:
        for proc in procs:
            proc.terminate()
            proc.wait(timeout=20)
        log.close()
        fleet.close()


def test_a_drone_process_without_credentials_is_refused_clearly(tmp_path):
    fleet = SecureFleet(tmp_path, [("drone", None)])
    try:
        out = subprocess.run([*CLI, "drone", "sim", "--listen", "udpin:127.0.0.1:1", "--duration", "1",
                              "--zenoh-mode", "client", "--zenoh-connect", fleet.endpoint, "--fleet", FLEET],
                             capture_output=True, text=True, timeout=60, cwd=ROOT)
    finally:
        fleet.close()
    assert out.returncode == 2, out.stderr
    assert "cannot open a zenoh session" in out.stderr and "--credentials" in out.stderr
    assert "Traceback" not in out.stderr
