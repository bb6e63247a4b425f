"""DJI CAN frames: exact byte layouts (ARCHITECTURE.md), round trips, turn counting, bus conflicts."""

from __future__ import annotations

import numpy as np
import pytest

from spirob_fleet.backends.dji_protocol import (
    Feedback,
    MultiTurnCounter,
    ProtocolError,
    bus_conflicts,
    command_slot,
    current_to_raw,
    decode_command,
    decode_feedback,
    encode_command,
    encode_feedback,
    feedback_id,
    feedback_raw_to_current,
    raw_to_current,
    voltage_slot,
)
from spirob_fleet.motors import GM6020, M2006


@pytest.mark.parametrize(("kind", "bus_id", "frame", "slot"), [
    ("M2006", 1, 0x200, 0), ("M2006", 4, 0x200, 3), ("M2006", 5, 0x1FF, 0), ("M2006", 8, 0x1FF, 3),
    ("GM6020", 1, 0x1FE, 0), ("GM6020", 4, 0x1FE, 3), ("GM6020", 5, 0x2FE, 0), ("GM6020", 7, 0x2FE, 2),
])
def test_command_frame_ids_and_slots(kind: str, bus_id: int, frame: int, slot: int) -> None:
    assert command_slot(kind, bus_id) == (frame, slot)


def test_feedback_ids() -> None:
    assert [feedback_id("M2006", i) for i in range(1, 9)] == list(range(0x201, 0x209))
    assert [feedback_id("GM6020", i) for i in range(1, 8)] == list(range(0x205, 0x20C))
    assert voltage_slot(1) == (0x1FF, 0) and voltage_slot(6) == (0x2FF, 1)


@pytest.mark.parametrize(("kind", "bus_id"), [("GM6020", 8), ("GM6020", 0), ("M2006", 9), ("M3508", 1)])
def test_ids_the_protocol_has_no_place_for(kind: str, bus_id: int) -> None:
    with pytest.raises(ProtocolError):
        command_slot(kind, bus_id)


def test_current_scales_and_clamping() -> None:
    assert current_to_raw(M2006, 10.0) == 10000 and current_to_raw(M2006, -10.0) == -10000
    assert current_to_raw(M2006, 25.0) == 10000  # clamped to the C610's range
    assert current_to_raw(M2006, 1.0) == 1000
    assert current_to_raw(GM6020, 3.0) == 16384 and current_to_raw(GM6020, -4.0) == -16384
    assert current_to_raw(GM6020, 1.5) == 8192
    assert raw_to_current(GM6020, 16384) == pytest.approx(3.0)
    assert feedback_raw_to_current(M2006, -2500) == pytest.approx(-2.5)


def test_command_frame_bytes_are_big_endian_int16_slots() -> None:
    data = encode_command({0: 1000, 1: -1000, 3: 16384})
    assert data == bytes([0x03, 0xE8, 0xFC, 0x18, 0x00, 0x00, 0x40, 0x00])
    assert decode_command(data) == (1000, -1000, 0, 16384)
    assert encode_command({}) == bytes(8)


def test_bad_command_frames() -> None:
    with pytest.raises(ProtocolError):
        encode_command({4: 1})
    with pytest.raises(ProtocolError):
        encode_command({0: 40000})
    with pytest.raises(ProtocolError):
        decode_command(bytes(7))


def test_gm6020_feedback_layout() -> None:
    # angle 8191, 1000 rpm, current -1000, 45 °C, reserved
    data = bytes([0x1F, 0xFF, 0x03, 0xE8, 0xFC, 0x18, 45, 0x00])
    assert decode_feedback("GM6020", data) == Feedback(8191, 1000, -1000, 45)
    assert encode_feedback("GM6020", Feedback(8191, 1000, -1000, 45)) == data


def test_c610_feedback_layout_has_no_temperature() -> None:
    data = bytes([0x10, 0x00, 0xFF, 0x38, 0x01, 0xF4, 0x00, 0x00])  # angle 4096, −200 rpm, 500
    assert decode_feedback("M2006", data) == Feedback(4096, -200, 500, None)
    assert encode_feedback("M2006", Feedback(4096, -200, 500, 77)) == data  # C610: no temperature byte


def test_feedback_round_trips() -> None:
    rng = np.random.default_rng(11)
    for kind in ("GM6020", "M2006"):
        for _ in range(200):
            fb = Feedback(int(rng.integers(0, 8192)), int(rng.integers(-32768, 32768)),
                          int(rng.integers(-16384, 16385)),
                          int(rng.integers(0, 256)) if kind == "GM6020" else None)
            assert decode_feedback(kind, encode_feedback(kind, fb)) == fb


def test_malformed_feedback() -> None:
    with pytest.raises(ProtocolError):
        decode_feedback("GM6020", bytes(6))
    with pytest.raises(ProtocolError):
        decode_feedback("M2006", bytes([0x20, 0x00]) + bytes(6))  # angle 8192 is past one turn
    with pytest.raises(ProtocolError):
        encode_feedback("M2006", Feedback(9000, 0, 0, None))


def test_multi_turn_counting_across_the_wrap() -> None:
    counter = MultiTurnCounter()
    angle, total = 8000, 0
    counter.update(angle, 0.0, 0.0)
    for _ in range(50):  # 50 steps of +700 ticks: over four turns forward, wrapping at 8192
        angle = (angle + 700) % 8192
        total += 700
        assert counter.update(angle, 0.0, 0.001) == total
    for _ in range(80):  # then backwards past the start
        angle = (angle - 900) % 8192
        total -= 900
        assert counter.update(angle, 0.0, 0.001) == total
    assert total < 0


def test_reported_speed_picks_the_turn_when_a_frame_is_lost() -> None:
    # 5000 ticks between two readings is more than half a turn: the angle alone says −3192.
    guess = MultiTurnCounter()
    guess.update(0, 0.0, 0.0)
    assert guess.update(5000, 0.0, 0.002) == -3192
    counted = MultiTurnCounter()
    counted.update(0, 0.0, 0.0)
    rpm = 5000 / 8192 / 0.002 * 60  # what the motor reports at that speed
    assert counted.update(5000, rpm, 0.002) == 5000
    # an M2006 rotor at full speed (18000 rpm) with 4 frames lost: 1.5 turns between readings
    rpm = 18000.0
    ticks = round(rpm / 60 * 8192 * 0.005)
    assert counted.update((5000 + ticks) % 8192, rpm, 0.005) == 5000 + ticks


@pytest.mark.parametrize(("motors", "ok"), [
    ([("a", "GM6020", 1), ("b", "GM6020", 2)], True),
    ([("a", "M2006", 1), ("b", "M2006", 8)], True),
    ([("a", "GM6020", 1), ("b", "M2006", 1)], True),  # 0x205 vs 0x201, 0x1FE vs 0x200
    ([("a", "GM6020", 5), ("b", "M2006", 5)], True),  # GM6020 5–7 use 0x2FE/0x2FF and 0x209–0x20B
    ([("a", "GM6020", 2), ("b", "M2006", 7)], False),  # GM6020 1–4 read 0x1FF as voltage
    ([("a", "GM6020", 1), ("b", "M2006", 5)], False),  # and both answer on 0x205
    ([("a", "M2006", 3), ("b", "M2006", 3)], False),
    ([("a", "GM6020", 8)], False),
])
def test_bus_conflicts(motors: list[tuple[str, str, int]], ok: bool) -> None:
    problems = bus_conflicts(motors)
    assert (problems == []) is ok
    if not ok:
        assert any("a" in p or "b" in p for p in problems)
