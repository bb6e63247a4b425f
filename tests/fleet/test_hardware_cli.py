"""Motor devices through the fleet: two emulated dji_can devices on one bus served by one agent process,
homing before activation, over the CLI (typed errors, never a traceback)."""

from __future__ import annotations

import json
import subprocess
import sys
import uuid
from pathlib import Path
from typing import Any

import yaml
from fleetproc import ROOT, stop_process

from spirob_fleet.fleet.client import FleetClient

CLI = [sys.executable, "-m", "spirob_fleet.cli"]
LIMITS = {"min_length_m": -0.1, "max_length_m": 0.05, "max_speed_m_s": 0.1, "max_tension_n": 30.0}


def _device(folder: Path, name: str, ids: list[int], channel: str) -> Path:
    spec: dict[str, Any] = {
        "name": name, "kind": "cable_group", "design": "array_arm", "backend": "dji_can",
        "backends": {"dji_can": {"interface": "virtual", "channel": channel, "emulate": True,
                                 "feedback_timeout_s": 0.5}},
        "homing": {"method": "operator", "state_file": str(folder / f"{name}.home.json")},
        "cables": [{"name": f"c{i}", "motor": "M2006", "bus_id": i, "spool_radius_m": 0.012, "limits": LIMITS}
                   for i in ids],
    }
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _cmd(endpoint: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, "cmd", *args[:1], "--connect", endpoint, *args[1:]], capture_output=True,
                          text=True, timeout=30, cwd=ROOT)


def test_one_process_serves_a_shared_bus_and_homing_gates_activation(
        tmp_path: Path, client: FleetClient, router_endpoint: str) -> None:
    channel = f"fleet-{uuid.uuid4().hex}"
    files = [_device(tmp_path, "bench_a", [1, 2], channel), _device(tmp_path, "bench_b", [3, 4], channel)]
    # one agent process, one owner of the bus for both (as `up` starts it)
    agent = subprocess.Popen([*CLI, "agent", *map(str, files), "--connect", router_endpoint],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    try:
        client.wait_until(lambda: {"bench_a", "bench_b"} <= set(client.alive), 40.0, "bench_a and bench_b")
        refused = _cmd(router_endpoint, "bench_a", "activate")
        assert refused.returncode == 2 and "has not been homed" in refused.stderr
        assert "home --confirm-straight" in refused.stderr and "Traceback" not in refused.stderr
        for name in ("bench_a", "bench_b"):
            homed = _cmd(router_endpoint, name, "home", "--confirm-straight")
            assert homed.returncode == 0, homed.stderr
            assert json.loads(homed.stdout)["homed"] is True
            assert _cmd(router_endpoint, name, "activate").returncode == 0
        assert (tmp_path / "bench_a.home.json").exists() and (tmp_path / "bench_b.home.json").exists()
    finally:
        stop_process(agent)
