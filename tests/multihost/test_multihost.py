"""A fleet across four hosts (network namespaces, the real CLI in each): discovery, a mission over
three hosts, partitions and healing, a router restart, and every host's recordings in one run.

Timings are measured in benchmarks/multihost.py; these tests assert behaviour: the device is made
safe while its host is still cut off, it is back without a restart, nothing it recorded is lost.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from tests.multihost import figures
from tests.multihost.bed import Bed
from tests.multihost.conftest import DEVICES

MISSIONS = Path(__file__).parent / "missions"
DRONE_ARM_HZ = 200.0  # devices/drone_arm.yaml telemetry_hz


def _mission(bed: Bed, name: str) -> tuple[int, str]:
    out = bed.run("ops", *bed.mission_argv(MISSIONS / f"{name}.yaml"))
    return out.returncode, out.stdout + out.stderr


def _show(bed: Bed, run: Path) -> dict:
    out = bed.run("ops", "logs", "show", run.name, "--json", "--runs-dir", str(bed.runs_dir("ops")))
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_discovery_across_hosts(healthy: Bed) -> None:
    rows = healthy.status("ops")
    assert set(rows) >= DEVICES
    assert all((rows[d]["rate_hz"] or 0) > 0 for d in DEVICES), rows
    # each device host sees the other's devices through the router host
    assert "drone_arm" in healthy.status("arms")
    assert {"planar_arm", "rigid_arm"} <= set(healthy.status("drone"))


def test_mission_across_three_hosts_gathers_every_hosts_recordings(healthy: Bed) -> None:
    code, out = _mission(healthy, "three_hosts")
    assert code == 0, out
    assert "mission three_hosts: success" in out
    run = healthy.latest_run()
    # the agents recorded on their own hosts' disks ...
    for host, device in (("drone", "drone_arm"), ("arms", "planar_arm"), ("arms", "rigid_arm")):
        local = healthy.runs_dir(host) / run.name / f"agent-{device}.rrd"
        assert local.is_file(), f"{device} did not record on its host"
        # ... and `mission run` gathered them into the mission host's run, byte for byte
        assert (run / local.name).read_bytes() == local.read_bytes()
    summary = _show(healthy, run)
    files = summary["files"]
    assert {"mission", "agent-drone_arm", "agent-planar_arm", "agent-rigid_arm"} <= set(files), files
    assert all(f["complete"] for f in files.values()), files
    assert {d["device"] for d in summary["devices"]} >= DEVICES
    query = healthy.run("ops", "logs", "query", run.name, "--device", "drone_arm", "--field", "length_m",
                        "--format", "csv", "--runs-dir", str(healthy.runs_dir("ops")))
    assert query.returncode == 0 and len(query.stdout.splitlines()) > 10, query.stderr
    merged = healthy.dir("ops") / "merged.rrd"
    merge = healthy.run("ops", "logs", "merge", run.name, "--out", str(merged),
                        "--runs-dir", str(healthy.runs_dir("ops")))
    assert merge.returncode == 0 and merged.stat().st_size > 0, merge.stderr


@pytest.mark.parametrize(("down_s", "mission_name"), [(2.0, "hold_across"), (10.0, "hold_one")])
def test_partition_makes_safe_and_heals(healthy: Bed, down_s: float, mission_name: str) -> None:
    """Cut the drone companion off mid-mission: its arm goes safe on its own, the mission ends naming
    it, the agent is back after the heal without a restart, its recording arrives whole.

    The 10 s cut reaches Zenoh's 10 s lease: when the router drops the host, the other hosts'
    traffic stalls about a second and a device driven there may go safe too (benchmarks/multihost.py
    counts it), so that mission drives drone_arm alone."""
    agent = healthy.agent("drone_arm")
    mission = healthy.start_mission(MISSIONS / f"{mission_name}.yaml")
    healthy.wait_line(mission, "hold both", timeout_s=60)
    time.sleep(1.0)  # driving, in position
    t_down = time.time()
    healthy.partition("drone")
    time.sleep(down_s)
    healthy.heal("drone")
    t_up = time.time()
    mission.popen.wait(120)
    out = mission.output()
    assert mission.popen.returncode == 1, out
    run = healthy.latest_run()
    result = json.loads((run / "mission_result.json").read_text())
    assert result["outcome"] in ("failure", "aborted")
    assert "drone_arm" in result["reason"], result["reason"]
    if mission_name == "hold_across":
        assert "planar_arm" in result["made_safe"]  # the mission made its other device safe itself

    # back in status without a restart: same process, never exited
    healthy.wait_devices(DEVICES, timeout_s=60)
    assert agent.alive() and healthy.agent("drone_arm") is agent

    # what the drone host recorded arrives now (the pull closes its recording of this run first)
    pulled = healthy.pull(run)
    local = healthy.runs_dir("drone") / run.name / "agent-drone_arm.rrd"
    assert (run / local.name).read_bytes() == local.read_bytes(), pulled
    watchdog = figures.events(run, "drone_arm", "watchdog")
    assert not [e for e in watchdog if e.wall_s < t_down], "it went safe before the cut: not driven"
    safe = [e for e in watchdog if e.wall_s > t_down]
    assert safe, "no watchdog event recorded"
    assert safe[0].wall_s < t_up, "made safe only after the link came back"
    assert safe[0].data.get("safe_action") == "relax"
    walls = figures.telemetry_wall_s(run, "drone_arm")
    during = walls[(walls > t_down) & (walls < t_up)]
    assert len(during) > 0.5 * DRONE_ARM_HZ * down_s, "telemetry recorded while cut off is missing"

    code, out = _mission(healthy, "three_hosts")
    assert code == 0, out


def test_router_restart_everyone_reconnects(healthy: Bed) -> None:
    probe, lines_file = healthy.start_probe("ops")
    try:
        router = next(p for p in healthy.procs if p.label == "router" and p.alive())
        router.stop()
        healthy.procs.remove(router)
        time.sleep(1.0)
        healthy.start_router()
        t_listening = time.time()
        healthy.wait_devices(DEVICES, timeout_s=60)
        deadline = time.time() + 30
        while time.time() < deadline:
            lines = figures.probe_lines(lines_file)
            if all(figures.seen_again_s(lines, d, t_listening) is not None for d in DEVICES):
                break
            time.sleep(0.2)
        lines = figures.probe_lines(lines_file)
        assert all(figures.seen_again_s(lines, d, t_listening) is not None for d in DEVICES), lines[-1]
    finally:
        probe.stop()
    code, out = _mission(healthy, "three_hosts")
    assert code == 0, out
