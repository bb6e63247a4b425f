"""`spirob-fleet demo`, the README's main job: it starts the simulated fleet, runs missions with
progress, prints a summary and says how to open the runs. Here with the octopus mission only (the
full demo's drone and array missions are minutes of physics; `./scripts/demo` runs all three)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from spirob_fleet.commands.demo import _highlights
from spirob_fleet.fleet.credentials import CONFIG_DIR_ENV
from spirob_fleet.mission.record import StepRecord

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.whole_machine
def test_demo_starts_the_fleet_runs_a_mission_and_says_how_to_look_at_it(tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    # the demo's fleet is secured (its `up` makes credentials): in a folder of this test's own, so
    # that no later test's process finds them and offers them to an open test router
    env = {**os.environ, CONFIG_DIR_ENV: str(tmp_path / "config")}
    proc = subprocess.run(
        [sys.executable, "-m", "spirob_fleet.cli", "demo", "missions/octopus_grasp.yaml",
         "--runs-dir", str(runs)],
        cwd=ROOT, capture_output=True, text=True, timeout=600, env=env,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = proc.stdout
    assert "=== mission octopus_grasp" in out
    # the mission's fleet is its own devices, not every device file (idle simulations slow the others)
    fleets = [line for line in out.splitlines() if line.startswith("fleet up in")]
    assert len(fleets) == 1 and fleets[0].endswith(": planar_arm"), fleets
    assert (runs / "demo-fleet-octopus_grasp.log").is_file()
    assert "SUCCESS  octopus_grasp" in out and "grasp_held = True" in out
    run_dirs = [d for d in runs.iterdir() if d.is_dir()]
    assert len(run_dirs) == 1
    result = json.loads((run_dirs[0] / "mission_result.json").read_text())
    assert result["outcome"] == "success"
    assert f"spirob-fleet logs show {run_dirs[0].name}" in out
    assert any(p.suffix == ".rrd" for p in run_dirs[0].iterdir())  # the agents' and the engine's logs
    assert (tmp_path / "config" / "default" / "operator.json").stat().st_mode & 0o777 == 0o600


def test_summary_leaves_out_a_hold_that_measured_nothing() -> None:
    waited = StepRecord("1", "drone", "wait for the hover point", "success", measured={"max_error_m": 0.0,
                                                                                          "samples": 0})
    held = StepRecord("2", "drone", "hover", "success", measured={"max_error_m": 0.035, "samples": 20})
    grasp = StepRecord("3", "whip_curl", "whip", "success", measured={"held": True})
    result = SimpleNamespace(records=lambda: [waited, held, grasp])
    assert _highlights(result) == ["2 hover: max_error_m = 0.035", "3 whip: held = True"]


def _processes_naming(text: str) -> list[int]:
    """Pids of the processes whose command line contains `text`."""
    pids = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if text in cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace"):
                pids.append(int(cmdline.parent.name))
        except OSError:  # the process ended while we looked
            continue
    return pids


@pytest.mark.whole_machine
def test_a_terminated_demo_stops_the_fleet_it_started(tmp_path: Path) -> None:
    """SIGTERM (a service stop, `timeout`) ends the demo as Ctrl-C does: its fleet is stopped. Before,
    Python's default ended the demo at once and left the fleet's `up` and agents running (in a session of
    their own)."""
    env = {**os.environ, CONFIG_DIR_ENV: str(tmp_path / "config")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "spirob_fleet.cli", "demo", "missions/octopus_grasp.yaml",
         "--runs-dir", str(tmp_path / "runs")],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    endpoint = None
    try:
        for line in proc.stdout:
            if line.startswith("starting the simulated fleet"):
                endpoint = line.split(" on ")[1].split(";")[0]
            if line.startswith("fleet up in"):
                break
        assert endpoint and _processes_naming(endpoint), "the demo's fleet did not start"
        proc.terminate()
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, proc.stderr.read()[-2000:]
    assert "terminated" in proc.stderr.read()
    assert _processes_naming(endpoint) == []  # `up` and every agent it started are gone
