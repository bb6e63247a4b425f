"""The dji_can backend against the motor emulator on python-can's virtual bus."""

from __future__ import annotations

import math
import re
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import can
import pytest
from dji_rig import run

from spirob_fleet.backends import dji_can
from spirob_fleet.backends.can_bus import CanBusOwner
from spirob_fleet.backends.dji_protocol import decode_command
from spirob_fleet.backends.motor_emulator import CableLoad, MotorEmulator
from spirob_fleet.cable import CableCommand, CableMode, Lifecycle
from spirob_fleet.device_config import DeviceConfig, load_device_file
from spirob_fleet.errors import ConfigError, DeviceFault
from spirob_fleet.motors import GM6020, M2006

COMMAND_IDS = {0x200, 0x1FF, 0x1FE, 0x2FE, 0x2FF}
DEVICES = Path(__file__).resolve().parents[2] / "devices"


def config(cables: list[dict[str, Any]], *, default_timeout: bool = False, **options: Any) -> DeviceConfig:
    """A device on a fresh virtual channel; a 0.5 s silence timeout unless the default (50 ms) is asked
    for, so that tests about something else do not fault when a loaded machine stalls this process."""
    opts: dict[str, Any] = {"interface": "virtual", "channel": f"dji-{uuid.uuid4().hex}"}
    if not default_timeout:
        opts["feedback_timeout_s"] = 0.5
    opts.update(options)
    return DeviceConfig.model_validate({"name": "arm", "kind": "cable_group", "design": "fig3_planar",
                                        "backend": "dji_can", "backends": {"dji_can": opts},
                                        "homing": {"method": "operator"}, "cables": cables})


def ready(group: dji_can.DjiCanGroup) -> None:
    """Home (the arm starts straight: the operator confirms it) and activate."""
    group.home(confirm_straight=True)
    group.activate()


def cable(name: str, motor: str, bus_id: int, **extra: Any) -> dict[str, Any]:
    limits = {"min_length_m": -0.2, "max_length_m": 0.2, "max_speed_m_s": 0.3, "max_tension_n": 60.0}
    return {"name": name, "motor": motor, "bus_id": bus_id, "limits": limits, **extra}


@contextmanager
def rig(cfg: DeviceConfig, *, silent_at_start: tuple[str, int] | None = None) -> Iterator[
        tuple[dji_can.DjiCanGroup, MotorEmulator]]:
    keys = [(c.motor, c.bus_id) for c in cfg.cables]
    loads = {(c.motor, c.bus_id): CableLoad(spool_radius_m=c.spool_radius_m, direction=c.direction)
             for c in cfg.cables}
    emulator = MotorEmulator(cfg.backends["dji_can"]["channel"], keys, loads=loads, seed=4)
    if silent_at_start:
        emulator.set_silent(silent_at_start)
    try:
        group = dji_can.create(cfg)
        try:
            yield group, emulator
        finally:
            group.close()
    finally:
        emulator.close()


# --- device-file checks ----------------------------------------------------------------------------
@pytest.mark.parametrize(("options", "field"), [
    ({"loop_hz": 5}, "loop_hz"), ({"feedback_timeout_s": -1}, "feedback_timeout_s"),
    ({"bitrat": 500000}, "bitrat"), ({"bitrate": 2_000_000}, "bitrate"),
])
def test_bad_options_name_the_field(options: dict[str, Any], field: str) -> None:
    with pytest.raises(ConfigError, match=rf"backends\.dji_can\.{field}"):
        dji_can.create(config([cable("a", "GM6020", 1)], **options))


def test_gm6020_low_ids_and_c610_high_ids_on_one_bus_are_refused() -> None:
    cfg = config([cable("left", "GM6020", 2), cable("right", "M2006", 7)])
    with pytest.raises(ConfigError, match=r"left \(GM6020 id 2\).*right \(M2006/C610 id 7\)"):
        dji_can.create(cfg)


def test_two_motors_with_one_id_are_refused() -> None:
    with pytest.raises(ConfigError, match="0x203"):
        dji_can.create(config([cable("a", "M2006", 3), cable("b", "M2006", 3)]))


def test_gm6020_id_8_is_refused() -> None:
    with pytest.raises(ConfigError, match="1…7"):
        dji_can.create(config([cable("a", "GM6020", 8)]))


def test_cable_without_bus_id_is_refused() -> None:
    with pytest.raises(ConfigError, match="bus_id"):
        dji_can.create(config([{"name": "a", "motor": "M2006"}]))


def test_unknown_interface_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="cannot open CAN"):
        dji_can.create(config([cable("a", "M2006", 1)], interface="no_such_interface"))


def test_project_device_files_pass_the_bus_checks() -> None:
    files = [p for p in sorted(DEVICES.glob("*.yaml")) if "dji_can" in p.read_text()]
    if not files:
        pytest.skip("no device files with a dji_can section yet")
    for path in files:
        cfg = load_device_file(path)
        dji_can.parse_options(cfg)
        dji_can.check_bus(cfg)
        for c in cfg.cables:  # each limit is one the motor can reach on its spool (the paper's 100 / 60 N)
            spec = GM6020 if c.motor == "GM6020" else M2006
            assert spec.torque_constant_nm_a * spec.max_current_a / c.spool_radius_m >= c.limits.max_tension_n
            assert spec.max_speed_rpm * 2 * math.pi / 60 * c.spool_radius_m >= c.limits.max_speed_m_s


def test_emulate_is_for_the_virtual_bus_only() -> None:
    with pytest.raises(ConfigError, match="emulate needs interface: virtual"):
        dji_can.create(config([cable("a", "M2006", 1)], interface="socketcan", emulate=True))


def test_emulated_device_runs_from_its_file_alone() -> None:
    cfg = config([cable("left", "GM6020", 1), cable("right", "GM6020", 2, direction=-1)], emulate=True)
    group = dji_can.create(cfg)
    try:
        ready(group)
        target = run(group, 0.1).cables[0].length_m - 0.02
        group.command([CableCommand(cable="left", mode=CableMode.POSITION, setpoint=target)])
        state = run(group, 1.5)
        assert state.lifecycle is Lifecycle.ACTIVE
        assert state.cables[0].length_m == pytest.approx(target, abs=0.001)
    finally:
        group.close()
    assert not [t for t in threading.enumerate() if t.name in ("motor-emulator", "dji_can:arm")]


# --- cable units -----------------------------------------------------------------------------------
@pytest.mark.parametrize(("motor", "radius_m", "direction"), [
    ("GM6020", 0.005, 1), ("GM6020", 0.015, -1), ("M2006", 0.012, 1), ("M2006", 0.01, -1),
])
def test_length_and_tension_follow_the_spool(motor: str, radius_m: float, direction: int) -> None:
    spec = GM6020 if motor == "GM6020" else M2006
    cfg = config([cable("c", motor, 1, spool_radius_m=radius_m, direction=direction)])
    with rig(cfg) as (group, emu):
        ready(group)
        start = run(group, 0.2).cables[0]
        emu_start = emu.motor((motor, 1))
        target = start.length_m - 0.06  # GM6020 on 5 mm: 1.9 turns; M2006: 20+ rotor turns
        group.command([CableCommand(cable="c", mode=CableMode.POSITION, setpoint=target)])
        end = run(group, 1.0).cables[0]
        for _ in range(20):  # a loaded machine slows the loop: allow up to 2 s more
            if abs(end.length_m - target) < 0.001 and abs(end.speed_m_s) < 0.002:
                break
            end = run(group, 0.1).cables[0]
        run(group, 0.1)
        end = run(group, 0.0).cables[0]
        emu_end = emu.motor((motor, 1))
        assert end.length_m == pytest.approx(target, abs=0.001)
        moved_true_m = emu_end.length_m - emu_start.length_m
        assert end.length_m - start.length_m == pytest.approx(moved_true_m, abs=2e-5)
        assert emu_end.angle_rad * direction > 0  # pulling in turned the motor the configured way
        # the current-based tension of a still spool is the cable's within friction / radius
        # (plus 3 σ of the emulator's current noise, averaged over 10 readings)
        estimates = [run(group, 0.01).cables[0].tension_n for _ in range(10)]
        noise_n = 3 * 0.005 * spec.torque_constant_nm_a / radius_m / 10**0.5
        true_n = emu.motor((motor, 1)).tension_n
        assert abs(sum(estimates) / 10 - true_n) <= spec.friction_nm / radius_m + noise_n
        assert end.motor_current_a * direction > 0


def test_contact_shows_as_a_rise_in_current_at_constant_speed() -> None:
    cfg = config([cable("c", "GM6020", 1)])
    with rig(cfg) as (group, emu):
        ready(group)
        group.command([CableCommand(cable="c", mode=CableMode.SPEED, setpoint=-0.01)])
        run(group, 0.3)
        free = [run(group, 0.01).cables[0].tension_n for _ in range(10)]
        emu.set_resistance(("GM6020", 1), 8.0)
        run(group, 0.3)
        touching = [run(group, 0.01).cables[0].tension_n for _ in range(10)]
        # the load's spring adds k·v·t over the 0.4 s between the two windows: 200 N/m · 0.004 m
        rise_n = sum(touching) / 10 - sum(free) / 10 - 0.8
        assert rise_n == pytest.approx(8.0, abs=1.5)


# --- frames ----------------------------------------------------------------------------------------
def test_commands_are_batched_one_frame_per_frame_id() -> None:
    cfg = config([cable("a", "GM6020", 1), cable("b", "GM6020", 2), cable("c", "GM6020", 5)])
    listener = can.Bus(interface="virtual", channel=cfg.backends["dji_can"]["channel"])
    try:
        with rig(cfg) as (group, _):
            ready(group)
            group.command([CableCommand(cable=n, mode=CableMode.FORCE, setpoint=5.0) for n in "abc"])
            run(group, 0.05)
            while listener.recv(timeout=0.0) is not None:
                pass
            run(group, 0.05)
            commands = []
            while (msg := listener.recv(timeout=0.0)) is not None:
                if msg.arbitration_id in COMMAND_IDS:
                    commands.append((msg.arbitration_id, decode_command(msg.data)))
        assert {fid for fid, _ in commands} == {0x1FE, 0x2FE}
        expected = round(5.0 * 0.015 / GM6020.torque_constant_nm_a / 3.0 * 16384)
        for fid, words in commands:
            assert words == ((expected, expected, 0, 0) if fid == 0x1FE else (expected, 0, 0, 0))
        assert sum(fid == 0x1FE for fid, _ in commands) >= 2
    finally:
        listener.shutdown()


def test_close_leaves_the_motors_without_torque() -> None:
    cfg = config([cable("a", "M2006", 1)])
    listener = can.Bus(interface="virtual", channel=cfg.backends["dji_can"]["channel"])
    try:
        with rig(cfg) as (group, _):
            ready(group)
            group.command([CableCommand(cable="a", mode=CableMode.FORCE, setpoint=10.0)])
            run(group, 0.05)
        frames = []
        while (msg := listener.recv(timeout=0.0)) is not None:
            if msg.arbitration_id == 0x200:
                frames.append(decode_command(msg.data))
        assert frames[-2][0] > 0 and frames[-1] == (0, 0, 0, 0)
    finally:
        listener.shutdown()


# --- silence ---------------------------------------------------------------------------------------
def test_a_motor_silent_for_50_ms_faults_naming_it_and_recovers() -> None:
    cfg = config([cable("left", "GM6020", 1), cable("right", "GM6020", 2, direction=-1)],
                 default_timeout=True)
    with rig(cfg) as (group, emu):
        assert "feedback_timeout_s" not in cfg.backends["dji_can"]
        assert dji_can.DjiCanOptions().feedback_timeout_s == 0.05  # the default is what runs here
        ready(group)
        assert run(group, 0.3).lifecycle is Lifecycle.ACTIVE
        emu.set_silent(("GM6020", 2))
        silenced = time.monotonic()
        state = group.poll(time.monotonic())
        while state.lifecycle is not Lifecycle.FAULT and time.monotonic() - silenced < 2.0:
            time.sleep(0.002)
            state = group.poll(time.monotonic())
        assert state.lifecycle is Lifecycle.FAULT
        assert "motor right (GM6020 id 2, feedback 0x206) silent for" in state.fault
        gap_ms = int(re.search(r"silent for (\d+) ms", state.fault).group(1))
        assert gap_ms >= 50  # counted from its last frame, which came a little before set_silent
        assert state.modes == (CableMode.POSITION, CableMode.POSITION)  # hold: the other cable keeps still
        with pytest.raises(DeviceFault, match="still silent: motor right"):
            group.reset_fault()
        emu.set_silent(("GM6020", 2), False)
        run(group, 0.1)
        group.reset_fault()
        assert group.lifecycle is Lifecycle.INACTIVE
        ready(group)
        target = run(group, 0.05).cables[1].length_m - 0.01
        group.command([CableCommand(cable="right", mode=CableMode.POSITION, setpoint=target)])
        assert run(group, 1.0).cables[1].length_m == pytest.approx(target, abs=0.001)


def test_a_motor_absent_at_start_up_is_a_fault_until_it_answers() -> None:
    cfg = config([cable("left", "M2006", 1), cable("right", "M2006", 2)], startup_timeout_s=0.2)
    with rig(cfg, silent_at_start=("M2006", 2)) as (group, emu):
        state = group.poll(time.monotonic())
        assert state.lifecycle is Lifecycle.FAULT
        assert "no feedback from motor right (M2006 id 2, feedback 0x202)" in state.fault
        assert state.modes[1] is CableMode.POSITION  # held, though its length is not known yet
        before = emu.motor(("M2006", 2)).length_m
        emu.set_silent(("M2006", 2), False)
        run(group, 0.3)
        assert abs(emu.motor(("M2006", 2)).length_m - before) < 0.001  # it turns up and is held there
        group.reset_fault()
        ready(group)
        assert run(group, 0.1).lifecycle is Lifecycle.ACTIVE


def test_an_overheated_gm6020_faults_until_it_cools() -> None:
    cfg = config([cable("left", "GM6020", 1), cable("right", "GM6020", 2)], max_temp_c=70.0)
    with rig(cfg) as (group, emu):
        ready(group)
        assert run(group, 0.1).lifecycle is Lifecycle.ACTIVE
        emu.set_temperature(("GM6020", 2), 72.0)
        state = run(group, 0.1)
        assert state.lifecycle is Lifecycle.FAULT
        assert "motor right (GM6020 id 2, feedback 0x206) at 72 °C (limit 70 °C)" in state.fault
        emu.set_temperature(("GM6020", 2), 68.0)  # below the limit, not yet 5 °C below
        run(group, 0.05)
        with pytest.raises(DeviceFault, match="still hot: motor right"):
            group.reset_fault()
        emu.set_temperature(("GM6020", 2), 50.0)
        run(group, 0.05)
        group.reset_fault()
        assert group.lifecycle is Lifecycle.INACTIVE


def test_a_stall_of_this_host_is_not_taken_for_a_silent_motor() -> None:
    """The whole process stops for 0.3 s (emulator included, as on an overloaded machine): no fault."""
    cfg = config([cable("left", "GM6020", 1)], default_timeout=True)
    channel = cfg.backends["dji_can"]["channel"]
    offset = [0.0]

    def clock() -> float:
        return time.monotonic() + offset[0]

    with MotorEmulator(channel, [("GM6020", 1)], seed=1) as emu:
        bus = can.Bus(interface="virtual", channel=channel)
        group = dji_can.DjiCanGroup(cfg, CanBusOwner(bus, clock=clock), dji_can.parse_options(cfg))
        try:
            ready(group)
            run(group, 0.1)
            emu.set_silent(("GM6020", 1))  # the emulator stops with the host…
            time.sleep(0.02)  # (the backend takes the frames already sent: 20 ms is within the timeout)
            offset[0] += 0.3  # …and the host's clock moves on by 0.3 s meanwhile
            time.sleep(0.01)
            emu.set_silent(("GM6020", 1), False)  # both run again
            state = run(group, 0.2)
            assert state.lifecycle is Lifecycle.ACTIVE, state.fault
            assert group.loop_overruns >= 1
        finally:
            group.close()
