"""The owner of one physical CAN bus: one thread that takes every frame and sends every command frame.

DJI drivers take their currents in shared frames (one int16 slot per motor, four motors a frame), so
two devices with motors in one frame must not each send it: the last one would zero the other's
currents. A `CanBusOwner` is the one sender on its bus. Devices attach to it (`attach`); once per
period it hands each device the frames that came for it, asks each for its slots
(`BusMember.bus_tick`) and sends one frame per frame id with the slots of every device merged. Two
devices whose motors collide on the bus (one id twice, GM6020 1–4 with C610 5–8) are refused at
`attach`, naming both.

`BusOwners` holds the owners of one process by (interface, channel); the process that serves the
devices of a bus (`spirob-fleet agent a.yaml b.yaml`, or `up`, which starts one such process per
bus) passes it to every dji_can device it builds. No module-level registry: whoever builds the
devices owns the BusOwners.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

import can

from spirob_fleet.backends.dji_protocol import bus_conflicts, command_slot, encode_command
from spirob_fleet.backends.realtime import request_realtime
from spirob_fleet.errors import ConfigError


class BusMember(Protocol):
    """A device on a bus: its name, its motors, and what it does each period."""

    @property
    def device_name(self) -> str: ...

    def bus_motors(self) -> list[tuple[str, str, int]]:
        """(name, kind, bus id) of each motor it drives."""
        ...

    def feedback_ids(self) -> set[int]: ...

    def bus_frame(self, msg: can.Message) -> None:
        """A frame for one of its feedback ids (the owner's thread)."""
        ...

    def bus_tick(self, now_s: float, dt_s: float, resumed_s: float) -> dict[int, dict[int, int]]:
        """Its command slots for this period: {frame id: {slot: raw}} (the owner's thread)."""
        ...

    def bus_send_failed(self, reason: str, now_s: float) -> None: ...


class CanBusOwner:
    """One bus, its thread, its members."""

    def __init__(self, bus: can.BusABC, *, loop_hz: float = 1000.0, channel: str = "?",
                 clock: Callable[[], float] = time.monotonic, own_bus: bool = True) -> None:
        self.bus, self.loop_hz, self.channel, self.clock = bus, loop_hz, channel, clock
        self._own_bus = own_bus
        self._members: list[BusMember] = []
        self._by_feedback: dict[int, BusMember] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._stall_timeout_s = 0.05
        self.resumed_s = float("-inf")
        self.loop_overruns = 0
        """Ticks that came more than half the shortest silence timeout late (this host stalled)."""
        self.frames_sent = 0
        self.realtime_refused: str | None = None
        """Why the loop's thread runs without real-time priority (None: it has SCHED_FIFO)."""
        self.on_empty: Callable[[CanBusOwner], None] | None = None

    # --- members ------------------------------------------------------------------------------
    def attach(self, member: BusMember, *, loop_hz: float, stall_timeout_s: float) -> None:
        """Add a device; ConfigError if its motors collide with another device's on this bus."""
        with self._lock:
            if self._members and loop_hz != self.loop_hz:
                raise ConfigError(
                    f"device {member.device_name!r} runs its loops at {loop_hz:g} Hz on {self.channel}, "
                    f"where {self._members[0].device_name!r} runs them at {self.loop_hz:g} Hz",
                    hint="one bus has one loop rate: set the same backends.dji_can.loop_hz on both")
            tagged = [(f"{m.device_name}/{n}", k, i)
                      for m in [*self._members, member] for n, k, i in m.bus_motors()]
            problems = bus_conflicts(tagged)
            if problems:
                raise ConfigError(f"device {member.device_name!r} cannot join bus {self.channel}:\n  "
                                  + "\n  ".join(problems),
                                  hint="renumber the motors (each id once per kind; GM6020 ids 5–7 beside "
                                       "C610 ids 5–8) or put the devices on separate buses")
            self.loop_hz = loop_hz
            self._members.append(member)
            self._by_feedback.update({fid: member for fid in member.feedback_ids()})
            self._stall_timeout_s = min(self._stall_timeout_s, stall_timeout_s) if len(self._members) > 1 \
                else stall_timeout_s
            self._set_filters()
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name=f"can-bus:{self.channel}", daemon=True)
                self._thread.start()

    def detach(self, member: BusMember) -> None:
        """Remove a device; its slots go to zero at once; the last one out stops the thread."""
        with self._lock:
            if member not in self._members:
                return
            self._members.remove(member)
            self._by_feedback = {f: m for f, m in self._by_feedback.items() if m is not member}
            last = not self._members
            # frames others still send carry zeros in its slots from the next tick; the rest get zeros now
            orphaned = _frame_ids([member]) - _frame_ids(self._members)
        if last:
            self._stop.set()
            if self._thread is not None:
                self._thread.join(timeout=1.0)
        with contextlib.suppress(can.CanError):  # zero torque on the way out
            for fid in sorted(orphaned):
                self.bus.send(can.Message(arbitration_id=fid, data=encode_command({}), is_extended_id=False))
        if last:
            if self._own_bus:
                self.bus.shutdown()
            if self.on_empty is not None:
                self.on_empty(self)

    def close_if_unused(self) -> None:
        """Shut the bus if no device ever joined (a device that failed to build)."""
        with self._lock:
            unused = not self._members and self._thread is None
        if unused:
            if self._own_bus:
                self.bus.shutdown()
            if self.on_empty is not None:
                self.on_empty(self)

    @property
    def members(self) -> list[str]:
        """Names of the devices on this bus."""
        with self._lock:
            return [m.device_name for m in self._members]

    def _set_filters(self) -> None:
        filters = [{"can_id": fid, "can_mask": 0x7FF, "extended": False} for fid in sorted(self._by_feedback)]
        with contextlib.suppress(NotImplementedError, can.CanError):
            self.bus.set_filters(filters)

    # --- the thread ---------------------------------------------------------------------------
    def _run(self) -> None:
        """Once per period: hand out every frame that came, gather every slot, send merged frames."""
        self.realtime_refused = request_realtime()
        period = 1.0 / self.loop_hz
        next_tick = self.clock() + period
        last_tick = self.clock()
        while not self._stop.wait(max(0.0, next_tick - self.clock())):
            # one wake-up per period, not one per frame: a loaded machine keeps up better
            while (msg := self.bus.recv(timeout=0.0)) is not None:
                member = self._by_feedback.get(msg.arbitration_id)
                if member is not None:
                    member.bus_frame(msg)
            now = self.clock()
            if now - last_tick > self._stall_timeout_s / 2:
                # this host stalled: silence is judged from now on, once the bus has had time to speak
                self.loop_overruns += 1
                self.resumed_s = now
            with self._lock:
                members = list(self._members)
            frames: dict[int, dict[int, int]] = {}
            for member in members:
                slots_of = member.bus_tick(now, min(now - last_tick, 10 * period), self.resumed_s)
                for fid, slots in slots_of.items():
                    frames.setdefault(fid, {}).update(slots)
            try:
                for fid, slots in frames.items():
                    data = encode_command(slots)
                    self.bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
                    self.frames_sent += 1
            except can.CanError as exc:
                for member in members:
                    member.bus_send_failed(f"CAN send failed on {self.channel}: {exc}", now)
            last_tick = now
            next_tick += period
            if next_tick < now:
                next_tick = now + period  # fell behind: skip ticks, do not burst


def _frame_ids(members: list[BusMember]) -> set[int]:
    return {command_slot(kind, bus_id)[0] for m in members for _, kind, bus_id in m.bus_motors()}


class BusOwners:
    """The bus owners of one process, by (interface, channel): one per physical bus."""

    def __init__(self) -> None:
        self._owners: dict[tuple[str, str], CanBusOwner] = {}
        self._lock = threading.Lock()

    def get(self, interface: str, channel: str, open_bus: Callable[[], can.BusABC],
            loop_hz: float) -> CanBusOwner:
        """The owner of this bus, opening it (with `open_bus`) on first use."""
        key = (interface, channel)
        with self._lock:
            owner = self._owners.get(key)
            if owner is None:
                owner = CanBusOwner(open_bus(), loop_hz=loop_hz, channel=f"{interface}:{channel}")
                owner.on_empty = lambda o, k=key: self._forget(k, o)
                self._owners[key] = owner
            return owner

    def _forget(self, key: tuple[str, str], owner: CanBusOwner) -> None:
        with self._lock:
            if self._owners.get(key) is owner:
                del self._owners[key]

    def describe(self) -> dict[str, Any]:
        """Which devices are on which bus."""
        with self._lock:
            return {o.channel: o.members for o in self._owners.values()}
