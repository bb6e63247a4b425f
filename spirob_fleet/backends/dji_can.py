"""`dji_can`: the cables driven by DJI GM6020 / M2006 (C610) motors over python-can.

A background thread owns the bus: it decodes feedback frames as they come (1 kHz per motor),
counts turns, runs each cable's speed/position loop at `loop_hz`, and sends one current command
frame per frame id (up to 4 motors each). The owner's `poll` only reads the latest state. A motor
silent for `feedback_timeout_s` puts the device in fault, naming the motor; once every motor
answers again the fault can be reset.

Cable units come through each cable's transmission (spirob_fleet.drivetrain.transmission), and the
loops are the drivetrain's CableLoop with the device file's `loop` gains, the code the simulation
runs: length_m = -direction · r · θ_out, tension_n = direction · K_t · I / r (the torque the motor
applies, so it includes friction and spool inertia, as the paper's current-based contact sensing
does).

Without hardware: `backends.dji_can: {interface: virtual, channel: demo, emulate: true}` runs our
motor emulator (spirob_fleet.backends.motor_emulator) on the virtual bus in the same process, so
the same frames flow as on a real bus.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from typing import Any

import can
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from spirob_fleet.backends.can_bus import BusOwners, CanBusOwner
from spirob_fleet.backends.dji_home import home_cables, nearest_turn, restored_home
from spirob_fleet.backends.dji_protocol import (
    MultiTurnCounter,
    ProtocolError,
    bus_conflicts,
    command_slot,
    current_to_raw,
    decode_feedback,
    feedback_id,
    feedback_raw_to_current,
    spec_of,
)
from spirob_fleet.backends.motor_emulator import CableLoad, MotorEmulator
from spirob_fleet.cable.group import CableGroupBase
from spirob_fleet.cable.homing import HomeStore
from spirob_fleet.cable.models import CableMode, CableReading, Lifecycle, SafeAction
from spirob_fleet.device_config import DeviceConfig
from spirob_fleet.drivetrain import CableLoop, Transmission
from spirob_fleet.errors import ConfigError, DeviceFault

COOL_MARGIN_C = 5.0
"""A motor faulted for heat can be reset once this much below its limit."""
HOME_SAVE_EVERY_S = 0.5
"""How often a homed device persists its motors' multi-turn positions (and at close)."""


class DjiCanOptions(BaseModel):
    """`backends.dji_can` in a device file."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    host: str = Field("local", min_length=1, description="the computer the bus is wired to: buses of "
                                                          "different hosts never share frames")
    interface: str = Field("socketcan", description="any python-can interface name")
    channel: str = Field("can0", min_length=1)
    bitrate: int = Field(1_000_000, gt=0, le=1_000_000)
    feedback_timeout_s: float = Field(0.05, gt=0, le=5, description="a motor silent this long → fault")
    loop_hz: float = Field(1000.0, ge=50, le=2000, description="control loop and command rate")
    startup_timeout_s: float = Field(1.0, gt=0, le=30, description="wait for every motor's first frame")
    max_temp_c: float = Field(80.0, gt=0, le=150, description="a GM6020 hotter than this → fault")
    emulate: bool = Field(False, description="run our motor emulator on the virtual bus: demos, no hardware")
    emulator_seed: int = 0

    @model_validator(mode="after")
    def _emulate_virtual_only(self) -> DjiCanOptions:
        if self.emulate and self.interface != "virtual":
            raise ValueError("emulate needs interface: virtual (the emulator never talks to real motors)")
        return self


def parse_options(config: DeviceConfig) -> DjiCanOptions:
    """Validate `backends.dji_can`; ConfigError naming the field otherwise."""
    try:
        return DjiCanOptions.model_validate(config.options_for("dji_can"))
    except ValidationError as exc:
        lines = [
            f"device {config.name!r}: backends.dji_can.{'.'.join(str(p) for p in e['loc'])}: {e['msg']}"
            + ("" if isinstance(e.get("input"), dict) else f" (got {e.get('input')!r})")
            for e in exc.errors()
        ]
        raise ConfigError("\n".join(lines), hint="see DjiCanOptions in spirob_fleet/backends/dji_can.py") \
            from None


def check_bus(config: DeviceConfig) -> None:
    """Refuse cables without a motor or id, and motors whose frames collide on one bus."""
    if config.read_only:
        raise ConfigError(f"device {config.name!r} is read_only; dji_can drives motors",
                          hint="use backend pen_serial for a hand-driven device")
    if config.homing is None:
        raise ConfigError(f"device {config.name!r} drives motors but declares no 'homing'",
                          hint="add e.g. `homing: {method: operator}` (or hard_stop / slack_to_taut); "
                               "see deploy/HARDWARE.md")
    motors = []
    for c in config.cables:
        if c.motor is None or c.bus_id is None:
            raise ConfigError(f"device {config.name!r}: cable {c.name!r} needs 'motor' and 'bus_id'",
                              hint="name the motor (GM6020 or M2006) and its CAN id on the cable")
        motors.append((c.name, c.motor, c.bus_id))
    problems = bus_conflicts(motors)
    if problems:
        raise ConfigError(
            f"device {config.name!r}: these motors cannot share one CAN bus:\n  " + "\n  ".join(problems),
            hint="renumber the motors (GM6020 ids 5–7 with C610 ids 5–8, or C610 ids 1–4 with GM6020 1–4) "
            "or put them on separate buses",
        )


class _Motor:
    """One cable's motor: decoded feedback, turn count, loop and target (guarded by the group lock)."""

    __slots__ = ("base_ticks", "bus_id", "counter", "current_a", "feedback_id", "frame_id", "kind",
                 "last_frame_stamp_s", "last_rx_s", "loop", "mode", "moved_ticks", "name", "output_rad",
                 "restore_ticks", "rpm", "setpoint", "slot", "spec", "speed_rad_s", "temp_c", "transmission")

    def __init__(self, name: str, kind: str, bus_id: int, transmission: Transmission, loop: CableLoop):
        self.name, self.kind, self.spec, self.bus_id = name, kind, spec_of(kind), bus_id
        self.frame_id, self.slot = command_slot(kind, bus_id)
        self.feedback_id = feedback_id(kind, bus_id)
        self.transmission, self.loop = transmission, loop
        self.counter = MultiTurnCounter()
        self.restore_ticks: int | None = None  # the persisted multi-turn position, matched at the first frame
        self.base_ticks = 0  # multi-turn rotor position of the first frame
        self.moved_ticks: int | None = None  # how far the first frame lay from restore_ticks
        self.last_rx_s: float | None = None
        self.last_frame_stamp_s = 0.0
        self.output_rad = self.speed_rad_s = self.current_a = 0.0
        self.rpm = 0
        self.temp_c = math.nan
        self.mode, self.setpoint = CableMode.RELAXED, 0.0

    def rotor_ticks(self) -> int:
        """Multi-turn rotor position (the first frame's angle plus the turns counted since, or the
        persisted position's turn nearest to it)."""
        return self.base_ticks + self.counter.ticks

    def length_m(self) -> float:
        """Raw length (the group's home is subtracted above this)."""
        return self.transmission.length_m(self.output_rad) if self.last_rx_s is not None else math.nan

    def speed_m_s(self) -> float:
        return self.transmission.speed_m_s(self.speed_rad_s) if self.last_rx_s is not None else math.nan

    def tension_n(self) -> float:
        return self.transmission.tension_n(self.current_a) if self.last_rx_s is not None else math.nan


def _make_motor(c: Any, config: DeviceConfig) -> _Motor:
    transmission = c.transmission()
    loop = CableLoop(config.loop, transmission, max_speed_m_s=c.limits.max_speed_m_s,
                     max_tension_n=c.limits.max_tension_n)
    return _Motor(c.name, c.motor, c.bus_id, transmission, loop)


class DjiCanGroup(CableGroupBase):
    """A cable group on one CAN bus of DJI motors."""

    def __init__(self, config: DeviceConfig, owner: CanBusOwner, options: DjiCanOptions, *,
                 emulator: MotorEmulator | None = None) -> None:
        check_bus(config)
        super().__init__(config.group_info())
        self._emulator = emulator
        self._owner, self._options, self._clock = owner, options, owner.clock
        self._motors = [_make_motor(c, config) for c in config.cables]
        self._by_feedback = {m.feedback_id: m for m in self._motors}
        self._lock = threading.Lock()
        self._problem: str | None = None  # silence or heat, seen by the thread; poll makes it a fault
        self._send_error: str | None = None  # set by the thread, consumed by poll
        self._send_error_s = -math.inf
        self._last_stamp_s = 0.0  # the latest frame's timestamp (the interface's clock: kernel rx time)
        self.bad_frames = 0
        assert config.homing is not None  # check_bus refuses a device without
        self._homing = config.homing
        self._store = HomeStore(config.homing.state_path(config.name), config.name)
        self._require_homing(config.homing)
        record = self._store.load()
        if record is not None and len(record.cables) == len(self._motors):
            for m, c in zip(self._motors, record.cables, strict=True):
                m.restore_ticks = c.last_rotor_ticks
        self._saved_s = -math.inf
        self._started_s = self._clock()
        owner.attach(self, loop_hz=options.loop_hz, stall_timeout_s=options.feedback_timeout_s)
        deadline = self._started_s + options.startup_timeout_s
        while self._clock() < deadline and any(m.last_rx_s is None for m in self._motors):
            time.sleep(0.002)
        missing = [m for m in self._motors if m.last_rx_s is None]
        if missing:
            self._fail("no feedback from " + ", ".join(self._describe(m) for m in missing)
                       + f" within {options.startup_timeout_s:g} s of start-up")
        with self._lock:
            moved = [m.moved_ticks for m in self._motors]
        homes, stale = restored_home(record, [m.name for m in self._motors], moved,
                                     self._homing.tolerance_rotor_ticks)
        if homes is not None:
            self._set_home(homes)
        elif stale is not None:
            self._set_home([], problem=stale)

    # --- CableGroupBase hooks (owner thread) ----------------------------------------------------
    def _apply(self, index: int, mode: CableMode, setpoint: float) -> None:
        with self._lock:
            motor = self._motors[index]
            if mode is CableMode.POSITION and not math.isfinite(setpoint):
                setpoint = motor.length_m()
            motor.mode, motor.setpoint = mode, setpoint

    def _advance(self, now_s: float) -> None:
        reason, self._send_error = self._problem or self._send_error, None
        if reason is not None and self._lifecycle is not Lifecycle.FAULT:
            self._fail(reason)
        if self._homed and now_s - self._saved_s >= HOME_SAVE_EVERY_S:
            self._save_home()
            self._saved_s = now_s

    def _on_homed(self) -> None:
        self._save_home()

    def _save_home(self) -> None:
        """Persist the home with every motor's multi-turn position (owner thread)."""
        with self._lock:
            if any(m.last_rx_s is None for m in self._motors):
                return  # a motor never heard has no position to keep
            ticks = [m.rotor_ticks() for m in self._motors]
        cables = home_cables([m.name for m in self._motors], self._home_m, ticks)
        try:
            self._store.save(self._homing.method, cables)
        except OSError as exc:
            if self._lifecycle is not Lifecycle.FAULT:
                self._fail(f"cannot persist the home to {self._store.path}: {exc}")

    def _read(self) -> Sequence[CableReading]:
        with self._lock:
            return [CableReading(m.length_m(), m.speed_m_s(), m.tension_n(), m.current_a, m.temp_c)
                    for m in self._motors]

    def _stamp_s(self) -> float:
        return self._last_stamp_s

    def _check_fault_cleared(self) -> None:
        now = self._clock()
        with self._lock:
            silent = [m for m in self._motors
                      if m.last_rx_s is None or now - m.last_rx_s > self._options.feedback_timeout_s]
            hot = [m for m in self._motors if m.temp_c > self._options.max_temp_c - COOL_MARGIN_C]
            send_failing = now - self._send_error_s <= self._options.feedback_timeout_s
            if not silent and not hot and not send_failing:
                self._problem = None
                return
        if silent:
            why = "still silent: " + ", ".join(self._describe(m) for m in silent)
        elif hot:
            why = "still hot: " + ", ".join(f"{self._describe(m)} at {m.temp_c:.0f} °C" for m in hot)
        else:
            why = "CAN sends still failing"
        raise DeviceFault(f"{self._info.device}: {why}", device=self._info.device,
                          hint="check the motor's power and CAN wiring (CANH/CANL, 120 Ω termination)")

    def reset_fault(self) -> None:
        """fault → inactive once every motor answers again; the cables then take the safe state anew."""
        was_fault = self._lifecycle is Lifecycle.FAULT
        super().reset_fault()
        if was_fault:
            self.make_safe()  # a hold is re-taken where the cables are now, not where they were lost

    def _on_close(self) -> None:
        self._owner.detach(self)  # its slots go to zero; the last device out closes the bus
        if self._homed:
            self._save_home()  # the motors' last positions, for the check when the agent comes back
        if self._emulator is not None:
            self._emulator.close()

    @property
    def loop_overruns(self) -> int:
        """Ticks of its bus that came late because this host stalled."""
        return self._owner.loop_overruns

    @property
    def frames_sent(self) -> int:
        """Command frames its bus has sent (every device's slots merged)."""
        return self._owner.frames_sent

    # --- BusMember: called by the bus owner's thread ----------------------------------------------
    @property
    def device_name(self) -> str:
        return self._info.device

    def bus_motors(self) -> list[tuple[str, str, int]]:
        return [(m.name, m.kind, m.bus_id) for m in self._motors]

    def feedback_ids(self) -> set[int]:
        return set(self._by_feedback)

    def bus_frame(self, msg: can.Message) -> None:
        self._on_frame(msg)

    def bus_send_failed(self, reason: str, now_s: float) -> None:
        self._send_error, self._send_error_s = reason, now_s

    # --- the bus thread -------------------------------------------------------------------------
    @staticmethod
    def _describe(m: _Motor) -> str:
        return f"motor {m.name} ({m.kind} id {m.bus_id}, feedback 0x{m.feedback_id:03X})"

    def _on_frame(self, msg: can.Message) -> None:
        motor = self._by_feedback.get(msg.arbitration_id)
        if motor is None or msg.is_extended_id or msg.is_remote_frame:
            return
        try:
            fb = decode_feedback(motor.kind, msg.data)
        except ProtocolError:
            self.bad_frames += 1
            return
        now = self._clock()
        with self._lock:
            # the frame's own timestamp spaces frames that queued up while this thread was not running
            stamp = msg.timestamp if msg.timestamp > 0 else now
            dt = 0.0 if motor.last_rx_s is None else stamp - motor.last_frame_stamp_s
            motor.last_frame_stamp_s = stamp
            if motor.last_rx_s is None:  # the first frame fixes the multi-turn position
                if motor.restore_ticks is None:
                    motor.base_ticks = fb.angle_ticks
                else:
                    motor.base_ticks, motor.moved_ticks = nearest_turn(fb.angle_ticks, motor.restore_ticks)
            motor.counter.update(fb.angle_ticks, fb.speed_rpm, dt)
            motor.output_rad = motor.transmission.rotor_ticks_to_output_rad(motor.rotor_ticks())
            motor.rpm = fb.speed_rpm
            motor.speed_rad_s = motor.transmission.rotor_rpm_to_output_rad_s(fb.speed_rpm)
            motor.current_a = feedback_raw_to_current(motor.spec, fb.current_raw)
            motor.temp_c = float(fb.temperature_c) if fb.temperature_c is not None else math.nan
            motor.last_rx_s = now
            self._last_stamp_s = max(self._last_stamp_s, stamp)

    def bus_tick(self, now: float, dt_s: float, resumed_s: float) -> dict[int, dict[int, int]]:
        """Run the loops; this device's command slots for the period."""
        frames: dict[int, dict[int, int]] = {}
        with self._lock:
            for m in self._motors:
                frames.setdefault(m.frame_id, {})
                heard_s = max(m.last_rx_s or self._started_s, resumed_s)
                silent = m.last_rx_s is None or now - m.last_rx_s > self._options.feedback_timeout_s
                if silent:
                    if self._problem is None and now - heard_s > self._options.feedback_timeout_s:
                        gap_ms = (now - (m.last_rx_s or self._started_s)) * 1000
                        self._problem = f"{self._describe(m)} silent for {gap_ms:.0f} ms"
                        self._safe_locked()
                    continue  # no current for a motor we cannot see
                if m.temp_c > self._options.max_temp_c and self._problem is None:
                    limit = self._options.max_temp_c
                    self._problem = f"{self._describe(m)} at {m.temp_c:.0f} °C (limit {limit:g} °C)"
                    self._safe_locked()
                if m.mode is CableMode.POSITION and not math.isfinite(m.setpoint):
                    m.setpoint = m.length_m()  # held before it was ever heard: hold where it turns up
                force_n = m.loop.step(m.mode, m.setpoint, m.length_m(), m.speed_m_s(), dt_s)
                current_a = m.transmission.current_a(force_n)
                frames[m.frame_id][m.slot] = current_to_raw(m.spec, current_a)
        return frames

    def _safe_locked(self) -> None:
        """The thread's own immediate safe state on silence; poll then records the fault."""
        for m in self._motors:
            if self._info.safe_action is SafeAction.HOLD and m.last_rx_s is not None:
                m.mode, m.setpoint = CableMode.POSITION, m.length_m()
            else:
                m.mode, m.setpoint = CableMode.RELAXED, 0.0


def create(config: DeviceConfig, buses: BusOwners | None = None) -> DjiCanGroup:
    """Join (or open) the bus named in `backends.dji_can` and start driving the device's motors.

    Devices built with one `buses` share the owner of each bus (spirob_fleet.backends.can_bus); without
    it the device owns its bus alone.
    """
    options = parse_options(config)
    check_bus(config)
    buses = buses if buses is not None else BusOwners()
    emulator = None
    if options.emulate:
        loads = {(c.motor, c.bus_id): CableLoad(spool_radius_m=c.spool_radius_m, direction=c.direction)
                 for c in config.cables}
        emulator = MotorEmulator(options.channel, list(loads), loads=loads, seed=options.emulator_seed)

    def open_bus() -> can.BusABC:
        # only the bus's motors' feedback frames reach this process (the owner sets the filters)
        return can.Bus(interface=options.interface, channel=options.channel, bitrate=options.bitrate)

    try:
        owner = buses.get(options.interface, options.channel, open_bus, options.loop_hz)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        if emulator is not None:
            emulator.close()
        raise ConfigError(
            f"device {config.name!r}: cannot open CAN {options.interface}:{options.channel}: {exc}",
            hint=f"bring the interface up: sudo ip link set {options.channel} up type can bitrate "
            f"{options.bitrate}",
        ) from None
    try:
        return DjiCanGroup(config, owner, options, emulator=emulator)
    except BaseException:
        owner.close_if_unused()
        if emulator is not None:
            emulator.close()
        raise
