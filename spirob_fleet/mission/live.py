"""Run a mission on the live fleet: run folder, rerun recordings of every process, drones, control.

This is what `spirob-fleet mission run` and `spirob-fleet demo` do around the engine: make the run
folder (`runs/<run_id>/` with its manifest and one recording id), record the mission's steps, tell
every agent the mission names to record into the same run, drive the mission's drones through their
agents (`RemoteDrone`: the drone agent is the one holder of each vehicle's MAVLink link; this process
opens none), log their pose, serve pause/resume/abort, and close all of it whatever happens.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from spirob_fleet.device_config import DeviceKind, load_device_file
from spirob_fleet.errors import SpirobError
from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.mission.control import MissionControlServer
from spirob_fleet.mission.engine import MissionEngine, MissionResult
from spirob_fleet.mission.observers import RecorderObserver
from spirob_fleet.mission.port import LiveFleet
from spirob_fleet.mission.spec import MissionSpec

DRONE_LOG_HZ = 10.0
RTL_AFTER_FAILURE_S = 240.0
"""A mission that did not succeed and whose `on_abort` / `on_failure` lands its drones or sends them
home waits this long for them to disarm."""

AGENT_SILENCE_S = 5.0
"""...but not for a drone whose agent has published nothing for this long (its agent or the fleet
is down: no landing could be seen; the agent publishes its state at 20 Hz)."""


def drone_files(devices_dir: Path, names: list[str]) -> dict[str, Path]:
    """The device files of the drones among `names` in a devices folder."""
    found = {}
    for path in sorted(Path(devices_dir).glob("*.yaml")):
        config = load_device_file(path)
        if config.kind is DeviceKind.DRONE and config.name in names:
            found[config.name] = path
    return found


class _DroneLogger:
    """Samples each drone's state (as its agent publishes it) and logs it (trajectory, attitude, mode)
    until closed."""

    def __init__(self, links: dict[str, Any], recorders: dict[str, Any]) -> None:
        self.links, self.recorders = links, recorders
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="drone-log", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        from spirob_fleet.drone.pose import has_position, pose_message

        while not self._stop.wait(1.0 / DRONE_LOG_HZ):
            for name, link in self.links.items():
                state = link.state()
                if not has_position(state):
                    continue
                msg = pose_message(state)
                w, x, y, z = msg["quat_wxyz"]
                now = time.time()
                with contextlib.suppress(SpirobError, ValueError):
                    self.recorders[name].pose(tuple(msg["position_m"]), (x, y, z, w), now)
                    self.recorders[name].status(state.mode, state.armed, now)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        for recorder in self.recorders.values():
            recorder.close()


def run_mission_live(
    spec: MissionSpec,
    client: Any,
    *,
    runs_dir: Path,
    devices_dir: Path = Path("devices"),
    observers: list[Any] | None = None,
    preflight_timeout_s: float = 10.0,
    source: str | None = None,
    calibration: Any = None,
) -> MissionResult:
    """Run `spec` on the fleet `client` sees; returns the result (its file is in the run folder)."""
    from spirob_fleet.recording.drone_recorder import DroneRecorder
    from spirob_fleet.recording.mission_recorder import MissionRecorder
    from spirob_fleet.recording.runs import Run

    observers = list(observers or [])
    drones = drone_files(devices_dir, spec.devices())
    run = Run.create(runs_dir, wall_s=time.time(), mission=spec.name, devices=tuple(spec.devices()))
    recording_id = run.manifest.recording_id
    links: dict[str, Any] = {}
    recorders: dict[str, Any] = {}
    mission_recorder = MissionRecorder(run.dir, recording_id, spec.name)
    observers.append(RecorderObserver(mission_recorder))
    recording: list[str] = []
    engine: MissionEngine | None = None
    control = drone_log = None
    outcome = "failure"
    try:
        for name in drones:
            recorders[name] = DroneRecorder(run.dir, recording_id, name)
        _ready_drones(client, drones, links, preflight_timeout_s)
        drone_log = _DroneLogger(links, recorders) if links else None
        engine = MissionEngine(
            spec,
            LiveFleet(client),
            run_dir=run.dir,
            observers=observers,
            drones=links,
            preflight_timeout_s=preflight_timeout_s,
            source=source,
        )
        for name, link in links.items():
            link.on_link_lost(
                lambda lost, name=name: engine.abort(f"drone {name}: MAVLink link lost ({lost})")
            )
        agents = [d for d in spec.devices() if d not in links]  # the drone agents do not record
        _catch_up(client, agents)
        recording = _start_recordings(client, agents, run.dir, recording_id)
        control = MissionControlServer(_session_of(client), FleetKeys(client.keys.fleet), engine)
        result = engine.run()
        outcome = result.outcome
        return result
    finally:
        if outcome != "success" and spec_action(spec, outcome) != "hold":
            _wait_landed(links)
        if control is not None:
            control.close()
        _stop_recordings(client, recording)
        if drone_log is not None:
            drone_log.close()
        for link in links.values():
            link.close()
        mission_recorder.close()
        run.finish(outcome, time.time())


def _catch_up(client: Any, devices: list[str]) -> None:
    """A simulation still lagging from before (it replays its mount's path later) starts this
    mission from now: its backlog is dropped (`catch_up`; devices without it are left alone)."""
    for device in devices:
        try:
            dropped = client.command(device, "catch_up").get("dropped_lag_s", 0.0)
        except SpirobError:
            continue
        if dropped and dropped > 0.5:
            print(f"note: {device}'s simulation was {dropped:.1f} s behind; it starts from now",
                  file=sys.stderr)


def spec_action(spec: MissionSpec, outcome: str) -> str:
    """The drones' action for a mission that ended with `outcome` (its `on_abort` or `on_failure`)."""
    return spec.on_abort if outcome == "aborted" else spec.on_failure


def _wait_landed(links: dict[str, Any]) -> None:
    """The engine sent the drones to land or RTL: wait until they are disarmed, so that the next run
    finds them on the ground (a drone left hovering refuses the next take-off)."""
    for name, link in links.items():
        try:
            if link.wait_for(lambda s: not s.armed, RTL_AFTER_FAILURE_S,
                             max_silence_s=AGENT_SILENCE_S) is None:
                print(f"warning: {name} still armed {RTL_AFTER_FAILURE_S:g} s after the mission",
                      file=sys.stderr)
        except SpirobError as exc:
            print(f"warning: {name}: {exc.message}", file=sys.stderr)


def _ready_drones(client: Any, names: Iterable[str], links: dict[str, Any], timeout_s: float) -> None:
    """A RemoteDrone per name, put in `links` as it is made (the caller closes them), each waited on
    until its agent's first state came (DroneTimeout naming the drone otherwise)."""
    from spirob_fleet.drone.remote import RemoteDrone

    for name in names:
        links[name] = RemoteDrone(client, _session_of(client), name)
    for link in links.values():
        link.wait_ready(timeout_s)


def preflight_live(spec: MissionSpec, client: Any, *, devices_dir: Path, timeout_s: float) -> None:
    """A run's preflight without the run (`mission run --dry-run`): every device alive and out of
    fault, every step buildable, and each of the mission's drones answering through its agent."""
    links: dict[str, Any] = {}
    try:
        _ready_drones(client, drone_files(devices_dir, spec.devices()), links, timeout_s)
        MissionEngine(spec, LiveFleet(client), drones=links, preflight_timeout_s=timeout_s).preflight()
    finally:
        for link in links.values():
            link.close()


def _session_of(client: Any) -> Any:
    """The Zenoh session under a FleetClient."""
    return getattr(client, "session", None) or client._session


def _start_recordings(client: Any, devices: list[str], run_dir: Path, recording_id: str) -> list[str]:
    started = []
    for device in devices:
        try:
            client.command(device, "record", run_dir=str(run_dir.resolve()), recording_id=recording_id)
            started.append(device)
        except SpirobError as exc:  # a device that cannot record still runs the mission
            print(f"note: {device} does not record this run: {exc.message}", file=sys.stderr)
    return started


def _stop_recordings(client: Any, devices: list[str]) -> None:
    for device in devices:
        try:
            client.command(device, "record_stop")
        except SpirobError as exc:
            print(f"note: {device} did not close its recording: {exc.message}", file=sys.stderr)
