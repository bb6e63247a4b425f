"""DroneLink: a MAVLink 2 ground-station link (pymavlink) to ArduPilot, PX4 or the built-in vehicle.

Threads: one receives (telemetry, acks, forwarding), one sends the GCS heartbeat at 1 Hz, streams
the position target and watches the vehicle's heartbeat for link loss. Commands are in `actions.py`
(`DroneLink` mixes them in); each is confirmed by COMMAND_ACK *and* by telemetry.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from spirob_fleet.drone.actions import Actions
from spirob_fleet.drone.config import DroneSettings, LinkOptions
from spirob_fleet.drone.errors import (
    Cancelled,
    CommandDenied,
    DroneTimeout,
    LinkLostError,
    LinkSetupError,
)
from spirob_fleet.drone.forward import Forwarder
from spirob_fleet.drone.link_loss import LinkLossHandling
from spirob_fleet.drone.modes import autopilot_of, mode_name
from spirob_fleet.drone.state import LinkLost, VehicleState
from spirob_fleet.drone.telemetry import apply_telemetry

mavlink = mavutil.mavlink
MAV_RESULT_IN_PROGRESS = 5
STREAMS: tuple[tuple[int, float | None], ...] = (  # (message id, rate in Hz; None = telemetry_hz)
    (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, None),
    (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, None),
    (mavlink.MAVLINK_MSG_ID_ATTITUDE, None),
    (mavlink.MAVLINK_MSG_ID_SYS_STATUS, 2.0),
    (mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 5.0),
)


class DroneLink(Actions, LinkLossHandling):
    """One vehicle over one MAVLink connection; use as a context manager or call connect()/close()."""

    def __init__(
        self,
        url: str,
        options: LinkOptions | None = None,
        signing_key: bytes | None = None,
        *,
        baud: int = 57600,
        clock: Callable[[], float] = time.monotonic,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.url = url
        self.options = options or LinkOptions()
        self.baud = baud
        self.clock = clock
        self.log = log or (lambda text: None)
        self._signing_key = signing_key
        self._lock = threading.RLock()
        self._send_lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._generation = 0  # cancel() bumps it: every wait started before it ends with Cancelled
        self._state = VehicleState()
        self._last_hb_s: float | None = None
        self._last_pos_s: float | None = None
        self._acks: deque[tuple[int, int, int]] = deque(maxlen=64)  # (serial, command, result)
        self._ack_serial = 0
        self._texts: deque[str] = deque(maxlen=20)
        self._text_count = 0  # STATUSTEXTs received so far (to find those that came after a command)
        self._lost_cbs: list[Callable[[LinkLost], None]] = []
        self._regained_cbs: list[Callable[[VehicleState], None]] = []
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._setpoint: tuple[int, tuple[float, ...]] | None = None  # (type_mask, x y z yaw)
        self.rejected_packets = 0
        self.conn: Any = None
        self.forwarder: Forwarder | None = None
        self.target_system = self.options.target_system or 0
        self.target_component = 1

    @classmethod
    def from_settings(cls, settings: DroneSettings, **kwargs: Any) -> DroneLink:
        """A link built from a drone device file's settings (URL, options and signing key)."""
        baud = settings.mavlink.baud if settings.mavlink is not None else 57600
        return cls(settings.url, settings.link, settings.signing_key(), baud=baud, **kwargs)

    # ---- lifecycle ----
    def __enter__(self) -> DroneLink:
        return self.connect()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def connect(self) -> DroneLink:
        """Open the connection, start the threads, wait for the vehicle's heartbeat, ask for streams."""
        o = self.options
        try:
            self.conn = mavutil.mavlink_connection(
                self.url,
                baud=self.baud,
                source_system=o.source_system,
                source_component=o.source_component,
                autoreconnect=True,
            )
        except Exception as exc:  # pymavlink raises bare Exceptions and OSErrors for bad URLs
            raise LinkSetupError(
                f"cannot open {self.url!r}: {exc}",
                call="connect()",
                args=(self.url,),
                hint="URL forms: udp:HOST:PORT (listen), udpout:HOST:PORT, tcp:HOST:PORT, "
                "/dev/ttyACM0 (serial)",
            ) from None
        if self._signing_key is not None:
            self.conn.setup_signing(self._signing_key, sign_outgoing=True, allow_unsigned_callback=None)
        if o.forward:
            self.forwarder = Forwarder(o.forward, self._pass_through, source_system=o.source_system)
        for target, name in ((self._receive_loop, "mav-rx"), (self._heartbeat_loop, "mav-hb")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)
        try:
            self.wait_heartbeat(o.connect_timeout_s)
            self.request_streams()
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        """Stop the threads and close the connections (safe to call twice)."""
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=1.0)
        self._threads.clear()
        if self.forwarder is not None:
            self.forwarder.close()
            self.forwarder = None
        if self.conn is not None:
            self.conn.close()
            self.conn = None

    def on_link_lost(self, callback: Callable[[LinkLost], None]) -> None:
        """Call `callback(LinkLost)` (from the link's thread; keep it short) when the heartbeat stops."""
        self._lost_cbs.append(callback)

    def on_link_regained(self, callback: Callable[[VehicleState], None]) -> None:
        """Call `callback(state)` when heartbeats come back after a loss."""
        self._regained_cbs.append(callback)

    # ---- state ----
    def state(self) -> VehicleState:
        """The latest snapshot, with the heartbeat and position ages filled in now."""
        with self._lock:
            now = self.clock()
            hb = math.inf if self._last_hb_s is None else now - self._last_hb_s
            pos = math.inf if self._last_pos_s is None else now - self._last_pos_s
            texts = self._texts[-1] if self._texts else ""
            return replace(self._state, heartbeat_age_s=hb, position_age_s=pos, last_statustext=texts)

    def recent_statustext(self) -> list[str]:
        """The last STATUSTEXT lines from the vehicle (up to 20, newest last)."""
        with self._lock:
            return list(self._texts)

    def wait_heartbeat(self, timeout_s: float) -> VehicleState:
        """Block until a vehicle heartbeat arrived (DroneTimeout naming the URL otherwise)."""
        deadline = self.clock() + timeout_s
        with self._changed:
            while self._last_hb_s is None:
                left = deadline - self.clock()
                if left <= 0:
                    signed = (
                        " (signing is on: a vehicle with another key, or none, is rejected)"
                        if self._signing_key
                        else ""
                    )
                    raise DroneTimeout(
                        f"no vehicle heartbeat on {self.url} within {timeout_s:.1f} s{signed}",
                        call="connect()",
                        args=(self.url,),
                        hint="is the vehicle (or `spirob-fleet drone sim`) running on that "
                        f"address? rejected packets: {self.rejected_packets}",
                    )
                self._changed.wait(min(left, 0.1))
        return self.state()

    def cancel(self) -> None:
        """End every call blocked on telemetry (a go-to, a hold, a take-off) with Cancelled; the
        setpoint streaming goes on, so a guided vehicle keeps flying to its last target until told
        otherwise (`hold_here`)."""
        with self._changed:
            self._generation += 1
            self._changed.notify_all()

    def wait_for(
        self, predicate: Callable[[VehicleState], bool], timeout_s: float, raise_on_link_loss: bool = True
    ) -> VehicleState | None:
        """The first state satisfying `predicate`, or None after timeout_s; LinkLostError on link loss,
        Cancelled when `cancel()` is called meanwhile."""
        deadline = self.clock() + timeout_s
        with self._lock:
            generation = self._generation
        while True:
            s = self.state()
            if predicate(s):
                return s
            with self._lock:
                if self._generation != generation:
                    raise Cancelled("cancelled while waiting on telemetry", call="wait_for()",
                                    hint="the mission was aborted, paused or timed out")
            if s.link_lost and raise_on_link_loss:
                raise LinkLostError(
                    f"vehicle heartbeat lost ({s.heartbeat_age_s:.1f} s)",
                    call="wait_for()",
                    hint="the link-loss action has been applied; see on_link_lost",
                )
            left = deadline - self.clock()
            if left <= 0:
                return None
            with self._changed:
                self._changed.wait(min(left, 0.05))

    # ---- sending ----
    def send(self, fn_name: str, *args: Any) -> None:
        """Call `conn.mav.<fn_name>(*args)` under the send lock (signing and sequence are not thread-safe)."""
        if self.conn is None:
            raise LinkSetupError("the link is closed", call=fn_name, args=args, hint="call connect() first")
        with self._send_lock:
            getattr(self.conn.mav, fn_name)(*args)

    def command_long(
        self,
        command: int,
        params: tuple[float, ...],
        *,
        call: str,
        args: tuple[Any, ...] = (),
        timeout_s: float | None = None,
    ) -> int:
        """Send COMMAND_LONG (retried) until its COMMAND_ACK; CommandDenied unless ACCEPTED."""
        o = self.options
        per_try = timeout_s or o.command_timeout_s
        p = tuple(float(v) for v in params) + (0.0,) * (7 - len(params))
        with self._lock:
            seen, texts_before = self._ack_serial, self._text_count
        for attempt in range(o.command_retries):
            self.send("command_long_send", self.target_system, self.target_component, command, attempt, *p)
            deadline = self.clock() + per_try
            while True:
                result = self._find_ack(command, seen)
                if result is not None:
                    seen = result[0]
                    if result[1] == MAV_RESULT_IN_PROGRESS:
                        deadline = self.clock() + per_try
                    elif result[1] == mavlink.MAV_RESULT_ACCEPTED:
                        return result[1]
                    else:
                        hint = " / ".join(self._texts_since(texts_before)) or None
                        raise CommandDenied(
                            "refused by the autopilot",
                            call=call,
                            args=args,
                            result=result[1],
                            hint=f"autopilot says: {hint}" if hint else None,
                        )
                if self.state().link_lost:
                    raise LinkLostError(
                        "vehicle heartbeat lost while waiting for COMMAND_ACK", call=call, args=args
                    )
                left = deadline - self.clock()
                if left <= 0:
                    break
                with self._changed:
                    self._changed.wait(min(left, 0.05))
        raise DroneTimeout(
            f"no COMMAND_ACK after {o.command_retries} tries of {per_try:.1f} s",
            call=call,
            args=args,
            hint="is the link one-way, or signing keys different?",
        )

    def _texts_since(self, count: int) -> list[str]:
        with self._lock:
            fresh = self._text_count - count
            return list(self._texts)[-fresh:] if fresh > 0 else []

    def _find_ack(self, command: int, after: int) -> tuple[int, int] | None:
        with self._lock:
            for serial, cmd, result in self._acks:
                if serial > after and cmd == command:
                    return serial, result
        return None

    def set_message_interval(self, msg_id: int, rate_hz: float, call: str = "set_message_interval()") -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL for one message (rate 0 → stop it)."""
        interval_us = -1 if rate_hz <= 0 else 1e6 / rate_hz
        self.command_long(
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, interval_us), call=call, args=(msg_id, rate_hz)
        )

    def request_streams(self) -> None:
        """Ask for position, attitude, status and landed-state streams (falls back to REQUEST_DATA_STREAM)."""
        for msg_id, hz in STREAMS:
            try:
                self.set_message_interval(msg_id, hz or self.options.telemetry_hz, call="request_streams()")
            except (CommandDenied, DroneTimeout) as exc:
                self.log(f"stream {msg_id}: {exc}; asking with REQUEST_DATA_STREAM instead")
                self.send(
                    "request_data_stream_send",
                    self.target_system,
                    self.target_component,
                    mavlink.MAV_DATA_STREAM_ALL,
                    int(self.options.telemetry_hz),
                    1,
                )

    def set_setpoint(self, type_mask: int | None, values: tuple[float, ...] = ()) -> None:
        """Send a SET_POSITION_TARGET_LOCAL_NED now and keep re-sending it (None stops the stream)."""
        with self._lock:
            self._setpoint = None if type_mask is None else (type_mask, values)
        if type_mask is not None:
            self._send_setpoint(type_mask, values)

    def _send_setpoint(self, type_mask: int, v: tuple[float, ...]) -> None:
        boot_ms = int(self.clock() * 1000) & 0xFFFFFFFF
        self.send(
            "set_position_target_local_ned_send",
            boot_ms,
            self.target_system,
            self.target_component,
            mavlink.MAV_FRAME_LOCAL_NED,
            type_mask,
            v[0],
            v[1],
            v[2],
            0,
            0,
            0,
            0,
            0,
            0,
            v[3],
            0,
        )

    # ---- threads ----
    def _receive_loop(self) -> None:
        while not self._stop.is_set():
            conn = self.conn
            if conn is None:
                return
            try:
                msg = conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, ValueError):
                time.sleep(0.05)
                continue
            if msg is None:
                continue
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    self.rejected_packets += 1
                continue
            if msg.get_srcSystem() == self.options.source_system:
                continue
            if self.forwarder is not None:
                self.forwarder.write(msg.get_msgbuf())
            self._update(msg)

    def _update(self, m: Any) -> None:
        kind = m.get_type()
        now = self.clock()
        with self._changed:
            s = self._state
            if kind == "HEARTBEAT":
                if m.type == mavlink.MAV_TYPE_GCS or m.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                    return
                if self.target_system == 0:
                    self.target_system = m.get_srcSystem()
                    self.target_component = m.get_srcComponent()
                if m.get_srcSystem() != self.target_system:
                    return
                ap = autopilot_of(m.autopilot)
                regained = s.link_lost
                self._state = replace(
                    s,
                    autopilot=ap.value,
                    system_id=m.get_srcSystem(),
                    mode=mode_name(ap, m.custom_mode),
                    system_status=m.system_status,
                    armed=bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
                    link_lost=False,
                )
                self._last_hb_s = now
                if regained:
                    threading.Thread(target=self._regained, args=(self._state,), daemon=True).start()
            elif m.get_srcSystem() != self.target_system:
                return
            elif (new := apply_telemetry(s, m, now)) is not None:
                self._state = new
                if kind == "LOCAL_POSITION_NED":
                    self._last_pos_s = now
            elif kind == "COMMAND_ACK":
                if getattr(m, "target_system", 0) not in (0, self.options.source_system) or getattr(
                    m, "target_component", 0
                ) not in (0, self.options.source_component):
                    return  # an ack for another ground station (the forwarded one, another process)
                self._ack_serial += 1
                self._acks.append((self._ack_serial, m.command, m.result))
            elif kind == "STATUSTEXT":
                self._texts.append(m.text)
                self._text_count += 1
                self.log(f"vehicle: {m.text}")
            self._changed.notify_all()

    def _heartbeat_loop(self) -> None:
        o = self.options
        next_hb = next_sp = self.clock()
        while not self._stop.wait(0.02):
            now = self.clock()
            connected = self._last_hb_s is not None
            hb_period = (1.0 / o.gcs_heartbeat_hz) if o.gcs_heartbeat_hz > 0 else math.inf
            if now >= next_hb and (o.gcs_heartbeat_hz > 0 or not connected):
                self._safe_send(
                    "heartbeat_send",
                    mavlink.MAV_TYPE_GCS,
                    mavlink.MAV_AUTOPILOT_INVALID,
                    0,
                    0,
                    mavlink.MAV_STATE_ACTIVE,
                )
                next_hb = now + (hb_period if connected else min(hb_period, 0.2))
            with self._lock:
                setpoint = self._setpoint
            if setpoint is not None and o.setpoint_hz > 0 and now >= next_sp:
                self._safe_call(self._send_setpoint, *setpoint)
                next_sp = now + 1.0 / o.setpoint_hz
            self._watch_link(now)

    def _safe_send(self, fn: str, *args: Any) -> None:
        self._safe_call(self.send, fn, *args)

    def _safe_call(self, fn: Callable[..., None], *args: Any) -> None:
        with contextlib.suppress(OSError, LinkSetupError):
            fn(*args)

    def _pass_through(self, msg: Any) -> None:
        """A message from the forwarded ground station: to the vehicle (re-signed when signing is on)."""
        if self.conn is None:
            return
        with self._send_lock:
            try:
                if self._signing_key is None:
                    self.conn.write(msg.get_msgbuf())
                else:
                    mav = self.conn.mav
                    src = (mav.srcSystem, mav.srcComponent)
                    mav.srcSystem, mav.srcComponent = msg.get_srcSystem(), msg.get_srcComponent()
                    try:
                        mav.send(msg)
                    finally:
                        mav.srcSystem, mav.srcComponent = src
            except OSError:
                pass
