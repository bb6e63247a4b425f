"""How fast a mission ends when one of its device agents is killed (issue goal: under a second).

Run: `.venv/bin/python benchmarks/mission_abort.py [--trials N]`. Each trial starts a loopback router
and two agents in their own processes (planar_arm on the ideal backend, rigid_arm on mount_sim), runs a
live mission that drives both and then waits 30 s, SIGKILLs rigid_arm as the wait starts, and times
  - kill → the mission's run returns (aborted, result file written, other devices made safe),
  - kill → planar_arm's telemetry shows its safe state (hold: every cable in position mode).
Writes benchmarks/results/mission_abort.json and prints the percentiles.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT))

from fleet_latency import free_port, percentile, stop  # noqa: E402

from spirob_fleet.fleet.client import FleetClient  # noqa: E402
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session  # noqa: E402
from spirob_fleet.mission.live import run_mission_live  # noqa: E402
from spirob_fleet.mission.observers import ProgressPrinter  # noqa: E402
from spirob_fleet.mission.spec import MissionSpec  # noqa: E402
from spirob_fleet.provenance import write_result  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results" / "mission_abort.json"
DEVICES = ROOT / "devices"
MISSION = {
    "name": "abort_on_agent_loss",
    "steps": [
        {"type": "activate", "devices": ["planar_arm", "rigid_arm"]},
        {"type": "cables", "device": "planar_arm",
         "set": [{"cable": "left", "mode": "speed", "setpoint": "-1 cm/s"}]},
        {"type": "wait", "duration_s": 30},
        {"type": "move_mount", "device": "rigid_arm", "position_m": [0.3, 0.0, 0.4]},
    ],
}
SAFE_POLL_S = 0.002


def _agent(endpoint: str, name: str, backend: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "spirob_fleet.cli", "agent", str(DEVICES / f"{name}.yaml"),
           "--backend", backend, "--connect", endpoint, "--insecure"]  # its embedded router is open
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _is_held(client: FleetClient) -> bool:
    state = client.state("planar_arm")
    return all(m.value == "position" for m in state.modes)


def one_trial(runs_dir: Path) -> dict[str, Any]:
    """One kill mid-mission: the two latencies and what the result file said."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_session(FleetNetwork(mode=ZenohMode.ROUTER, listen=(endpoint,), connect=()))
    procs = {"planar_arm": _agent(endpoint, "planar_arm", "ideal"),
             "rigid_arm": _agent(endpoint, "rigid_arm", "mount_sim")}
    killed_at: list[float] = []

    class KillWhenWaiting(ProgressPrinter):
        def step_started(self, record: Any) -> None:
            if record.type == "wait":
                procs["rigid_arm"].send_signal(signal.SIGKILL)
                killed_at.append(time.monotonic())

    try:
        with FleetClient.connect(FleetNetwork(connect=(endpoint,))) as client:
            client.wait_for_devices(list(procs), timeout_s=60)
            result = run_mission_live(MissionSpec.model_validate(MISSION), client, runs_dir=runs_dir,
                                      devices_dir=DEVICES, observers=[KillWhenWaiting(io.StringIO())])
            ended_at = time.monotonic()
            deadline = ended_at + 5.0
            while not _is_held(client) and time.monotonic() < deadline:
                time.sleep(SAFE_POLL_S)
            held_at = time.monotonic() if _is_held(client) else None
            saved = json.loads(result.result_file.read_text()) if result.result_file else {}
    finally:
        stop(list(procs.values()))
        router.close()
    if not killed_at:  # the mission ended before its wait step: say why instead of timing nothing
        return {"outcome": result.outcome, "reason": result.reason, "lost_devices": None, "made_safe": None,
                "kill_to_end_s": None, "kill_to_safe_seen_s": None}
    return {
        "outcome": result.outcome,
        "lost_devices": saved.get("lost_devices"),
        "made_safe": saved.get("made_safe"),
        "kill_to_end_s": ended_at - killed_at[0],
        "kill_to_safe_seen_s": None if held_at is None else held_at - killed_at[0],
    }


def _summary(values_s: list[float]) -> dict[str, float]:
    ms = [v * 1e3 for v in values_s]
    return {"n": len(ms), "p50_ms": round(statistics.median(ms), 1), "p90_ms": round(percentile(ms, 0.9), 1),
            "max_ms": round(max(ms), 1)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10, help="kills to time (default 10)")
    args = parser.parse_args()
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    trials = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.trials):
            trial = one_trial(Path(tmp))
            trials.append(trial)
            if trial["kill_to_end_s"] is None:
                said = f"ended before the kill: {trial['reason']}"
            else:
                said = f"ended {trial['kill_to_end_s'] * 1e3:.0f} ms after the kill"
            print(f"  … trial {i + 1}/{args.trials}: {trial['outcome']}, {said}", file=sys.stderr, flush=True)
    clean = [t for t in trials if t["outcome"] == "aborted" and t["lost_devices"] == ["rigid_arm"]
             and t["made_safe"] == ["planar_arm"]]
    ended = [t["kill_to_end_s"] for t in trials if t["kill_to_end_s"] is not None]
    safe_seen = [t["kill_to_safe_seen_s"] for t in trials if t["kill_to_safe_seen_s"] is not None]
    results = {
        "benchmark": "mission_abort",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_avg_at_end": os.getloadavg()},
        "trials": len(trials),
        "clean_aborts": len(clean),
        "killed_mid_mission": len(ended),
        "kill_to_mission_end": _summary(ended) if ended else None,
        "kill_to_safe_state_seen": _summary(safe_seen) if safe_seen else None,
        "goal_s": 1.0,
        "goal_met_all_trials": bool(ended) and len(ended) == len(trials) and max(ended) < 1.0,
        "per_trial": trials,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    write_result(RESULTS, results, indent=2)
    print(f"{len(clean)}/{len(trials)} clean aborts (mission aborted, rigid_arm lost, planar_arm made safe)")
    print(f"kill → mission end:        {results['kill_to_mission_end']}")
    print(f"kill → safe state in telemetry: {results['kill_to_safe_state_seen']}")
    verdict = "met" if results["goal_met_all_trials"] else "NOT met"
    print(f"goal (< 1 s every trial): {verdict}; wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
