"""`MissionEngine`: run a `MissionSpec` against a fleet, tick by tick, and write its result file.

Before starting it checks that every device the mission names is alive and not in fault, and places
the mission's scene in simulated devices. While running it reports each step's start and end to its
observers; it can be paused, resumed and aborted from another thread (the CLI does it over Zenoh).
On abort, failure or a lost device it puts every device it drove into its safe state. The result file
(`mission_result.json` in the run folder) is rewritten after every step, so a crash loses nothing
already decided.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.basic import place_object
from spirob_fleet.mission.behaviour import Guard, Status
from spirob_fleet.mission.build import build_guard, check_buildable
from spirob_fleet.mission.context import MissionContext, MissionError, Observer
from spirob_fleet.mission.port import FleetPort
from spirob_fleet.mission.record import StepRecord, write_json_atomic
from spirob_fleet.mission.spec import MissionSpec, SequenceStep

RESULT_FILE = "mission_result.json"


@dataclass
class MissionResult:
    """The outcome of one run."""

    mission: str
    outcome: str  # success, failure, aborted
    reason: str
    duration_s: float
    root: StepRecord
    result_file: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "mission": self.mission,
            "outcome": self.outcome,
            "reason": self.reason,
            "duration_s": self.duration_s,
            **self.extra,
            "steps": [c.to_dict() for c in self.root.children],
        }

    def records(self, step_type: str | None = None) -> list[StepRecord]:
        """Every step record (of one type, if given)."""
        return [r for r in self.root.walk() if step_type is None or r.type == step_type]


class MissionEngine:
    """Runs one mission on one fleet."""

    def __init__(
        self,
        spec: MissionSpec,
        fleet: FleetPort,
        *,
        run_dir: Path | None = None,
        observers: list[Observer] | None = None,
        tick_s: float = 0.01,
        preflight_timeout_s: float = 10.0,
        calibration: Any = None,
        drones: dict[str, Any] | None = None,
        source: str | None = None,
    ) -> None:
        self.spec = spec
        self.fleet = fleet
        self.run_dir = run_dir
        self.tick_s = tick_s
        self.preflight_timeout_s = preflight_timeout_s
        self.source = source
        self.ctx = MissionContext(fleet=fleet, observers=list(observers or []), drones=dict(drones or {}),
                                  waypoints=dict(spec.waypoints))
        if calibration is not None:
            self.ctx.calibration = calibration
        self._lock = threading.Lock()
        self._abort_reason: str | None = None
        self._paused = False
        self._pause_started_s: float | None = None
        self._lost: list[str] = []
        self.started_wall_s = 0.0
        self.root = StepRecord(path="", type="mission", name=spec.name)
        fleet.on_device_lost(self._on_lost)

    # --- control (thread-safe) --------------------------------------------------------------------
    def abort(self, reason: str = "aborted by the user") -> None:
        with self._lock:
            self._abort_reason = self._abort_reason or reason

    def pause(self) -> None:
        with self._lock:
            self._paused = True

    def resume(self) -> None:
        with self._lock:
            self._paused = False

    @property
    def state(self) -> str:
        with self._lock:
            if self._abort_reason:
                return "aborting"
            return "paused" if self._paused else "running"

    def _on_lost(self, device: str) -> None:
        with self._lock:
            self._lost.append(device)

    # --- running ----------------------------------------------------------------------------------
    def preflight(self) -> None:
        """Every device named is alive, reports telemetry and is not in fault; every step can run."""
        check_buildable(self.spec.steps)
        needed = [d for d in self.spec.devices() if d not in self.ctx.drones]
        deadline = time.monotonic() + self.preflight_timeout_s
        while True:
            missing = [d for d in needed if d not in self.fleet.devices()]
            if not missing:
                break
            if time.monotonic() > deadline:
                raise MissionError(
                    f"mission {self.spec.name!r} needs {', '.join(missing)}, not alive in the fleet "
                    f"(alive: {', '.join(self.fleet.devices()) or 'none'})",
                    hint="start the fleet first: `spirob-fleet up`",
                )
            time.sleep(0.05)
        for device in needed:
            state = self._state_when_ready(device, deadline)
            if getattr(state, "fault", None):
                raise MissionError(
                    f"{device} is in fault: {state.fault}", hint=f"`spirob-fleet cmd {device} reset`"
                )

    def _state_when_ready(self, device: str, deadline: float) -> Any:
        while True:
            try:
                return self.fleet.state(device)
            except SpirobError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def _place_scene(self) -> None:
        for device, objects in self.spec.scene.items():
            if not self.fleet.is_simulated(device):
                self.ctx.progress(f"{device} is not simulated: its scene is ignored")
                continue
            for spec in objects:
                place_object(self.ctx, device, spec)

    def run(self) -> MissionResult:
        """Run the mission to its end; always makes the driven devices safe if it did not succeed.

        A mission that cannot start (preflight) writes its result file and raises MissionError.
        """
        from spirob_fleet.mission.composite import SequenceBehaviour

        self.started_wall_s = time.time()
        start_s = self.fleet.now_s()
        root_step = SequenceStep(name=self.spec.name, steps=self.spec.steps)
        guard = Guard(root_step, self.root, lambda: SequenceBehaviour(root_step, self.root, build_guard))
        self.ctx.observers.append(_PartialWriter(self))
        outcome, reason, cannot_start = "failure", "", None
        try:
            self.preflight()
            self._place_scene()
            status = self._loop(guard)
            if self._abort_reason:
                outcome, reason = "aborted", self._abort_reason
            elif status is Status.SUCCESS:
                outcome = "success"
            else:
                reason = _first_failure(self.root) or "a step failed"
        except MissionError as exc:
            reason, cannot_start = exc.message, exc
        finally:
            if outcome != "success":
                guard.interrupt(self.ctx, "aborted")
                self._make_safe()
                self._make_drones_safe(self.spec.on_abort if outcome == "aborted" else self.spec.on_failure)
            self.fleet.release(*self.ctx.driven)
            result = MissionResult(
                mission=self.spec.name,
                outcome=outcome,
                reason=reason,
                duration_s=self.fleet.now_s() - start_s,
                root=self.root,
                extra=self._header(),
            )
            self._write(result)
        if cannot_start is not None:
            raise cannot_start
        return result

    def _loop(self, guard: Guard) -> Status:
        next_tick = time.monotonic()
        while True:
            with self._lock:
                lost = [d for d in self._lost if d in self.spec.devices()]
                paused, abort = self._paused, self._abort_reason
            if lost:
                self.abort(f"device {', '.join(lost)} lost (its agent stopped answering)")
                return Status.FAILURE
            if abort:
                return Status.FAILURE
            if paused:
                self._hold_while_paused(guard)
                continue
            status = guard.tick(self.ctx)
            if status is not Status.RUNNING:
                return status
            if getattr(self.fleet, "realtime", True):
                next_tick += self.tick_s
                self.fleet.sleep(max(0.0, next_tick - time.monotonic()))
            else:
                self.fleet.sleep(self.tick_s)

    def _hold_while_paused(self, guard: Any) -> None:
        self.ctx.progress("paused: devices hold; `mission resume` to go on")
        pause_start = self.fleet.now_s()
        for device in self.ctx.driven:
            try:
                self.fleet.safe(device, "hold")
            except SpirobError as exc:
                self.ctx.progress(f"{device}: hold refused: {exc.message}")
        for name, link in self.ctx.drones.items():  # a go-to in flight is cancelled; resume restarts it
            try:
                link.hold_here()
            except SpirobError as exc:
                self.ctx.progress(f"drone {name}: hold refused: {exc.message}")
        while True:
            with self._lock:
                if not self._paused or self._abort_reason or self._lost:
                    break
            self.fleet.sleep(0.05)
        self.ctx.paused_total_s += self.fleet.now_s() - pause_start
        self.ctx.progress("resumed")
        _resume(guard, self.ctx)

    def _make_safe(self) -> None:
        for device in sorted(self.ctx.driven):
            if device in self._lost or device in self.ctx.drones:
                continue
            try:
                self.fleet.safe(device)
                self.root.measured.setdefault("made_safe", []).append(device)
            except SpirobError as exc:
                self.root.measured.setdefault("safe_failed", {})[device] = exc.message

    def _make_drones_safe(self, action: str) -> None:
        """Every armed drone of the mission: cancel what is in flight, then the mission's action (hold
        where it is, land, or RTL), without waiting for it to land (run_mission_live waits)."""
        for name, link in sorted(self.ctx.drones.items()):
            try:
                if not link.state().armed:
                    continue
                if action == "hold":
                    link.hold_here()
                else:
                    link.cancel()
                    link.set_mode(action)
                self.root.measured.setdefault("drones_made_safe", {})[name] = action
            except SpirobError as exc:
                self.root.measured.setdefault("safe_failed", {})[name] = exc.message

    def _header(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "started_wall_s": self.started_wall_s,
            "devices": self.spec.devices(),
            "lost_devices": list(self._lost),
            "made_safe": self.root.measured.get("made_safe", []),
            "drones_made_safe": self.root.measured.get("drones_made_safe", {}),
        }

    def _write(self, result: MissionResult) -> None:
        if self.run_dir is None:
            return
        result.result_file = self.run_dir / RESULT_FILE
        write_json_atomic(result.result_file, result.to_dict())

    def write_partial(self) -> None:
        """Rewrite the result file with what is decided so far (called after each step)."""
        if self.run_dir is None:
            return
        partial = MissionResult(
            self.spec.name, "running", "", self.fleet.now_s(), self.root, extra=self._header()
        )
        write_json_atomic(self.run_dir / RESULT_FILE, partial.to_dict())


class _PartialWriter:
    """Rewrites the result file after every step, so a crash loses nothing already decided."""

    def __init__(self, engine: MissionEngine) -> None:
        self.engine = engine

    def step_started(self, record: StepRecord) -> None:
        pass

    def step_finished(self, record: StepRecord) -> None:
        self.engine.write_partial()

    def message(self, text: str) -> None:
        pass


def _first_failure(root: StepRecord) -> str:
    """The deepest failed step's name and message, to say why a mission failed."""
    failed = [r for r in root.walk() if r.status in ("failure", "timeout") and not r.measured.get("skipped")]
    if not failed:
        return ""
    deepest = failed[-1]
    return f"{deepest.path} {deepest.name}: {deepest.status}: {deepest.message}".strip()


def _resume(guard: Any, ctx: MissionContext) -> None:
    """Re-issue the commands of every running leaf (they were replaced by a hold while paused)."""
    inner = getattr(guard, "inner", None)
    if inner is None:
        return
    for child in getattr(inner, "children", None) or getattr(inner, "current", None) or []:
        _resume(child, ctx)
    resume = getattr(inner, "resume", None)
    if resume is not None:
        resume(ctx)
