"""`FleetClient`: what the mission engine and the CLI use to see and drive the fleet.

It discovers devices by their liveliness tokens, keeps the latest state of each (and counts lost
samples from their sequence numbers), sends commands and waits for their acks (raising the typed
error an agent answers with), fans events out to handlers, keeps driven devices' watchdogs fed,
and can stop the whole fleet.

It holds the lease of every device it drives (fleet/lease.py): taken at its first driving command
(or by `drive`), renewed in the background, given back by `release` and `close`. Another client's
driving commands to those devices are refused with `LeaseHeld` naming this client's `holder`.
"""

from __future__ import annotations

import collections
import contextlib
import getpass
import logging
import os
import secrets
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from spirob_fleet.errors import DeviceTimeout, LeaseHeld, UnknownDevice
from spirob_fleet.fleet import codec
from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.fleet.lease import DRIVING_OPS
from spirob_fleet.fleet.network import FleetNetwork, open_session, undeclare_all

log = logging.getLogger(__name__)

COMMAND_TIMEOUT_S = 2.0
SLOW_OP_TIMEOUT_S = 15.0
SLOW_OPS = frozenset({"add_object", "remove_object"})
KEEPALIVE_PERIOD_S = 0.1
RESYNC_PERIOD_S = 1.0
LEASE_S = 3.0
"""A lease lapses this long after its last renewal (a client that died frees its devices) …"""
LEASE_RENEW_S = 1.0
"""… and a live client renews it this often."""


def default_holder() -> str:
    """A holder name that says who and where: user@host/pid, and a tag telling two clients apart."""
    try:
        user = getpass.getuser()
    except (KeyError, OSError):
        user = "unknown"
    return f"{user}@{socket.gethostname()}/{os.getpid()}:{secrets.token_hex(2)}"[:200]


@dataclass(slots=True)
class TelemetryStats:
    """Samples received from one device and samples missing from its sequence."""

    received: int = 0
    lost: int = 0
    first_seq: int | None = None
    last_seq: int | None = None
    first_rx_s: float = 0.0
    last_rx_s: float = 0.0


ESTOP_ACK_TIMEOUT_S = 1.5
"""How long an acknowledged e-stop waits for each device's reply."""


@dataclass(frozen=True)
class EstopReport:
    """Who acknowledged an emergency stop, and who was not reached (device → why)."""

    reason: str
    stopped: tuple[str, ...]
    not_reached: dict[str, str]


class FleetClient:
    """A view of a fleet on a Zenoh session (the session is closed here only if `connect` opened it)."""

    def __init__(
        self,
        session: Any,
        *,
        keys: FleetKeys | None = None,
        owns_session: bool = False,
        holder: str | None = None,
    ) -> None:
        self.keys = keys or FleetKeys()
        self.holder = holder or default_holder()
        """The name the agents show for the leases this client holds (`status`, LeaseHeld errors)."""
        self._leases: dict[str, str] = {}
        """device → the token of the lease this client holds on it."""
        self._session = session
        self._owns = owns_session
        self._cond = threading.Condition()
        self.alive: dict[str, float] = {}
        self.departed: dict[str, float] = {}
        self.latest: dict[str, codec.StateSample] = {}
        self.stats: dict[str, TelemetryStats] = {}
        self.events: collections.deque[tuple[int, dict[str, Any]]] = collections.deque(maxlen=1000)
        self.event_count = 0
        """Number of events received so far (pass it as `since` to wait_for_event)."""
        self._event_handlers: list[Callable[[dict[str, Any]], None]] = []
        self._alive_handlers: list[Callable[[str, bool, float], None]] = []
        self._queriers: dict[tuple[str, float], Any] = {}
        self._qlock = threading.Lock()
        self._keepalive: set[str] = set()
        self._stop = threading.Event()
        k = self.keys
        self._subs = [
            session.liveliness().declare_subscriber(k.all("alive"), self._on_alive),
            session.declare_subscriber(k.all("state"), self._on_state),
            session.declare_subscriber(k.all("event"), self._on_event),
        ]
        self._fetch_alive()
        self._background = threading.Thread(target=self._background_loop, name="fleet-client")
        self._background.start()
        # renewals on a thread of their own: a slow device's renewal must not delay another's keep-alives
        self._lease_thread = threading.Thread(target=self._lease_loop, name="fleet-client-leases")
        self._lease_thread.start()
        self._resync_thread = threading.Thread(target=self._resync_loop, name="fleet-client-resync")
        self._resync_thread.start()

    def _fetch_alive(self, timeout_s: float = 2.0) -> None:
        # Seen through a router in client mode, a liveliness subscriber's history sometimes misses
        # tokens, and a liveliness get just after a history subscriber answers nothing (zenoh-python
        # 1.10). So: a subscriber without history for changes, a get for the present, and a get every
        # RESYNC_PERIOD_S that adds any device still missed (it never removes one: only a token's
        # deletion does).
        started = time.perf_counter()
        for reply in self._session.liveliness().get(self.keys.all("alive"), timeout=timeout_s):
            if reply.ok is None:
                continue
            device = self.keys.device_of(str(reply.ok.key_expr))
            with self._cond:
                if device in self.alive or self.departed.get(device, 0.0) > started:
                    continue
                self.alive[device] = time.perf_counter()
                self._cond.notify_all()
            for handler in list(self._alive_handlers):
                handler(device, True, self.alive[device])

    @classmethod
    def connect(cls, network: FleetNetwork, *, holder: str | None = None) -> FleetClient:
        """Open a session for `network` and a client that closes it."""
        session = open_session(network)
        try:
            return cls(session, keys=FleetKeys(network.fleet), owns_session=True, holder=holder)
        except Exception:
            session.close()
            raise

    def close(self) -> None:
        """Stop keep-alives, give the leases back, undeclare subscribers (and close the session if this
        client opened it)."""
        self._stop.set()
        for thread in (self._background, self._lease_thread, self._resync_thread):
            if thread.is_alive():
                thread.join()
        self.release()
        undeclare_all([*self._subs, *self._queriers.values()])
        self._subs, self._queriers = [], {}
        if self._owns:
            self._session.close()

    def __enter__(self) -> FleetClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- callbacks ---------------------------------------------------------------------------------
    def _on_alive(self, sample: Any) -> None:
        import zenoh

        now = time.perf_counter()
        device = self.keys.device_of(str(sample.key_expr))
        up = sample.kind is zenoh.SampleKind.PUT
        with self._cond:
            if up:
                self.alive[device] = now
                self.departed.pop(device, None)
            else:
                self.alive.pop(device, None)
                self.departed[device] = now
            self._cond.notify_all()
        for handler in list(self._alive_handlers):
            handler(device, up, now)

    def _on_state(self, sample: Any) -> None:
        now = time.perf_counter()
        try:
            device = self.keys.device_of(str(sample.key_expr))
            payload = sample.payload.to_bytes()
            seq, wall_s, state = codec.check_state(payload)  # built when read (state()), if ever
        except (ValueError, KeyError, TypeError, struct.error) as exc:  # not ours to crash on
            log.warning("ignored a bad state sample on %s: %r", sample.key_expr, exc)
            return
        with self._cond:
            st = self.stats.get(device)
            if st is None:
                st = self.stats[device] = TelemetryStats(first_seq=seq, first_rx_s=now)
            elif st.last_seq is not None and seq > st.last_seq + 1:
                st.lost += seq - st.last_seq - 1
            st.received += 1
            st.last_seq = seq
            st.last_rx_s = now
            self.latest[device] = codec.StateSample(device, seq, wall_s, state, payload=payload)
            self._cond.notify_all()

    def _on_event(self, sample: Any) -> None:
        try:
            event = codec.decode_json(sample.payload.to_bytes())
            if not isinstance(event.get("kind"), str) or not isinstance(event.get("device"), str):
                raise ValueError("an event needs 'kind' and 'device'")
        except ValueError as exc:
            log.warning("ignored a bad event on %s: %r", sample.key_expr, exc)
            return
        with self._cond:
            self.events.append((self.event_count, event))
            self.event_count += 1
            self._cond.notify_all()
        for handler in list(self._event_handlers):
            handler(event)

    # --- discovery and state -----------------------------------------------------------------------
    def devices(self) -> list[str]:
        """Names of the devices alive now."""
        with self._cond:
            return sorted(self.alive)

    def on_alive(self, handler: Callable[[str, bool, float], None]) -> None:
        """Call handler(device, alive, perf_counter_s) when a device appears or disappears."""
        self._alive_handlers.append(handler)

    def on_event(self, handler: Callable[[dict[str, Any]], None]) -> None:
        """Call handler(event) for every event of every device (on a Zenoh thread: keep it short)."""
        self._event_handlers.append(handler)

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Wait until predicate() (checked under the client's lock on every update) or raise DeviceTimeout."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not predicate():
                left = deadline - time.monotonic()
                if left <= 0:
                    raise DeviceTimeout(
                        f"timed out after {timeout_s:g} s waiting for {what}",
                        hint="are the agents running and connected to the same router?",
                    )
                self._cond.wait(left)

    def wait_for_devices(self, names: Iterable[str], timeout_s: float = 10.0) -> None:
        """Wait until every named device is alive and has sent telemetry."""
        names = list(names)
        self.wait_until(
            lambda: all(n in self.alive and n in self.latest for n in names),
            timeout_s,
            f"devices {names} (alive: {sorted(self.alive)})",
        )

    def state(self, device: str) -> Any:
        """The latest state of a device (GroupState or MountState); UnknownDevice if none arrived."""
        with self._cond:
            sample = self.latest.get(device)
        if sample is None:
            raise UnknownDevice(
                f"no telemetry from {device!r} (alive: {self.devices()})",
                device=device,
                hint="start its agent, or check the fleet name",
            )
        return sample.state

    def wait_for_state(
        self, device: str, predicate: Callable[[Any], bool], timeout_s: float, what: str = ""
    ) -> Any:
        """Wait for a state of `device` that satisfies predicate; return it."""

        def ok() -> bool:
            sample = self.latest.get(device)
            return sample is not None and predicate(sample.state)

        self.wait_until(ok, timeout_s, what or f"a state of {device}")
        return self.latest[device].state

    def wait_for_event(
        self,
        device: str | None,
        kind: str,
        timeout_s: float,
        since: int = 0,
        where: Callable[[dict[str, Any]], bool] | None = None,
    ) -> dict[str, Any]:
        """Wait for an event of `kind` (from `device`, or any) numbered >= since (see `event_count`),
        and satisfying `where` if given; return it."""
        found: list[dict[str, Any]] = []

        def ok() -> bool:
            for number, event in self.events:
                if (
                    number < since
                    or event["kind"] != kind
                    or (device is not None and event["device"] != device)
                ):
                    continue
                if where is None or where(event):
                    found.append(event)
                    return True
            return False

        self.wait_until(ok, timeout_s, f"a {kind!r} event from {device or 'any device'}")
        return found[0]

    # --- commands ----------------------------------------------------------------------------------
    def command(self, device: str, op: str, *, timeout_s: float | None = None, **args: Any) -> dict[str, Any]:
        """Send one command and wait for its ack; returns the ack's result or raises the typed error.

        The default timeout is COMMAND_TIMEOUT_S, or SLOW_OP_TIMEOUT_S for scene edits (a MuJoCo
        backend rebuilds its model for them).
        """
        if timeout_s is None:
            timeout_s = SLOW_OP_TIMEOUT_S if op in SLOW_OPS else COMMAND_TIMEOUT_S
        if op not in DRIVING_OPS or "lease" in args:
            return self._send(device, op, timeout_s, args)
        token = self._leases.get(device) or self._take_lease(device)
        try:
            return self._send(device, op, timeout_s, {**args, "lease": token})
        except LeaseHeld as exc:
            if exc.holder is not None:  # our lease lapsed and another client took the device
                self._leases.pop(device, None)
                raise
        # nobody holds it (our lease lapsed, or the agent restarted): take it again, once
        self._leases.pop(device, None)
        return self._send(device, op, timeout_s, {**args, "lease": self._take_lease(device)})

    def _take_lease(self, device: str) -> str:
        """Take (or renew) this client's lease on `device`; its token. LeaseHeld if another holds it."""
        args: dict[str, Any] = {"holder": self.holder, "lease_s": LEASE_S}
        token = self._leases.get(device)
        if token is not None:
            args["lease"] = token
        token = self._send(device, "drive", COMMAND_TIMEOUT_S, args)["lease"]
        self._leases[device] = token
        return token

    def holder_of(self, device: str, timeout_s: float = COMMAND_TIMEOUT_S) -> str | None:
        """Who holds `device`'s lease now (None: nobody)."""
        return self._send(device, "state", timeout_s, {}).get("holder")

    def _send(self, device: str, op: str, timeout_s: float, args: dict[str, Any]) -> dict[str, Any]:
        payload = codec.encode_json({"op": op, **args})
        querier = self._queriers.get((device, timeout_s))
        if querier is None:
            if device not in self.alive:
                self._unknown(device)
            querier = self._querier(device, timeout_s)
        for reply in querier.get(payload=payload):
            sample = reply.ok
            if sample is not None:
                return codec.decode_json(sample.payload.to_bytes())["result"]
            codec.raise_error(reply.err.payload.to_bytes(), device)
        if device not in self.alive:
            self._unknown(device)
        raise DeviceTimeout(f"{device} did not answer {op!r} in {timeout_s:g} s")

    def _unknown(self, device: str) -> None:
        raise UnknownDevice(
            f"no device {device!r} in fleet {self.keys.fleet!r} (alive: {self.devices()})",
            device=device,
            hint="check the name with `spirob-fleet status`, or wait_for_devices first",
        )

    def _querier(self, device: str, timeout_s: float) -> Any:
        import zenoh

        with self._qlock:
            querier = self._queriers.get((device, timeout_s))
            if querier is None:
                querier = self._session.declare_querier(
                    self.keys.cmd(device), target=zenoh.QueryTarget.ALL, timeout=timeout_s
                )
                self._queriers[(device, timeout_s)] = querier
        return querier

    def activate(self, device: str) -> dict[str, Any]:
        """configured/inactive → active. Returns once the device's telemetry shows it: the sample
        received before may still say inactive (a lagging simulation's tick is long, and the previous
        sample may be in flight), and a caller that judges the device by it would see it stopped."""
        result = self.command(device, "activate")
        seq = result.get("telemetry_seq")
        if seq is not None:
            self.wait_until(lambda: (s := self.latest.get(device)) is not None and s.seq >= seq,
                            COMMAND_TIMEOUT_S, f"{device}'s telemetry after its activation")
        return result

    def deactivate(self, device: str) -> dict[str, Any]:
        """active → inactive (safe state)."""
        return self.command(device, "deactivate")

    def reset(self, device: str) -> dict[str, Any]:
        """Clear a fault or a latched emergency stop."""
        return self.command(device, "reset")

    def safe(self, device: str, action: str | None = None) -> dict[str, Any]:
        """Put the device in its safe state (or the one given: hold / relax)."""
        return self.command(device, "safe", action=action)

    def set_cables(self, device: str, commands: list[dict[str, Any]]) -> dict[str, Any]:
        """Set several cables at once: [{"cable", "mode", "setpoint"}, …] (all or none)."""
        return self.command(device, "cables", commands=commands)

    def set_cable(self, device: str, cable: str | int, mode: str, setpoint: float = 0.0) -> dict[str, Any]:
        """Set one cable's mode and setpoint (m, m/s or N by mode)."""
        return self.set_cables(device, [{"cable": cable, "mode": mode, "setpoint": setpoint}])

    def move(
        self,
        device: str,
        position_m: list[float],
        quat_wxyz: list[float] | None = None,
        speed_m_s: float | None = None,
    ) -> dict[str, Any]:
        """Move a pose mount; returns {"duration_s"}."""
        return self.command(device, "move", position_m=position_m, quat_wxyz=quat_wxyz, speed_m_s=speed_m_s)

    def info(self, device: str) -> dict[str, Any]:
        """The device's description: cables and limits, watchdog, ops, scene ops."""
        return self.command(device, "info")

    def set_contact_threshold(self, device: str, current_a: float | None, cable: str | None = None) -> dict:
        """Contact events when a motor current exceeds current_a (None: off)."""
        return self.command(device, "contact_threshold", current_a=current_a, cable=cable)

    # --- keep-alive and emergency stop --------------------------------------------------------------
    def drive(self, *devices: str) -> None:
        """Take these devices' leases (LeaseHeld if another client holds one) and keep their
        watchdogs fed (a keep-alive every 0.1 s, which also renews the lease) until `release`."""
        for device in devices:
            if device not in self._leases:
                self._take_lease(device)
        self._keepalive.update(devices)

    def release(self, *devices: str) -> None:
        """Stop feeding these devices' watchdogs and give their leases back (all when none given)."""
        if devices:
            self._keepalive.difference_update(devices)
        else:
            self._keepalive.clear()
        for device in devices or list(self._leases):
            token = self._leases.pop(device, None)
            if token is None:
                continue
            try:
                self._send(device, "release", KEEPALIVE_PERIOD_S * 5, {"lease": token})
            except Exception as exc:  # the lease lapses by itself LEASE_S after its last renewal
                log.info("release of %s's lease not confirmed: %r", device, exc)

    def _background_loop(self) -> None:
        while not self._stop.wait(KEEPALIVE_PERIOD_S):
            for device in list(self._keepalive):
                with contextlib.suppress(Exception):  # a silent device is the watchdog's business
                    self.command(device, "keepalive", timeout_s=KEEPALIVE_PERIOD_S)

    def _resync_loop(self) -> None:
        # on a thread of its own, not between keep-alives: its get may take its whole 0.5 s timeout on
        # a loaded machine, a gap a 0.5 s watchdog would (rightly) stop the driven devices for
        while not self._stop.wait(RESYNC_PERIOD_S):
            with contextlib.suppress(Exception):
                self._fetch_alive(timeout_s=0.5)

    def _lease_loop(self) -> None:
        while not self._stop.wait(LEASE_RENEW_S):
            self._renew_leases()

    def _renew_leases(self) -> None:
        for device in [d for d in list(self._leases) if d not in self._keepalive]:
            try:
                self._take_lease(device)
            except LeaseHeld as exc:  # it lapsed (this process stalled) and another client took it
                self._leases.pop(device, None)
                log.warning("lost the lease of %s: %s", device, exc.message)
            except Exception as exc:  # a silent device: the lease lapses there by itself
                log.debug("lease renewal of %s failed: %r", device, exc)

    def estop(self, reason: str = "emergency stop") -> None:
        """Stop every device of the fleet: safe state, fault latched until each is reset."""
        import zenoh

        self._session.put(
            self.keys.estop,
            codec.encode_json({"reason": reason, "wall_s": time.time()}),
            congestion_control=zenoh.CongestionControl.BLOCK,
        )

    def estop_acked(self, reason: str = "emergency stop",
                    timeout_s: float = ESTOP_ACK_TIMEOUT_S) -> EstopReport:
        """The fleet-wide stop, then the same stop as a command to every live device, which each must
        acknowledge within `timeout_s`: who stopped, and who was not reached (with why)."""
        self.estop(reason)
        with contextlib.suppress(Exception):  # the live set as the routers see it now, not only as heard
            self._fetch_alive(timeout_s=min(0.5, timeout_s))
        devices = self.devices()
        results: dict[str, str | None] = {}

        def ask(device: str) -> None:
            try:
                self.command(device, "estop", timeout_s=timeout_s, reason=reason)
                results[device] = None
            except Exception as exc:  # any failure to confirm is "not reached", with its cause
                results[device] = str(exc).splitlines()[0] or type(exc).__name__

        threads = [threading.Thread(target=ask, args=(d,), name=f"estop:{d}") for d in devices]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout_s + 5.0)
        stopped = tuple(sorted(d for d in devices if d in results and results[d] is None))
        missed = {d: results.get(d) or "no answer" for d in devices if d not in stopped}
        return EstopReport(reason=reason, stopped=stopped, not_reached=missed)
