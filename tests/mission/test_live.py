"""Missions on the live fleet: agents in their own processes over a loopback Zenoh router."""

from __future__ import annotations

import io
import json
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session
from spirob_fleet.mission.live import run_mission_live
from spirob_fleet.mission.observers import ProgressPrinter
from tests.fleet.fleetproc import free_tcp_port, start_agent, stop_process
from tests.mission.conftest import DEVICES, mission


@pytest.fixture
def live_fleet(tmp_path: Path) -> Iterator[tuple[str, FleetClient, dict[str, subprocess.Popen]]]:
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    router = open_session(FleetNetwork(mode=ZenohMode.ROUTER, listen=(endpoint,), connect=()))
    procs: dict[str, subprocess.Popen] = {}
    client = None
    try:
        runs = ("--runs-dir", str(tmp_path))  # the agents record only under the mission's runs folder
        procs["planar_arm"] = start_agent(endpoint, DEVICES / "planar_arm.yaml", "--backend", "ideal", *runs)
        procs["rigid_arm"] = start_agent(endpoint, DEVICES / "rigid_arm.yaml", "--backend", "mount_sim",
                                         *runs)
        client = FleetClient.connect(FleetNetwork(connect=(endpoint,)))
        client.wait_for_devices(["planar_arm", "rigid_arm"], timeout_s=60)
        yield endpoint, client, procs
    finally:
        if client is not None:
            client.close()
        for proc in procs.values():
            stop_process(proc, timeout_s=10)
        router.close()


def test_a_mission_runs_on_agents_and_every_process_records_the_run(live_fleet, tmp_path: Path) -> None:
    _, client, _ = live_fleet
    spec = mission(
        {"type": "activate", "devices": ["planar_arm", "rigid_arm"]},
        {
            "type": "cables",
            "device": "planar_arm",
            "set": [{"cable": "left", "mode": "speed", "setpoint": "-2 cm/s"}],
            "hold_s": 0.3,
        },
        {"type": "move_mount", "device": "rigid_arm", "position_m": [0.3, 0.05, 0.45], "timeout_s": 10},
        {"type": "safe", "devices": ["planar_arm", "rigid_arm"]},
    )
    result = run_mission_live(spec, client, runs_dir=tmp_path, devices_dir=DEVICES, observers=[])
    assert result.outcome == "success", result.reason
    run_dir = result.result_file.parent
    manifest = json.loads((run_dir / "run.json").read_text())
    assert manifest["outcome"] == "success"
    assert set(manifest["files"]) >= {"mission", "agent-planar_arm", "agent-rigid_arm"}
    for name in manifest["files"].values():
        assert (run_dir / name).stat().st_size > 0
    assert client.state("planar_arm").cables[0].length_m < -0.003


def test_killing_an_agent_mid_mission_aborts_it_and_makes_the_others_safe(live_fleet, tmp_path: Path) -> None:
    _, client, procs = live_fleet
    spec = mission(
        {"type": "activate", "devices": ["planar_arm", "rigid_arm"]},
        {
            "type": "cables",
            "device": "planar_arm",
            "set": [{"cable": "left", "mode": "speed", "setpoint": "-1 cm/s"}],
        },
        {"type": "wait", "duration_s": 30},
        {"type": "move_mount", "device": "rigid_arm", "position_m": [0.3, 0.0, 0.4]},
    )

    class KillWhenWaiting(ProgressPrinter):
        def step_started(self, record):
            if record.type == "wait":
                procs["rigid_arm"].send_signal(signal.SIGKILL)

    result = run_mission_live(
        spec,
        client,
        runs_dir=tmp_path,
        devices_dir=DEVICES,
        observers=[KillWhenWaiting(io.StringIO())],
    )
    # how fast it ends (the "under a second") is measured by benchmarks/agent_loss.py
    assert result.outcome == "aborted" and "rigid_arm" in result.reason
    saved = json.loads(result.result_file.read_text())
    assert saved["lost_devices"] == ["rigid_arm"] and saved["made_safe"] == ["planar_arm"]
    time.sleep(0.1)
    state = client.state("planar_arm")
    assert state.modes[0].value == "position"  # planar_arm's safe action: hold
