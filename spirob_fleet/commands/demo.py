"""`spirob-fleet demo`: the simulated fleet, three missions, a summary and how to look at the runs."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from spirob_fleet.errors import ConfigError

DEFAULT_MISSIONS = (
    "missions/octopus_grasp.yaml",
    "missions/drone_hover_grasp.yaml",
    "missions/array_pick_demo.yaml",
)
SLOW_DEVICES = ("array_gripper",)
"""Devices whose MuJoCo model runs slower than real time on a 2-core machine (the 6-arm gripper: 0.5–0.9×).
The demo leaves them out of the live fleet and runs their missions in-process on simulated time."""
FLEET_NICE = 5
"""The simulated fleet runs this much below the mission client on the same machine: when the CPU is
short the simulations lag (their agents report it and excuse it from the watchdogs), while a starved
client misses its keep-alives and the arms' watchdogs rightly stop them mid-mission."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add `demo` to the CLI."""
    p = sub.add_parser(
        "demo",
        help="run the octopus, drone and array-gripper missions on the simulated fleet",
        description="Runs the octopus grasp with the 2-cable arm and the drone hover-and-grasp mission, "
        "each on a simulated fleet of its own devices (`spirob-fleet up --only …`), then an array pick cycle "
        "in-process on simulated time; prints a summary and says how to open the runs in rerun.",
    )
    p.add_argument("missions", nargs="*", type=Path, help="mission files (default: the three demo missions)")
    p.add_argument("--devices", type=Path, default=Path("devices"))
    p.add_argument("--runs-dir", type=Path, default=Path("runs"))
    p.add_argument("--startup-timeout-s", type=float, default=180.0)
    p.add_argument(
        "--live-all",
        action="store_true",
        help="also run the slow devices (" + ", ".join(SLOW_DEVICES) + ") as live agents",
    )
    p.set_defaults(func=run)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen, timeout_s: float = 20.0) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _lower_priority() -> None:
    """In the fleet's child process (a session of its own): FLEET_NICE below this one. Linux schedules
    each session as one group when autogroup is on, and then only the group's own nice counts."""
    os.nice(FLEET_NICE)
    with contextlib.suppress(OSError):  # no autogroup here: then the plain nice is the one that counts
        Path("/proc/self/autogroup").write_text(str(FLEET_NICE))


def _highlights(result: Any) -> list[str]:
    """The measured values a person wants to see first, from a mission's records."""
    lines = []
    for record in result.records():
        m = record.measured
        if "success_rate" in m:
            rates = ", ".join(f"{k} {v:.0%}" for k, v in m["success_rate"].items())
            lines.append(f"{record.name}: {m.get('cycles')} cycles, success {rates}")
        for key in ("grasp_held", "held", "lifted_m", "contact_current_a", "max_error_m"):
            if key == "max_error_m" and not m.get("samples"):
                continue  # a hold that only waited to get there measured no error
            if key in m and not isinstance(m[key], dict | list):
                value = m[key]
                shown = f"{value:.3g}" if isinstance(value, float) else str(value)
                lines.append(f"{record.path} {record.name}: {key} = {shown}")
    return lines[:8]


def _connect(endpoint: str, up: subprocess.Popen, log_path: Path, deadline: float) -> Any:
    """A FleetClient once the fleet's router answers (it takes a moment to start)."""
    from spirob_fleet.errors import SpirobError
    from spirob_fleet.fleet.client import FleetClient
    from spirob_fleet.fleet.credentials import OPERATOR_USER, user_file
    from spirob_fleet.fleet.network import FleetNetwork

    operator = str(user_file("default", OPERATOR_USER))  # `up` makes it on its first run
    while True:
        if up.poll() is not None:
            raise ConfigError(
                f"the fleet stopped at start (exit code {up.returncode})", hint=f"see {log_path}"
            )
        try:
            return FleetClient.connect(FleetNetwork(connect=(endpoint,), credentials=operator))
        except SpirobError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.3)


@contextlib.contextmanager
def _live_fleet(chosen: list[tuple[Path, Any]], args: argparse.Namespace, log_name: str) -> Any:
    """`spirob-fleet up` of these device files (FLEET_NICE below this process), a client once every
    agent answers, and the fleet stopped on the way out."""
    from spirob_fleet.device_config import DeviceKind

    agents = [c.name for _, c in chosen if c.kind is not DeviceKind.DRONE]
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    log_path = args.runs_dir / log_name
    t0 = time.monotonic()
    print(f"starting the simulated fleet ({len(chosen)} devices) on {endpoint}; its log: {log_path}")
    with open(log_path, "w") as log:
        up = subprocess.Popen(
            [sys.executable, "-m", "spirob_fleet.cli", "up", "--only", *(str(p) for p, _ in chosen),
             "--listen", endpoint, "--runs-dir", str(args.runs_dir)],
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=_lower_priority,
        )
    try:
        with _connect(endpoint, up, log_path, time.monotonic() + args.startup_timeout_s) as client:
            client.wait_for_devices(agents, timeout_s=args.startup_timeout_s)
            print(f"fleet up in {time.monotonic() - t0:.1f} s: {', '.join(client.devices())}")
            yield client
    finally:
        _stop(up)


def _run_local(spec: Any, devices_dir: Path, runs_dir: Path, observers: list[Any], source: str) -> Any:
    """A mission on an in-process fleet of its devices, in a run folder with its step recording."""
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.observers import RecorderObserver
    from spirob_fleet.recording.mission_recorder import MissionRecorder
    from spirob_fleet.recording.runs import Run

    files = [p for p in sorted(devices_dir.glob("*.yaml")) if load_device_file(p).name in spec.devices()]
    run = Run.create(runs_dir, wall_s=time.time(), mission=spec.name, devices=tuple(spec.devices()))
    recorder = MissionRecorder(run.dir, run.manifest.recording_id, spec.name)
    outcome = "failure"
    try:
        with LocalFleet.from_files(files) as fleet:
            engine = MissionEngine(
                spec,
                fleet,
                run_dir=run.dir,
                source=source,
                observers=[*observers, RecorderObserver(recorder)],
            )
            result = engine.run()
            outcome = result.outcome
            return result
    finally:
        recorder.close()
        run.finish(outcome, time.time())


def run(args: argparse.Namespace) -> int:
    """Run the demo; exit code 0 when every mission succeeded."""
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.mission.live import run_mission_live
    from spirob_fleet.mission.observers import ProgressPrinter
    from spirob_fleet.mission.spec import load_mission

    missions = list(args.missions) or [Path(m) for m in DEFAULT_MISSIONS]
    specs = [(path, load_mission(path)) for path in missions]  # bad files fail before anything starts
    paths = sorted(args.devices.glob("*.yaml"))
    if not paths:
        raise ConfigError(f"no device files in {args.devices}", hint="run from the repository root")
    slow = set() if args.live_all else set(SLOW_DEVICES)
    live = [(p, spec) for p, spec in specs if not slow & set(spec.devices())]
    local = [(p, spec) for p, spec in specs if slow & set(spec.devices())]
    loaded = [(p, load_device_file(p)) for p in paths]
    args.runs_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    results = []
    for path, spec in live:
        # a fleet of this mission's devices alone: on a 2-core machine each idle simulation costs
        # 10-60 % of a core, and the drone arm's, slower than real time, fell further behind beside the
        # idle planar arm's (issue #14: ~0.4x real time in the demo, ~0.65x alone)
        chosen = [(p, c) for p, c in loaded if c.name in spec.devices()]
        with _live_fleet(chosen, args, f"demo-fleet-{spec.name}.log") as client:
            print(f"\n=== mission {spec.name} ({path}, live fleet)")
            result = run_mission_live(
                spec,
                client,
                runs_dir=args.runs_dir,
                devices_dir=args.devices,
                observers=[ProgressPrinter(leaves_only=True)],
                preflight_timeout_s=30.0,
                source=str(path),
            )
            results.append((path, result))
    for path, spec in local:  # after the live fleets have stopped: the whole machine for the slow model
        print(f"\n=== mission {spec.name} ({path}, in-process on simulated time)")
        observers = [ProgressPrinter(leaves_only=True)]
        results.append((path, _run_local(spec, args.devices, args.runs_dir, observers, str(path))))
    print(f"\n=== summary ({time.monotonic() - t0:.1f} s in all)")
    for _, result in results:
        run_id = result.result_file.parent.name if result.result_file else "-"
        print(
            f"{result.outcome.upper():8} {result.mission:22} {result.duration_s:6.1f} s  run {run_id}"
            + (f"  ({result.reason})" if result.reason else "")
        )
        for line in _highlights(result):
            print(f"         {line}")
    ids = [r.result_file.parent.name for _, r in results if r.result_file]
    if ids:
        print("\nlook at the runs:")
        print(f"  spirob-fleet logs show {ids[0]} --runs-dir {args.runs_dir}      # per device and per step")
        print(f"  spirob-fleet logs view {ids[0]} --runs-dir {args.runs_dir}      # the rerun viewer")
        print(f"  spirob-fleet logs merge {' '.join(ids)} --runs-dir {args.runs_dir} --out demo.rrd")
    return 0 if results and all(r.outcome == "success" for _, r in results) else 1
