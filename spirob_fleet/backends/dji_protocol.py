"""CAN frames of the DJI motors: GM6020 and M2006 through the C610 driver (encode and decode).

Every frame is 8 bytes of big-endian int16 words, 1 Mbit/s, standard 11-bit ids.

Command frames (host → drivers), one int16 slot per motor, slot = (id - 1) % 4, bytes 2*slot..2*slot+1:
    C610   current  0x200 ids 1–4, 0x1FF ids 5–8     −10000…10000 ↔ −10…10 A
    GM6020 current  0x1FE ids 1–4, 0x2FE ids 5–7     −16384…16384 ↔ −3…3 A
    GM6020 voltage  0x1FF ids 1–4, 0x2FF ids 5–7     −25000…25000 (listened to even in current mode)
Feedback frames (driver → host), 1 kHz each:
    C610   0x200+id   [angle u16 0…8191][rotor speed rpm i16][torque current i16][0 0]
    GM6020 0x204+id   [angle u16 0…8191][speed rpm i16][torque current i16][temperature u8 °C][0]
GM6020 ids 1–4 listen to 0x1FF (voltage) and answer on 0x205–0x208, exactly the C610 ids 5–8's
command and feedback ids: one bus must not carry both (`bus_conflicts`).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from spirob_fleet.motors import ENCODER_TICKS, GM6020, M2006, MotorSpec

FRAME_BYTES = 8
GM6020_MAX_ID = 7
C610_MAX_ID = 8
GM6020_VOLTAGE_FULL_SCALE = 25000

_WORDS = struct.Struct(">4h")
_FEEDBACK = struct.Struct(">Hhh2B")


class ProtocolError(ValueError):
    """A frame or a motor id the DJI protocol has no place for."""


@dataclass(frozen=True, slots=True)
class Feedback:
    """One decoded feedback frame; `temperature_c` is None where the driver does not report it."""

    angle_ticks: int
    speed_rpm: int
    current_raw: int
    temperature_c: int | None


def spec_of(kind: str) -> MotorSpec:
    """The motor spec for a kind name ('GM6020' or 'M2006')."""
    if kind == GM6020.name:
        return GM6020
    if kind == M2006.name:
        return M2006
    raise ProtocolError(f"unknown DJI motor kind {kind!r} (known: GM6020, M2006)")


def _check_id(kind: str, bus_id: int) -> None:
    top = GM6020_MAX_ID if kind == GM6020.name else C610_MAX_ID
    spec_of(kind)
    if not 1 <= bus_id <= top:
        raise ProtocolError(f"{kind} bus id must be 1…{top}, got {bus_id}")


def command_slot(kind: str, bus_id: int) -> tuple[int, int]:
    """(frame id, slot 0–3) of the current command for one motor."""
    _check_id(kind, bus_id)
    if kind == GM6020.name:
        return (0x1FE if bus_id <= 4 else 0x2FE), (bus_id - 1) % 4
    return (0x200 if bus_id <= 4 else 0x1FF), (bus_id - 1) % 4


def voltage_slot(bus_id: int) -> tuple[int, int]:
    """(frame id, slot) of a GM6020's voltage command (the motor listens to it in every mode)."""
    _check_id(GM6020.name, bus_id)
    return (0x1FF if bus_id <= 4 else 0x2FF), (bus_id - 1) % 4


def feedback_id(kind: str, bus_id: int) -> int:
    """Frame id of one motor's feedback."""
    _check_id(kind, bus_id)
    return (0x204 if kind == GM6020.name else 0x200) + bus_id


def current_to_raw(spec: MotorSpec, current_a: float) -> int:
    """Command units for a current, rounded and clamped to the driver's full scale."""
    raw = round(current_a / spec.max_current_a * spec.current_cmd_full_scale)
    return max(-spec.current_cmd_full_scale, min(spec.current_cmd_full_scale, raw))


def raw_to_current(spec: MotorSpec, raw: int) -> float:
    """Amperes of a command-frame value."""
    return raw * spec.max_current_a / spec.current_cmd_full_scale


def feedback_raw_to_current(spec: MotorSpec, raw: int) -> float:
    """Amperes of a feedback-frame torque current."""
    return raw * spec.max_current_a / spec.current_feedback_full_scale


def current_to_feedback_raw(spec: MotorSpec, current_a: float) -> int:
    """Feedback units for a current (the emulator's side), rounded and clamped to int16."""
    raw = round(current_a / spec.max_current_a * spec.current_feedback_full_scale)
    return max(-32768, min(32767, raw))


def encode_command(slots: dict[int, int]) -> bytes:
    """An 8-byte command frame from {slot: raw int16}; absent slots are 0."""
    words = [0, 0, 0, 0]
    for slot, raw in slots.items():
        if not 0 <= slot <= 3:
            raise ProtocolError(f"command slot must be 0…3, got {slot}")
        if not -32768 <= raw <= 32767:
            raise ProtocolError(f"command value {raw} does not fit an int16")
        words[slot] = raw
    return _WORDS.pack(*words)


def decode_command(data: bytes | bytearray) -> tuple[int, int, int, int]:
    """The four int16 slots of a command frame."""
    if len(data) != FRAME_BYTES:
        raise ProtocolError(f"a DJI command frame has 8 bytes, got {len(data)}")
    return _WORDS.unpack(bytes(data))


def encode_feedback(kind: str, fb: Feedback) -> bytes:
    """An 8-byte feedback frame as the driver sends it (the emulator's side)."""
    spec_of(kind)
    if not 0 <= fb.angle_ticks < ENCODER_TICKS:
        raise ProtocolError(f"angle must be 0…{ENCODER_TICKS - 1}, got {fb.angle_ticks}")
    temp = 0
    if kind == GM6020.name and fb.temperature_c is not None:
        temp = max(0, min(255, fb.temperature_c))
    return _FEEDBACK.pack(fb.angle_ticks, fb.speed_rpm, fb.current_raw, temp, 0)


def decode_feedback(kind: str, data: bytes | bytearray) -> Feedback:
    """Decode one feedback frame of a motor of `kind`; ProtocolError for a malformed one."""
    spec = spec_of(kind)
    if len(data) != FRAME_BYTES:
        raise ProtocolError(f"a DJI feedback frame has 8 bytes, got {len(data)}")
    angle, rpm, current, temp, _ = _FEEDBACK.unpack(bytes(data))
    if angle >= ENCODER_TICKS:
        raise ProtocolError(f"feedback angle {angle} is outside 0…{ENCODER_TICKS - 1}")
    return Feedback(angle, rpm, current, temp if spec.reports_temperature else None)


def bus_conflicts(motors: list[tuple[str, str, int]]) -> list[str]:
    """Why these (name, kind, bus id) motors cannot share one bus; empty if they can."""
    problems: list[str] = []
    seen: dict[int, str] = {}
    for name, kind, bus_id in motors:
        try:
            fid = feedback_id(kind, bus_id)
        except ProtocolError as exc:
            problems.append(f"{name}: {exc}")
            continue
        if fid in seen:
            problems.append(f"{name} ({kind} id {bus_id}) and {seen[fid]} both answer on frame 0x{fid:03X}")
        seen[fid] = f"{name} ({kind} id {bus_id})"
    gm_low = [f"{n} (GM6020 id {i})" for n, k, i in motors if k == GM6020.name and 1 <= i <= 4]
    c610_high = [f"{n} (M2006/C610 id {i})" for n, k, i in motors if k == M2006.name and 5 <= i <= 8]
    if gm_low and c610_high:
        problems.append(
            f"{', '.join(gm_low)} share frames 0x1FF/0x205–0x208 with {', '.join(c610_high)}: a GM6020 "
            "id 1–4 reads C610 id 5–8 commands as voltage commands"
        )
    return problems


class MultiTurnCounter:
    """Counts rotor turns from 0…8191 angles; the reported speed picks the turn when frames are lost."""

    __slots__ = ("_last", "ticks")

    def __init__(self) -> None:
        self._last: int | None = None
        self.ticks = 0
        """Rotor ticks since the first angle (8192 per rotor turn, signed)."""

    def update(self, angle_ticks: int, speed_rpm: float, dt_s: float) -> int:
        """Add one angle reading taken `dt_s` after the previous one; returns the total ticks."""
        if self._last is None:
            self._last = angle_ticks
            return self.ticks
        predicted = speed_rpm / 60.0 * ENCODER_TICKS * max(dt_s, 0.0)
        raw = (angle_ticks - self._last) % ENCODER_TICKS  # 0…8191
        turns = round((predicted - raw) / ENCODER_TICKS)
        self.ticks += raw + turns * ENCODER_TICKS
        self._last = angle_ticks
        return self.ticks
