"""`pen_serial`: the pen-handle micro gripper, read-only, over a serial line protocol (pyserial).

The gripper's two sliders pull its two cables by hand; its microcontroller reports them. Protocol
(device → host, ASCII, one line per message, `\\n` ended, `\\r\\n` accepted), version 1:

    H spirob-pen <version> <n_sliders>*CS          hello: at start and once a second
    P <seq> <t_ms> <s1_mm> … <sN_mm>*CS            sample: at 100 Hz

`seq` counts samples 0…65535 and wraps (a gap = lost lines); `t_ms` is the device clock in ms
(uint32, wraps); `sK_mm` is slider K's travel from its rest position in mm (decimal); `CS` is two
hex digits, the XOR of every byte between the line's start and `*` (as NMEA). The host never writes.

Without hardware, `backends.pen_serial: {emulate: true}` reads our emulator (pen_emulator.py: a
hand squeezing the sliders in turn) through a pseudo-terminal.

Cable K's length is `m_per_mm · (sK_mm − zero_mm)`. A stream silent for `timeout_s`, or
`max_bad_lines` malformed lines in a row, puts the device in fault, quoting the last line. A
port that disappears (USB pulled out) is a fault too; it is reopened every 0.5 s, so once the
gripper is back (give a stable path such as /dev/serial/by-id/…) the fault can be reset.
"""

from __future__ import annotations

import contextlib
import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import serial
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from spirob_fleet.cable.group import CableGroupBase
from spirob_fleet.cable.models import CableMode, CableReading
from spirob_fleet.device_config import DeviceConfig
from spirob_fleet.errors import ConfigError, DeviceFault, ReadOnlyDevice

if TYPE_CHECKING:
    from spirob_fleet.backends.pen_emulator import PenEmulator

PROTOCOL_VERSION = 1
DEVICE_NAME = "spirob-pen"
MAX_LINE_BYTES = 256
REOPEN_EVERY_S = 0.5


class PenProtocolError(ValueError):
    """A line that is not a valid pen message; the message quotes it."""


@dataclass(frozen=True, slots=True)
class Hello:
    """The device's hello line."""

    version: int
    n_sliders: int


@dataclass(frozen=True, slots=True)
class Sample:
    """One sample line: sequence number, device clock and slider travels."""

    seq: int
    t_ms: int
    sliders_mm: tuple[float, ...]


def checksum(body: str) -> str:
    """Two hex digits: XOR of the body's bytes."""
    x = 0
    for b in body.encode("ascii"):
        x ^= b
    return f"{x:02X}"


def format_line(message: Hello | Sample) -> bytes:
    """The wire form of a message (what the gripper's firmware sends)."""
    if isinstance(message, Hello):
        body = f"H {DEVICE_NAME} {message.version} {message.n_sliders}"
    else:
        body = f"P {message.seq} {message.t_ms} " + " ".join(f"{s:.2f}" for s in message.sliders_mm)
    return f"{body}*{checksum(body)}\n".encode("ascii")


def parse_line(raw: bytes) -> Hello | Sample:
    """Parse one line (without or with its line end); PenProtocolError quoting it if malformed."""
    try:
        line = raw.decode("ascii").rstrip("\r\n")
    except UnicodeDecodeError:
        raise PenProtocolError(f"not ASCII: {raw[:80]!r}") from None
    body, star, cs = line.rpartition("*")
    if not star:
        raise PenProtocolError(f"no checksum: {line[:80]!r}")
    if cs.upper() != checksum(body):
        raise PenProtocolError(f"bad checksum (want {checksum(body)}): {line[:80]!r}")
    fields = body.split(" ")
    try:
        if fields[0] == "H" and len(fields) == 4 and fields[1] == DEVICE_NAME:
            return Hello(int(fields[2]), int(fields[3]))
        if fields[0] == "P" and len(fields) >= 4:
            seq, t_ms = int(fields[1]), int(fields[2])
            sliders = tuple(float(f) for f in fields[3:])
            if 0 <= seq <= 0xFFFF and 0 <= t_ms <= 0xFFFFFFFF and all(math.isfinite(s) for s in sliders):
                return Sample(seq, t_ms, sliders)
    except ValueError:
        pass
    raise PenProtocolError(f"not a pen message: {line[:80]!r}")


class PenSerialOptions(BaseModel):
    """`backends.pen_serial` in a device file."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    port: str | None = Field(None, min_length=1, description="e.g. /dev/ttyACM0 (not with emulate)")
    baudrate: int = Field(115200, gt=0)
    m_per_mm: float = Field(-0.001, description="cable length change per mm of slider travel (signed; "
                            "by default pushing a slider pulls its cable in)")
    zero_mm: float = Field(0.0, description="slider travel where the cable length is 0")
    timeout_s: float = Field(0.1, gt=0, le=10, description="no sample this long → fault")
    max_bad_lines: int = Field(3, ge=1, le=1000, description="malformed lines in a row → fault")

    emulate: bool = Field(False, description="read our pen emulator on a pty: demos, no hardware")

    @model_validator(mode="after")
    def _port_or_emulate(self) -> PenSerialOptions:
        if (self.port is None) == (not self.emulate):
            raise ValueError("give either `port` (the gripper's serial port) or `emulate: true`")
        return self

    @field_validator("m_per_mm")
    @classmethod
    def _nonzero(cls, v: float) -> float:
        if v == 0 or not math.isfinite(v):
            raise ValueError("m_per_mm must be a finite, non-zero number")
        return v


class PenSerialGroup(CableGroupBase):
    """The micro gripper's cables as a read-only cable group."""

    def __init__(self, config: DeviceConfig, port: serial.SerialBase, options: PenSerialOptions, *,
                 reopen: Callable[[], serial.SerialBase] | None = None,
                 emulator: PenEmulator | None = None) -> None:
        super().__init__(config.group_info())
        self._port: serial.SerialBase | None = port
        self._options, self._emulator, self._reopen = options, emulator, reopen
        self._port_name = port.port or "?"
        self._reopen_s = -math.inf
        n = len(config.cables)
        self._lengths_m = [math.nan] * n
        self._speeds_m_s = [math.nan] * n
        self._history: deque[tuple[float, tuple[float, ...]]] = deque(maxlen=6)
        self._buffer = b""
        self._synced = False
        self._last_good_s: float | None = None
        self._last_line = b""
        self._bad_in_row = 0
        self._last_seq: int | None = None
        self._clock_ms: int | None = None
        self._clock_wraps = 0
        self._problem: str | None = None
        self.lost_lines = 0
        self.bad_lines = 0
        self.hello: Hello | None = None

    def _apply(self, index: int, mode: CableMode, setpoint: float) -> None:
        raise ReadOnlyDevice(f"{self._info.device} is read-only", device=self._info.device)

    def _advance(self, now_s: float) -> None:
        if self._last_good_s is None:
            self._last_good_s = now_s  # the first poll starts the silence clock
        if self._port is None:
            self._try_reopen(now_s)
        port = self._port
        if port is None:
            return
        try:
            chunk = port.read(4096)
        except (serial.SerialException, OSError) as exc:
            with contextlib.suppress(serial.SerialException, OSError):
                port.close()
            self._port, self._reopen_s = None, now_s
            self._fail(f"serial port {self._port_name} lost: {exc}")
            return
        self._buffer += chunk
        if not self._synced:  # the port opened mid-line: start at the first full line
            _, newline, rest = self._buffer.partition(b"\n")
            self._buffer, self._synced = (rest, True) if newline else (b"", False)
        *lines, self._buffer = self._buffer.split(b"\n")
        if len(self._buffer) > MAX_LINE_BYTES:
            lines.append(self._buffer)
            self._buffer = b""
        for line in lines:
            self._take(line, now_s)
        if self._problem is None and now_s - self._last_good_s > self._options.timeout_s:
            quoted = self._last_line.decode("ascii", "replace")[:80]
            self._problem = (f"pen stream on {self._port_name} silent for "
                             f"{(now_s - self._last_good_s) * 1000:.0f} ms (last line: {quoted!r})")
        if self._problem is not None:
            self._fail(self._problem)

    def _try_reopen(self, now_s: float) -> None:
        """A lost port (USB pulled out) is reopened every REOPEN_EVERY_S, e.g. when it comes back."""
        if self._reopen is None or now_s - self._reopen_s < REOPEN_EVERY_S:
            return
        self._reopen_s = now_s
        with contextlib.suppress(serial.SerialException, OSError, ValueError):
            self._port = self._reopen()
            self._buffer, self._synced = b"", False

    def _take(self, line: bytes, now_s: float) -> None:
        if not line.strip():
            return
        self._last_line = line
        try:
            msg = parse_line(line)
        except PenProtocolError as exc:
            self.bad_lines += 1
            self._bad_in_row += 1
            if self._bad_in_row >= self._options.max_bad_lines:
                self._problem = f"pen stream on {self._port_name} garbled: {exc}"
            return
        n = len(self._lengths_m)
        if isinstance(msg, Hello):
            self.hello = msg
            if msg.version != PROTOCOL_VERSION or msg.n_sliders != n:
                self._problem = (f"pen on {self._port_name} says {line.decode().strip()!r}: want protocol "
                                 f"{PROTOCOL_VERSION} with {n} sliders")
            return
        if len(msg.sliders_mm) != n:
            got = len(msg.sliders_mm)
            self._problem = f"pen sample has {got} sliders, want {n}: {line.decode().strip()!r}"
            return
        self._bad_in_row = 0
        self._last_good_s = now_s
        if self._last_seq is not None:
            self.lost_lines += (msg.seq - self._last_seq - 1) % 0x10000
        self._last_seq = msg.seq
        if self._clock_ms is not None and msg.t_ms < self._clock_ms:
            self._clock_wraps += 1
        self._clock_ms = msg.t_ms
        stamp_s = (self._clock_wraps * 0x100000000 + msg.t_ms) / 1000.0
        lengths = tuple(self._options.m_per_mm * (s - self._options.zero_mm) for s in msg.sliders_mm)
        self._history.append((stamp_s, lengths))
        self._lengths_m = list(lengths)
        t0, old = self._history[0]
        if stamp_s > t0:
            self._speeds_m_s = [(a - b) / (stamp_s - t0) for a, b in zip(lengths, old, strict=True)]
        elif len(self._history) == 1:
            self._speeds_m_s = [0.0] * n

    def _read(self) -> Sequence[CableReading]:
        return [CableReading(length, speed, math.nan, math.nan)
                for length, speed in zip(self._lengths_m, self._speeds_m_s, strict=True)]

    def _stamp_s(self) -> float:
        return self._history[-1][0] if self._history else 0.0

    def _check_fault_cleared(self) -> None:
        fresh = self._last_good_s is not None and self._now_s - self._last_good_s <= self._options.timeout_s
        hello_ok = self.hello is None or (self.hello.version == PROTOCOL_VERSION
                                          and self.hello.n_sliders == len(self._lengths_m))
        if fresh and self._bad_in_row == 0 and hello_ok:
            self._problem = None
            return
        raise DeviceFault(f"{self._info.device}: still {self._problem or 'no valid samples'}",
                          device=self._info.device, hint="check the gripper's USB cable and firmware")

    def _on_close(self) -> None:
        if self._port is not None:
            self._port.close()
        if self._emulator is not None:
            self._emulator.close()


def parse_options(config: DeviceConfig) -> PenSerialOptions:
    """Validate `backends.pen_serial`; ConfigError naming the field otherwise."""
    try:
        return PenSerialOptions.model_validate(config.options_for("pen_serial"))
    except ValidationError as exc:
        lines = [f"device {config.name!r}: backends.pen_serial.{'.'.join(str(p) for p in e['loc'])}: "
                 f"{e['msg']}" for e in exc.errors()]
        raise ConfigError("\n".join(lines), hint="at least `port:` is needed, e.g. /dev/ttyACM0") from None


def create(config: DeviceConfig) -> PenSerialGroup:
    """Open the gripper's serial port named in `backends.pen_serial` (or start the emulator)."""
    if not config.read_only:
        raise ConfigError(f"device {config.name!r}: pen_serial only reads the gripper",
                          hint="set `read_only: true` in the device file")
    options = parse_options(config)
    emulator = None
    if options.emulate:
        from spirob_fleet.backends.pen_emulator import PenEmulator, squeeze_motion  # it imports this module

        n = len(config.cables)
        emulator = PenEmulator(n_sliders=n, motion=squeeze_motion(n))
    port_name = emulator.port if emulator is not None else options.port
    try:
        port = serial.Serial(port_name, options.baudrate, timeout=0)
    except (serial.SerialException, OSError, ValueError) as exc:
        if emulator is not None:
            emulator.close()
        raise ConfigError(f"device {config.name!r}: cannot open {port_name}: {exc}",
                          hint="is the gripper plugged in? (ls /dev/ttyACM* /dev/ttyUSB*)") from None
    return PenSerialGroup(config, port, options, emulator=emulator,
                          reopen=lambda: serial.Serial(port_name, options.baudrate, timeout=0))
