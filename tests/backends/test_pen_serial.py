"""The pen-handle gripper's line protocol, and the pen_serial backend on a pseudo-terminal."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from spirob_fleet.backends import pen_serial
from spirob_fleet.backends.pen_emulator import PenEmulator
from spirob_fleet.backends.pen_serial import (
    Hello,
    PenProtocolError,
    Sample,
    checksum,
    format_line,
    parse_line,
)
from spirob_fleet.cable import GroupState, Lifecycle
from spirob_fleet.device_config import DeviceConfig, load_device_file
from spirob_fleet.errors import ConfigError


# --- the protocol ----------------------------------------------------------------------------------
def test_sample_line_layout() -> None:
    line = format_line(Sample(12, 3456, (1.5, -0.25)))
    body = "P 12 3456 1.50 -0.25"
    assert line == f"{body}*{checksum(body)}\n".encode()
    assert parse_line(line) == Sample(12, 3456, (1.5, -0.25))
    assert parse_line(line.rstrip(b"\n") + b"\r\n") == Sample(12, 3456, (1.5, -0.25))


def test_hello_line() -> None:
    line = format_line(Hello(1, 2))
    assert line.startswith(b"H spirob-pen 1 2*")
    assert parse_line(line) == Hello(1, 2)


def test_checksum_is_the_xor_of_the_body() -> None:
    assert checksum("P") == "50" and checksum("PP") == "00" and checksum("H a") == "09"  # 0x48 ^ 0x20 ^ 0x61


@pytest.mark.parametrize(("raw", "why"), [
    (b"P 1 2 3.0 4.0\n", "no checksum"),
    (b"P 1 2 3.0 4.0*00\n", "bad checksum"),
    (b"P 1 2 3.0 4.\xff0*00\n", "not ASCII"),
    (b"", "no checksum"),
])
def test_malformed_lines_are_quoted(raw: bytes, why: str) -> None:
    with pytest.raises(PenProtocolError, match=why):
        parse_line(raw)


@pytest.mark.parametrize("body", [
    "P 1 2", "P x 2 3.0", "P 70000 2 3.0", "P -1 2 3.0", "P 1 2 nan", "P 1 2 inf", "Q 1 2 3.0", "H other 1 2",
    "H spirob-pen 1",
])
def test_well_checksummed_nonsense_is_refused(body: str) -> None:
    with pytest.raises(PenProtocolError, match="not a pen message"):
        parse_line(f"{body}*{checksum(body)}\n".encode())


# --- the backend -----------------------------------------------------------------------------------
def pen_config(port: str, **options: Any) -> DeviceConfig:
    """The micro gripper on `port`; a 0.5 s silence timeout unless given, so that tests about something
    else do not fault when a loaded machine stalls the emulator's thread."""
    options = {"timeout_s": 0.5, **options}
    return DeviceConfig.model_validate({
        "name": "micro_gripper", "kind": "cable_group", "design": "micro", "backend": "pen_serial",
        "read_only": True, "backends": {"pen_serial": {"port": port, **options}},
        "cables": [{"name": "left"}, {"name": "right"}],
    })


@contextmanager
def pen(**options: Any) -> Iterator[tuple[pen_serial.PenSerialGroup, PenEmulator]]:
    emulator = PenEmulator(n_sliders=2, seed=1)
    try:
        group = pen_serial.create(pen_config(emulator.port, **options))
        try:
            yield group, emulator
        finally:
            group.close()
    finally:
        emulator.close()


def run(group: pen_serial.PenSerialGroup, seconds: float) -> GroupState:
    end = time.monotonic() + seconds
    state = group.poll(time.monotonic())
    while time.monotonic() < end:
        time.sleep(0.005)
        state = group.poll(time.monotonic())
    return state


def test_read_only_is_required() -> None:
    cfg = pen_config("/dev/null").model_copy(update={"read_only": False})
    with pytest.raises(ConfigError, match="read_only: true"):
        pen_serial.create(cfg)


@pytest.mark.parametrize(("options", "field"), [
    ({"m_per_mm": 0}, "m_per_mm"), ({"baudrate": -1}, "baudrate"), ({"speed": 3}, "speed"),
])
def test_bad_options_name_the_field(options: dict[str, Any], field: str) -> None:
    with pytest.raises(ConfigError, match=rf"backends\.pen_serial\.{field}"):
        pen_serial.create(pen_config("/dev/null", **options))


def test_missing_port_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="cannot open /nonexistent/ttyACM9"):
        pen_serial.create(pen_config("/nonexistent/ttyACM9"))


def test_sliders_map_to_cable_lengths_and_speeds() -> None:
    with pen(m_per_mm=-0.002, zero_mm=1.0) as (group, emu):
        emu.set_sliders([6.0, 1.0])
        state = run(group, 0.2)
        assert [c.length_m for c in state.cables] == pytest.approx([-0.010, 0.0], abs=1e-9)
        assert group.hello is None or group.hello == Hello(1, 2)
        # slide the first one at 20 mm/s for 0.3 s: the cable shortens at 40 mm/s
        start = time.monotonic()
        speeds = []
        while (t := time.monotonic() - start) < 0.3:
            emu.set_sliders([6.0 + 20.0 * t, 1.0])
            time.sleep(0.005)
            speeds.append(group.poll(time.monotonic()).cables[0].speed_m_s)
        assert sum(speeds[20:]) / len(speeds[20:]) == pytest.approx(-0.04, rel=0.2)


def test_silent_stream_faults_quoting_the_last_line() -> None:
    with pen(timeout_s=0.1) as (group, emu):
        run(group, 0.1)
        emu.set_silent()
        state = run(group, 0.3)
        assert state.lifecycle is Lifecycle.FAULT
        assert "silent for" in state.fault and "(last line: 'P " in state.fault


def test_one_bad_line_is_counted_three_in_a_row_fault() -> None:
    with pen(max_bad_lines=3) as (group, emu):
        run(group, 0.05)
        emu.write_raw(b"P 1 2 3.0 4.0*00\n")
        state = run(group, 0.1)
        assert state.lifecycle is Lifecycle.CONFIGURED and group.bad_lines == 1
        emu.set_silent()  # so that no good line comes between the bad ones
        run(group, 0.02)
        emu.write_raw(b"P 1 2 3.0 4.0*00\n" + b"\x00\xffgarbage\n" + b"P 1 2 3.0 4.0*00\n")
        state = run(group, 0.05)
        assert state.lifecycle is Lifecycle.FAULT
        assert "garbled" in state.fault and "'P 1 2 3.0 4.0*00'" in state.fault
        emu.set_silent(False)
        run(group, 0.1)
        group.reset_fault()
        assert group.lifecycle is Lifecycle.INACTIVE


def test_wrong_slider_count_and_wrong_version_fault() -> None:
    with pen() as (group, emu):
        run(group, 0.05)
        emu.write_raw(format_line(Sample(5, 10, (1.0, 2.0, 3.0))))
        state = run(group, 0.05)
        assert state.lifecycle is Lifecycle.FAULT and "3 sliders, want 2" in state.fault
    with pen() as (group, emu):
        run(group, 0.05)
        emu.write_raw(format_line(Hello(2, 2)))
        state = run(group, 0.05)
        assert state.lifecycle is Lifecycle.FAULT and "want protocol 1" in state.fault


def test_lost_lines_and_a_wrapping_device_clock() -> None:
    emulator = PenEmulator(n_sliders=2, start=False)
    try:
        group = pen_serial.create(pen_config(emulator.port))
        try:
            group.poll(0.0)
            emulator.write_raw(b"3.25 1.00*4A\n")  # the tail of a line sent before the port was opened
            lines = [Sample(65534, 0xFFFFFFFF - 15, (0.0, 0.0)), Sample(65535, 0xFFFFFFFF - 5, (0.0, 0.0)),
                     Sample(2, 24, (0.0, 0.0))]  # seq wraps and skips 0 and 1; t_ms wraps
            stamps = []
            for line in lines:
                emulator.write_raw(format_line(line))
                time.sleep(0.02)
                stamps.append(group.poll(0.01 * len(stamps)).stamp_s)
            assert group.lost_lines == 2
            assert group.bad_lines == 0  # the fragment was skipped, not taken for garbage
            assert stamps[0] < stamps[1] < stamps[2]
            assert stamps[2] - stamps[1] == pytest.approx(0.030)
        finally:
            group.close()
    finally:
        emulator.close()


def test_port_or_emulate_exactly_one() -> None:
    cfg = pen_config("/dev/null").model_copy(update={"backends": {"pen_serial": {}}})
    with pytest.raises(ConfigError, match="either `port`"):
        pen_serial.create(cfg)
    with pytest.raises(ConfigError, match="either `port`"):
        pen_serial.create(pen_config("/dev/null", emulate=True))


def test_emulated_pen_from_its_file_alone_squeezes_the_sliders() -> None:
    cfg = pen_config("/dev/null").model_copy(
        update={"backends": {"pen_serial": {"emulate": True, "timeout_s": 0.5}}})
    group = pen_serial.create(cfg)
    try:
        early = [c.length_m for c in run(group, 0.8).cables]
        late = [c.length_m for c in run(group, 0.5).cables]
        assert group.lifecycle is Lifecycle.CONFIGURED
        # in the first half of the 5 s squeeze slider 1 goes in (its cable pulled in), slider 2 eases out
        assert late[0] < early[0] < 0 and early[1] < late[1] < 0
        assert all(-0.004 - 1e-9 <= x <= 0 for x in early + late)
    finally:
        group.close()


def test_project_device_files_parse() -> None:
    devices = Path(__file__).resolve().parents[2] / "devices"
    files = [p for p in sorted(devices.glob("*.yaml")) if "pen_serial" in p.read_text()]
    if not files:
        pytest.skip("no device files with a pen_serial section yet")
    for path in files:
        cfg = load_device_file(path)
        assert cfg.read_only, path
        pen_serial.parse_options(cfg)


def test_unplugged_port_is_a_fault_and_a_replugged_one_is_read_again(tmp_path: Path) -> None:
    link = tmp_path / "usb-spirob-pen"  # a stable name, as udev's /dev/serial/by-id/… links
    first = PenEmulator(n_sliders=2)
    link.symlink_to(first.port)
    group = pen_serial.create(pen_config(str(link)))
    second = None
    try:
        run(group, 0.05)
        first.close()  # the pty's other end goes away, as a USB gripper pulled out
        state = run(group, 0.3)
        assert state.lifecycle is Lifecycle.FAULT
        assert f"serial port {link} lost" in state.fault
        second = PenEmulator(n_sliders=2)
        second.set_sliders([3.0, 0.0])
        link.unlink()
        link.symlink_to(second.port)
        run(group, 0.8)  # reopened within 0.5 s, then samples again
        group.reset_fault()
        state = run(group, 0.05)
        assert state.lifecycle is Lifecycle.INACTIVE
        assert state.cables[0].length_m == pytest.approx(-0.003)
    finally:
        group.close()
        if second is not None:
            second.close()
