"""`DeviceAgent`: one backend on one Zenoh session.

It publishes telemetry on `…/state` at the device's rate (payloads in `fleet/codec.py`), serves
commands on `…/cmd` (answered with an ack or a typed error, see `fleet/ops.py`), publishes events on
`…/event` (see `fleet/events.py`), holds a liveliness token on `…/alive`, runs the driving client's
watchdog and obeys the fleet's emergency stop (any put on `spirob/<fleet>/estop`, JSON
`{"reason": str, "wall_s": float}`: safe state, inactive, reported as fault until a `reset`). A pose
mount also publishes `…/pose` (`{"frame": "enu", "position_m", "quat_wxyz", "stamp_s"}`, optional
`velocity_m_s`); a device with a `mount` whose backend has `set_mount_pose` follows that mount's
`…/pose` (poses are handed to the backend at the next tick; a lagging simulation replays them on its
own clock). The backend is touched under
one lock: by the telemetry loop and by the command callbacks.

A simulation slower than real time (a backend with `max_slice_s`, see backends/sim.py) is stepped
in slices of at most SIM_SLICE_S, the lock released between them: it lags behind the device clock
and catches up later, and meanwhile commands are served and telemetry keeps flowing (stamped with
the simulation's clock). Its lag is reported with `sim_lag` / `sim_caught_up` events and in the
`keepalive` and `state` replies. The watchdog judges the client's silence only over the time the
agent could hear it: time the lock was held (by its tick or by a slow command: a Zenoh callback
waiting for it, a keep-alive among them, was not heard meanwhile), or its loop was not scheduled,
is excused.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import logging
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from spirob_fleet.cable.models import GroupState, Lifecycle
from spirob_fleet.device_config import DeviceConfig
from spirob_fleet.errors import ConfigError
from spirob_fleet.fleet import codec
from spirob_fleet.fleet.events import Event, EventDetector
from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.fleet.lease import Lease
from spirob_fleet.fleet.network import undeclare_all
from spirob_fleet.fleet.ops import OpHandler
from spirob_fleet.fleet.requests import MAX_TEXT_BYTES, MountPose, cap_text
from spirob_fleet.fleet.stamp_map import StampMap
from spirob_fleet.fleet.watchdog import Watchdog

log = logging.getLogger(__name__)

RecorderFactory = Callable[[str, str, Any], Any]
"""recorder_factory(run_dir, recording_id, group_info) → object with .state(), .event(), .close()."""

MAX_TELEMETRY_HZ = 1000.0
TWIN_CHECK_S = 1.0
"""At start, how long to ask the fleet whether an agent of the same name is already alive."""
COMMAND_YIELD_S = 0.02
"""A slow backend (a loaded simulation) pauses its loop this long at most to let a command in."""
SLEEP_SPIN_S = 0.05
"""Up to this, the loop waits with time.sleep (precise, and half the CPU a wake of the stop event's
Condition costs on a loaded machine: ~0.6 % against ~1.1 % of a core at 100 Hz); above it, with the
stop event (so `close()` never waits longer than this for a slow loop)."""
SIM_SLICE_S = 0.01
"""Simulated time a lagging simulation steps per tick, under the lock (10 motor ticks) …"""
SIM_SLICE_BUDGET_S = 0.01
"""… in at most this much wall time (beyond it the slice ends early, after at least one motor tick)."""
SIM_MAX_LAG_S = 600.0
"""How far a lagging simulation may fall behind before its clock skips ahead: it replays its mount's
path faithfully, later, and missions wait for it (mission/device_sync.py). A skip teleports the mount
(whatever the arm holds is shaken loose), so the cap is set by the longest mission, not by patience:
live on this 2-core host drone_arm's simulation runs at ~0.4-0.65x real time: a hover-and-grasp that
held at its first whip was 47 s behind when its climb ended (check_lifted then waited 73 s for it),
and the next run, whipping more often, reached the old 120 s cap and skipped (issue #14). The mount's
path keeps what is not replayed yet: at 30 poses a second, 18 000 poses (a few MB) at the cap."""
LAG_REPORT_S = 0.25
"""A `sim_lag` event when the simulation falls this far behind the device clock …"""
LAG_CLEARED_S = 0.05
"""… and `sim_caught_up` once it is back within this."""
LATE_WAKE_S = 0.02
"""The loop waking this much later than it asked for counts as the agent not being scheduled."""
ESTOP_PARSE_BYTES = 4 * 1024 * 1024
"""An e-stop payload up to this size is parsed for its reason; a larger one stops as well, its reason
taken from its first bytes."""


class DeviceAgent:
    """Serve one device on the fleet's Zenoh network until `close()`.

    The agent owns `backend` (it closes it); the caller owns `session` (it closes it after the agent).
    """

    def __init__(
        self,
        config: DeviceConfig,
        backend: Any,
        session: Any,
        *,
        keys: FleetKeys | None = None,
        clock: Callable[[], float] = time.monotonic,
        wall_clock: Callable[[], float] = time.time,
        recorder_factory: RecorderFactory | None = None,
        telemetry_hz: float | None = None,
        runs_dir: str | Path | None = None,
        record_on_host: bool = False,
    ) -> None:
        self.config = config
        self.backend = backend
        self.keys = keys or FleetKeys()
        self.name = config.name
        self._session = session
        self._clock = clock
        self._wall = wall_clock
        self._t0 = clock()
        self._hz = telemetry_hz or config.telemetry_hz
        if not 0.0 < self._hz <= MAX_TELEMETRY_HZ:
            raise ConfigError(
                f"{config.name}: telemetry rate {self._hz:g} Hz is outside (0, {MAX_TELEMETRY_HZ:g}]",
                hint="pick a rate up to 1 kHz",
            )
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._declared: list[Any] = []
        self.watchdog = Watchdog(config.watchdog_s)
        self.is_group = hasattr(backend, "command")
        self.detector = EventDetector(backend.info) if self.is_group else None
        self.estop_reason: str | None = None
        self.recorder: Any = None
        self.recorder_factory = recorder_factory
        self.runs_dir = None if runs_dir is None else Path(runs_dir)
        self.record_on_host = record_on_host
        """Record a mission's run into runs_dir/<run_id>/ whatever path the mission names (its host's
        path means nothing here); `logs serve` serves it and the mission host's `logs pull` gathers it."""
        """The one folder `record` may write under (None: no recording)."""
        self.latest: Any = None
        self.seq = 0
        self.overruns = 0
        self._ops = OpHandler(self)
        self.lease = Lease(config.name)
        """Who drives the device (fleet/lease.py); touched under the lock, by the command callbacks."""
        self._event_pub: Any = None
        self._waiting = 0
        self._mount_stamps = StampMap()
        """The mount's own stamps on this agent's clock (its poses replayed with its spacing, not ours)."""
        self._mount_poses: collections.deque[tuple[Any, Any, Any, float]] = collections.deque(maxlen=10000)
        """Mount poses received (with the device time), handed to the backend at the next tick."""
        self._lagging = False
        self.max_lag_s = 0.0
        self.excused_s = 0.0
        """Time the watchdog did not count as the client's silence (the agent's own stalls)."""
        if hasattr(backend, "max_slice_s"):
            backend.max_slice_s = SIM_SLICE_S
            backend.slice_budget_s = SIM_SLICE_BUDGET_S
            backend.max_lag_s = SIM_MAX_LAG_S

    # --- lifecycle of the agent itself ---------------------------------------------------------------
    def start(self) -> DeviceAgent:
        """Declare publishers, queryable, subscribers and the liveliness token; start the loop."""
        import zenoh

        s, k = self._session, self.keys
        self._refuse_a_twin()
        self._state_pub = s.declare_publisher(
            k.state(self.name),
            encoding=codec.STATE_ENCODING if self.is_group else codec.JSON_ENCODING,
            congestion_control=zenoh.CongestionControl.DROP,
        )
        self._event_pub = s.declare_publisher(
            k.event(self.name),
            encoding=codec.JSON_ENCODING,
            congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE,
        )
        self._pose_pub = None
        if not self.is_group:
            self._pose_pub = s.declare_publisher(
                k.pose(self.name),
                encoding=codec.JSON_ENCODING,
                congestion_control=zenoh.CongestionControl.DROP,
            )
        self._declared = [self._state_pub, self._event_pub]
        if self._pose_pub is not None:
            self._declared.append(self._pose_pub)
        with self._lock:
            self.latest = self._poll_locked()
        self._declared.append(s.declare_queryable(k.cmd(self.name), self._on_query))
        self._declared.append(s.declare_subscriber(k.estop, self._on_estop))
        if self.config.mount and hasattr(self.backend, "set_mount_pose"):
            self._declared.append(s.declare_subscriber(k.pose(self.config.mount), self._on_mount_pose))
        self._thread = threading.Thread(target=self._loop, name=f"agent-{self.name}")
        self._thread.start()
        self._declared.append(s.liveliness().declare_token(k.alive(self.name)))
        return self

    def _refuse_a_twin(self) -> None:
        """Two agents under one name would both obey every command: refuse to start beside a live one."""
        for reply in self._session.liveliness().get(self.keys.alive(self.name), timeout=TWIN_CHECK_S):
            if reply.ok is not None:
                self.backend.close()
                raise ConfigError(
                    f"a device named {self.name!r} is already alive in fleet {self.keys.fleet!r}",
                    hint="stop the other agent first, or give this device file another name",
                )

    def close(self) -> None:
        """Stop the loop, undeclare everything, close the recorder and the backend (safe state first)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        undeclare_all(reversed(self._declared))
        self._declared = []
        with self._lock:
            if self.recorder is not None:
                self.recorder.close()
                self.recorder = None
            try:
                self.backend.make_safe()
            finally:
                self.backend.close()

    def __enter__(self) -> DeviceAgent:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until the agent is closed (or the timeout passes); True if it stopped."""
        return self._stop.wait(timeout_s)

    # --- the device clock ---------------------------------------------------------------------------
    def now_s(self) -> float:
        """The device clock: seconds since the agent started."""
        return self._clock() - self._t0

    # --- telemetry loop ----------------------------------------------------------------------------
    def _poll_locked(self) -> Any:
        now = self.now_s()
        state = self.backend.poll(now)
        if self.estop_reason is not None:
            fault = f"emergency stop: {self.estop_reason}"
            if isinstance(state, GroupState):  # a named tuple (cable/models.py)
                return state._replace(lifecycle=Lifecycle.FAULT, fault=fault)
            state = dataclasses.replace(state, lifecycle=Lifecycle.FAULT, fault=fault)
        return state

    def _loop(self) -> None:
        period = 1.0 / self._hz
        next_t = self._clock()
        last_error: str | None = None
        while not self._stop.is_set():
            yield_until = self._clock() + COMMAND_YIELD_S
            while self._waiting > 0 and self._clock() < yield_until:
                time.sleep(0.0002)
            try:
                self._tick()
                last_error = None
            except Exception as exc:  # a backend bug must not kill the agent silently: say it once
                if repr(exc) != last_error:
                    last_error = repr(exc)
                    log.exception("agent %s: tick failed", self.name)
                    self.publish_event(Event("fault", f"agent loop error: {exc!r}", {"error": repr(exc)}))
                self._stop.wait(0.1)
            next_t += period
            delay = next_t - self._clock()
            if delay > SLEEP_SPIN_S:
                self._stop.wait(delay)
            elif delay > 0:
                time.sleep(delay)
            elif delay < -10 * period:
                self.overruns += 1
                next_t = self._clock()
            if delay > 0:
                late = self._clock() - next_t
                if late > LATE_WAKE_S:  # the process was not scheduled: nor were its Zenoh callbacks
                    self._excuse(late)

    @contextlib.contextmanager
    def held(self) -> Iterator[None]:
        """The backend's lock, for the tick and for every command. A hold longer than LATE_WAKE_S
        is excused from the watchdog's count of the client's silence: a keep-alive that arrived
        meanwhile waited for the lock (or queued behind the holder's Zenoh callback) unheard."""
        with self._lock:
            start_s = self.now_s()
            try:
                yield
            finally:
                held_s = self.now_s() - start_s
                if held_s > LATE_WAKE_S:
                    self._excuse(held_s)

    def _excuse(self, duration_s: float) -> None:
        """The agent could not hear its client for `duration_s`: that is not the client's silence.
        (The lock is re-entrant: the tick calls this while it holds it.)"""
        with self._lock:
            self.watchdog.excuse(duration_s, self.now_s())
            self.excused_s += duration_s

    def _tick(self) -> None:
        events: list[Event] = []
        with self.held():
            now = self.now_s()
            self._hand_mount_poses()
            if self.watchdog.expired(now):
                self.backend.deactivate()
                events.append(
                    Event(
                        "watchdog",
                        f"no command or keep-alive for {self.watchdog.timeout_s:g} s: "
                        f"safe state ({self.config.safe_action.value}), inactive",
                        {"watchdog_s": self.watchdog.timeout_s, "safe_action": self.config.safe_action.value},
                    )
                )
            state = self._poll_locked()
            self.latest = state
            if self.detector is not None:
                events += self.detector.update(state)
            else:
                events += self._mount_events(state)
            events += self._lag_events()
            seq = self.seq
            self.seq += 1
        wall = self._wall()
        if isinstance(state, GroupState):
            self._state_pub.put(codec.encode_state(state, seq, wall))
        else:
            self._state_pub.put(codec.encode_json({"seq": seq, "wall_s": wall, **state.to_dict()}))
            self._pose_pub.put(
                codec.encode_json(
                    {
                        "frame": "enu",
                        "position_m": list(state.position_m),
                        "quat_wxyz": list(state.quat_wxyz),
                        "stamp_s": state.stamp_s,
                    }
                )
            )
        recorder = self.recorder
        if recorder is not None:
            try:
                recorder.state(state, wall)
            except Exception as exc:
                self._drop_recorder(exc)
        for event in events:
            self.publish_event(event)

    def _hand_mount_poses(self) -> None:
        """Give the backend the mount poses received since the last tick: all of them, stamped with
        their device time, to a backend that replays them (a lagging simulation); else the latest."""
        poses = self._mount_poses
        if not poses:
            return
        if hasattr(self.backend, "max_slice_s"):
            while poses:
                position, quat, velocity, at_s = poses.popleft()
                self.backend.set_mount_pose(position, quat, velocity_m_s=velocity, at_s=at_s)
            return
        position, quat, _, _ = poses[-1]
        poses.clear()
        self.backend.set_mount_pose(position, quat)

    def lag_s(self) -> float | None:
        """How far the backend's simulation is behind the device clock (None: not a simulation)."""
        lag = getattr(self.backend, "lag_s", None)
        return None if lag is None else float(lag)

    def _lag_events(self) -> list[Event]:
        lag = self.lag_s()
        if lag is None:
            return []
        self.max_lag_s = max(self.max_lag_s, lag)
        if not self._lagging and lag > LAG_REPORT_S:
            self._lagging = True
            return [Event("sim_lag", f"simulation {lag:.2f} s behind real time; it catches up later",
                          {"lag_s": lag})]
        if self._lagging and lag < LAG_CLEARED_S:
            self._lagging = False
            return [Event("sim_caught_up", f"simulation back to real time (most {self.max_lag_s:.2f} s "
                          "behind)", {"lag_s": lag, "max_lag_s": self.max_lag_s})]
        return []

    _prev_mount: Any = None

    def _mount_events(self, state: Any) -> list[Event]:
        prev, self._prev_mount = self._prev_mount, state
        if prev is None:
            return []
        events = []
        if prev.lifecycle is not state.lifecycle:
            events.append(
                Event(
                    "lifecycle",
                    f"{prev.lifecycle.value} → {state.lifecycle.value}",
                    {"from": prev.lifecycle.value, "to": state.lifecycle.value},
                )
            )
        if prev.moving and not state.moving:
            events.append(
                Event(
                    "arrived",
                    f"at {[round(x, 4) for x in state.position_m]} m",
                    {"position_m": list(state.position_m)},
                )
            )
        if state.fault and prev.fault != state.fault:
            events.append(Event("fault", state.fault, {"fault": state.fault}))
        return events

    def _drop_recorder(self, exc: Exception) -> None:
        log.warning("agent %s: recorder failed, recording stopped: %r", self.name, exc)
        with self._lock:
            recorder, self.recorder = self.recorder, None
        if recorder is not None:
            try:
                recorder.close()
            except Exception:
                log.debug("recorder close failed", exc_info=True)
        self.publish_event(Event("recorder_error", f"recording stopped: {exc!r}", {}))

    # --- events ------------------------------------------------------------------------------------
    def publish_event(self, event: Event) -> None:
        """Publish an event on `…/event` (and hand it to the recorder)."""
        wall = self._wall()
        payload = {
            "device": self.name,
            "kind": event.kind,
            "message": event.message,
            "stamp_s": self.now_s(),
            "wall_s": wall,
            "data": event.data,
        }
        if self._event_pub is not None:
            self._event_pub.put(codec.encode_json(payload))
        recorder = self.recorder
        if recorder is not None and event.kind != "recorder_error":
            try:
                recorder.event(event.kind, event.message, wall, event.data)
            except Exception as exc:
                self._drop_recorder(exc)

    # --- Zenoh callbacks ---------------------------------------------------------------------------
    def _on_query(self, query: Any) -> None:
        raw = query.payload.to_bytes() if query.payload is not None else b""
        self._waiting += 1  # the loop lets a waiting command take the lock first (locks are not fair)
        try:
            ok, payload, events = self._ops.handle(raw)
        finally:
            self._waiting -= 1
        if ok:
            query.reply(query.key_expr, payload, encoding=codec.JSON_ENCODING)
        else:
            query.reply_err(payload, encoding=codec.JSON_ENCODING)
        for event in events:
            self.publish_event(event)

    def _on_estop(self, sample: Any) -> None:
        # any put stops the device, whatever its payload; only the reason's text is taken from it,
        # capped (it is copied into every telemetry sample until the reset)
        raw = sample.payload.to_bytes()
        try:
            if len(raw) > ESTOP_PARSE_BYTES:
                raise ValueError("too long to parse")
            reason: Any = codec.decode_json(raw).get("reason")
        except (ValueError, RecursionError):
            reason = raw[: 4 * MAX_TEXT_BYTES].decode(errors="replace")
        self.estop(reason if isinstance(reason, str) and reason else "no reason given")

    def estop(self, reason: str) -> None:
        """Emergency stop: the safe state, then the latched fault (the broadcast's and the acked op's)."""
        reason = cap_text(reason)  # copied into every telemetry sample until the reset
        with self._lock:
            repeated = self.estop_reason == reason  # the broadcast and the acked op of one e-stop
            self.estop_reason = reason
            self.watchdog.disarm()
            self.backend.make_safe()
            if self.backend.lifecycle is not Lifecycle.FAULT:
                self.backend.deactivate()
        if not repeated:
            self.publish_event(Event("estop", f"emergency stop: {reason}", {"reason": reason}))

    def _on_mount_pose(self, sample: Any) -> None:
        try:  # refused here, before the simulation: a NaN pose would send MuJoCo unstable
            pose = MountPose.from_payload(sample.payload.to_bytes())
        except ValueError as exc:
            log.warning("agent %s: bad pose from %s: %s", self.name, self.config.mount, cap_text(str(exc)))
            return
        position, quat, velocity, stamp = pose.position_m, pose.quat_wxyz, pose.velocity_m_s, pose.stamp_s
        # no lock here: a slow tick must not hold up Zenoh's delivery of commands behind this sample
        self._mount_poses.append((position, quat, velocity, self._mount_stamps.local_s(stamp, self.now_s())))
