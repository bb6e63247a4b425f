"""The DJI motor emulator, stepped by hand: determinism, the load's equilibrium, driver timeouts."""

from __future__ import annotations

import uuid
from collections.abc import Iterator

import can
import pytest

from spirob_fleet.backends.dji_protocol import (
    MultiTurnCounter,
    command_slot,
    current_to_raw,
    decode_feedback,
    encode_command,
    feedback_id,
)
from spirob_fleet.backends.motor_emulator import CableLoad, MotorEmulator
from spirob_fleet.motors import ENCODER_TICKS, GM6020, M2006

TWO_PI = 6.283185307179586


@pytest.fixture
def channel() -> str:
    return f"emu-{uuid.uuid4().hex}"


@pytest.fixture
def host(channel: str) -> Iterator[can.BusABC]:
    bus = can.Bus(interface="virtual", channel=channel)
    yield bus
    bus.shutdown()


def send_current(bus: can.BusABC, kind: str, bus_id: int, current_a: float) -> None:
    spec = GM6020 if kind == "GM6020" else M2006
    frame, slot = command_slot(kind, bus_id)
    bus.send(can.Message(arbitration_id=frame, data=encode_command({slot: current_to_raw(spec, current_a)}),
                         is_extended_id=False))


def drain(bus: can.BusABC) -> list[can.Message]:
    out = []
    while (msg := bus.recv(timeout=0.0)) is not None:
        out.append(msg)
    return out


def run(emulator: MotorEmulator, host: can.BusABC, kind: str, current_a: float, ticks: int) -> list[bytes]:
    frames = []
    for _ in range(ticks):
        send_current(host, kind, 1, current_a)
        emulator.tick()
        frames += [bytes(m.data) for m in drain(host)]
    return frames


def test_same_seed_same_frames(host: can.BusABC, channel: str) -> None:
    other_channel = f"{channel}-b"
    other_host = can.Bus(interface="virtual", channel=other_channel)
    a = MotorEmulator(channel, [("M2006", 1)], seed=5, start=False)
    b = MotorEmulator(other_channel, [("M2006", 1)], seed=5, start=False)
    c = MotorEmulator(f"{channel}-c", [("M2006", 1)], seed=6, start=False)
    try:
        frames_a = run(a, host, "M2006", 1.5, 300)
        frames_b = run(b, other_host, "M2006", 1.5, 300)
        assert frames_a == frames_b and len(frames_a) == 300
        third_host = can.Bus(interface="virtual", channel=f"{channel}-c")
        frames_c = run(c, third_host, "M2006", 1.5, 300)
        third_host.shutdown()
        assert frames_c != frames_a  # another seed: other encoder offset and current noise
        assert a.motor(("M2006", 1)).length_m < -0.005  # 1.5 A pulled the cable in
    finally:
        for e in (a, b, c):
            e.close()
        other_host.shutdown()


@pytest.mark.parametrize(("kind", "current_a"), [("GM6020", 0.4), ("M2006", 1.5)])
def test_constant_current_settles_where_torque_balances_the_load(host: can.BusABC, channel: str, kind: str,
                                                                   current_a: float) -> None:
    spec = GM6020 if kind == "GM6020" else M2006
    load = CableLoad(spool_radius_m=0.015, preload_n=3.0, stiffness_n_m=200.0)
    with MotorEmulator(channel, [(kind, 1)], loads=load, seed=1, current_noise_a=0.0, start=False) as emu:
        run(emu, host, kind, current_a, 3000)
        m = emu.motor((kind, 1))
        pull_n = spec.torque_constant_nm_a * current_a / load.spool_radius_m
        band_n = spec.friction_nm / load.spool_radius_m
        assert abs(m.speed_rad_s) < 1e-3
        assert abs(pull_n - m.tension_n) <= band_n + 1e-9  # statics: K_t I = r T ± friction
        expected_m = -(pull_n - load.preload_n) / load.stiffness_n_m
        assert m.length_m == pytest.approx(expected_m, abs=band_n / load.stiffness_n_m + 1e-6)


def test_feedback_frames_carry_the_true_angle(host: can.BusABC, channel: str) -> None:
    with MotorEmulator(channel, [("M2006", 3)], seed=2, current_noise_a=0.0, start=False) as emu:
        counter = MultiTurnCounter()
        first_rad = None
        for _ in range(800):
            send_current(host, "M2006", 3, 2.0)
            emu.tick()
            for msg in drain(host):
                assert msg.arbitration_id == feedback_id("M2006", 3)
                fb = decode_feedback("M2006", msg.data)
                counter.update(fb.angle_ticks, fb.speed_rpm, 0.001)
            if first_rad is None:  # the count starts at the first frame
                first_rad = emu.motor(("M2006", 3)).angle_rad * M2006.gear_ratio
        rotor_rad = counter.ticks / ENCODER_TICKS * TWO_PI
        true_rad = emu.motor(("M2006", 3)).angle_rad * M2006.gear_ratio - first_rad
        assert abs(true_rad) > 3 * TWO_PI  # several rotor turns: the count crossed the wrap
        assert rotor_rad == pytest.approx(true_rad, abs=2 * TWO_PI / ENCODER_TICKS)


def test_stale_command_drops_to_zero_current(host: can.BusABC, channel: str) -> None:
    with MotorEmulator(channel, [("GM6020", 1)], seed=0, start=False) as emu:
        run(emu, host, "GM6020", 0.05, 10)  # too little to move the loaded spool: no back EMF
        assert emu.motor(("GM6020", 1)).current_a == pytest.approx(0.05, abs=1e-3)
        for _ in range(90):
            emu.tick()
        assert emu.motor(("GM6020", 1)).current_a > 0  # within the driver's 100 ms
        for _ in range(20):
            emu.tick()
        assert emu.motor(("GM6020", 1)).current_a == 0.0


def test_silent_motor_sends_nothing_and_ignores_commands(host: can.BusABC, channel: str) -> None:
    with MotorEmulator(channel, [("GM6020", 1), ("GM6020", 2)], seed=0, start=False) as emu:
        emu.set_silent(("GM6020", 2))
        send_current(host, "GM6020", 2, 1.0)
        emu.tick()
        ids = {m.arbitration_id for m in drain(host)}
        assert ids == {feedback_id("GM6020", 1)}
        assert emu.motor(("GM6020", 2)).current_a == 0.0
        emu.set_silent(("GM6020", 2), False)
        emu.tick()
        assert {m.arbitration_id for m in drain(host)} == {0x205, 0x206}
