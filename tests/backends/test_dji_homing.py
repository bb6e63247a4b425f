"""Homing of a dji_can device on the virtual bus: methods, activation gating, the home across restarts."""

from __future__ import annotations

import json
import time
import uuid
from pathlib import Path
from typing import Any

import pytest
from dji_rig import run

from spirob_fleet.backends import dji_can
from spirob_fleet.backends.dji_home import nearest_turn
from spirob_fleet.backends.motor_emulator import CableLoad, MotorEmulator
from spirob_fleet.cable import CableCommand, CableMode, GroupState, Lifecycle
from spirob_fleet.device_config import DeviceConfig
from spirob_fleet.errors import ConfigError, NotHomed, SetpointOutOfRange

KEY = ("GM6020", 1)
LIMITS = {"min_length_m": -0.1, "max_length_m": 0.05, "max_speed_m_s": 0.2, "max_tension_n": 60.0}


def config(homing: dict[str, Any], state_file: Path, channel: str) -> DeviceConfig:
    return DeviceConfig.model_validate({
        "name": "arm", "kind": "cable_group", "design": "fig3_planar", "backend": "dji_can",
        "backends": {"dji_can": {"interface": "virtual", "channel": channel, "feedback_timeout_s": 0.5}},
        "homing": {**homing, "state_file": str(state_file)},
        "cables": [{"name": "c", "motor": "GM6020", "bus_id": 1, "spool_radius_m": 0.015, "limits": LIMITS}],
    })


def run_until_homed(group: dji_can.DjiCanGroup, timeout_s: float) -> GroupState:
    end = time.monotonic() + timeout_s
    state = group.poll(time.monotonic())
    while group.home_status()["homing"] and time.monotonic() < end:
        time.sleep(0.002)
        state = group.poll(time.monotonic())
    return state


def pulled_in(cfg: DeviceConfig, length_m: float) -> dji_can.DjiCanGroup:
    """The device homed (the emulated arm starts straight), active, and its cable held at `length_m`."""
    group = dji_can.create(cfg)
    group.home(confirm_straight=True)
    group.activate()
    group.command([CableCommand(cable="c", mode=CableMode.POSITION, setpoint=length_m)])
    run(group, 1.5)
    return group


@pytest.fixture
def channel() -> str:
    return f"home-{uuid.uuid4().hex}"


@pytest.fixture
def emulator(channel: str):
    with MotorEmulator(channel, [KEY], loads={KEY: CableLoad(spool_radius_m=0.015)}, seed=11) as emu:
        yield emu


def test_a_motor_device_must_declare_homing(tmp_path: Path, channel: str) -> None:
    cfg = config({"method": "operator"}, tmp_path / "h.json", channel).model_copy(update={"homing": None})
    with pytest.raises(ConfigError, match="declares no 'homing'"):
        dji_can.create(cfg)


def test_activating_without_homing_is_refused(tmp_path: Path, channel: str, emulator: MotorEmulator) -> None:
    group = dji_can.create(config({"method": "operator"}, tmp_path / "h.json", channel))
    try:
        with pytest.raises(NotHomed, match="has not been homed"):
            group.activate()
        with pytest.raises(NotHomed, match="operator"):
            group.home()  # the operator must say the arm is straight
        assert group.lifecycle is Lifecycle.CONFIGURED and not group.homed
        group.home(confirm_straight=True)
        group.activate()
        assert run(group, 0.1).lifecycle is Lifecycle.ACTIVE
        assert json.loads((tmp_path / "h.json").read_text())["cables"][0]["name"] == "c"
    finally:
        group.close()


def test_hard_stop_is_found_by_current(tmp_path: Path, channel: str, emulator: MotorEmulator) -> None:
    # the emulated load stiffens at 200 N/m past a 3 N preload: 15 N lies 60 mm in, declared as the stop
    spec = {"method": "hard_stop", "search": "pull_in", "speed_m_s": 0.01, "tension_n": 15.0,
            "stop_length_m": -0.06, "max_travel_m": 0.09}
    group = dji_can.create(config(spec, tmp_path / "h.json", channel))
    try:
        group.home()
        state = run_until_homed(group, 12.0)
        assert group.homed, group.home_status()
        true_tension = emulator.motor(KEY).tension_n
        assert 11.0 < true_tension < 16.0  # it stopped where the current said (less friction, damping)
        assert state.cables[0].length_m == pytest.approx(-0.06, abs=0.001)
        # so the arm's start (the emulator's zero) reads 0, but for the motor's friction (~1.3 N at the
        # cable), read as tension while searching: 1.3 N / 200 N/m ≈ 6.5 mm on this soft a stop
        assert state.cables[0].length_m - emulator.motor(KEY).length_m == pytest.approx(0.0, abs=0.009)
    finally:
        group.close()


def test_slack_to_taut_finds_where_the_cable_turns_taut(tmp_path: Path, channel: str,
                                                        emulator: MotorEmulator) -> None:
    spec = {"method": "slack_to_taut", "speed_m_s": 0.005, "tension_n": 3.0, "slack_m": 0.03,
            "max_travel_m": 0.06}
    group = dji_can.create(config(spec, tmp_path / "h.json", channel))
    try:
        group.home()
        run_until_homed(group, 15.0)
        assert group.homed, group.home_status()
        group.activate()
        group.command([CableCommand(cable="c", mode=CableMode.POSITION, setpoint=0.0)])
        run(group, 0.5)
        # at its zero the cable is just taut: the load's preload is 3 N at the emulator's zero, slack
        # 15 mm further out; motor friction (~1.3 N at the cable) reads as tension while searching
        assert 0.3 < emulator.motor(KEY).tension_n < 3.0
    finally:
        group.close()


def test_a_failed_search_leaves_the_device_unhomed(tmp_path: Path, channel: str,
                                                   emulator: MotorEmulator) -> None:
    spec = {"method": "hard_stop", "search": "pay_out", "speed_m_s": 0.02, "tension_n": 50.0,
            "max_travel_m": 0.02}
    group = dji_can.create(config(spec, tmp_path / "h.json", channel))
    try:
        group.home()
        state = run_until_homed(group, 5.0)
        assert not group.homed and "no stop found within 20 mm" in str(group.home_status()["problem"])
        assert state.modes == (CableMode.POSITION,)  # held where the search gave up
        with pytest.raises(NotHomed, match="no stop found"):
            group.activate()
    finally:
        group.close()


def test_a_restart_with_the_arm_curled_keeps_its_home_and_limits(tmp_path: Path, channel: str,
                                                                  emulator: MotorEmulator) -> None:
    cfg = config({"method": "operator"}, tmp_path / "h.json", channel)
    group = pulled_in(cfg, -0.08)
    try:
        assert run(group, 0.01).cables[0].length_m == pytest.approx(-0.08, abs=0.001)
        emulator.freeze()  # the agent restarts; the motors do not move meanwhile
    finally:
        group.close()
    emulator.freeze(False)
    again = dji_can.create(cfg)
    try:
        first = again.poll(time.monotonic())
        assert again.homed, again.home_status()
        assert first.cables[0].length_m < -0.04  # still curled, and it says so (not a new zero here)
        again.activate()  # (until activated the motors are limp, as on any start: the arm uncurls a bit)
        state = run(again, 0.1)
        assert state.cables[0].length_m == pytest.approx(emulator.motor(KEY).length_m, abs=0.001)
        with pytest.raises(SetpointOutOfRange):  # the limit still counts from the straight arm
            again.command([CableCommand(cable="c", mode=CableMode.POSITION, setpoint=-0.12)])
        again.command([CableCommand(cable="c", mode=CableMode.POSITION, setpoint=-0.1)])
        assert run(again, 1.0).cables[0].length_m == pytest.approx(-0.1, abs=0.001)
        assert emulator.motor(KEY).length_m == pytest.approx(-0.1, abs=0.001)
    finally:
        again.close()


def test_a_motor_that_turned_while_the_agent_was_down_needs_homing_again(
        tmp_path: Path, channel: str, emulator: MotorEmulator) -> None:
    cfg = config({"method": "operator"}, tmp_path / "h.json", channel)
    pulled_in(cfg, -0.05).close()  # zero torque: the elastic arm unwinds while no agent counts its turns
    time.sleep(0.5)
    again = dji_can.create(cfg)
    try:
        assert not again.homed
        with pytest.raises(NotHomed, match="stale"):
            again.activate()
    finally:
        again.close()


def test_nearest_turn_takes_the_persisted_turn() -> None:
    assert nearest_turn(100, 3 * 8192 + 90) == (3 * 8192 + 100, 10)
    assert nearest_turn(8190, 3 * 8192 + 5) == (3 * 8192 - 2, -7)
    assert nearest_turn(4096 + 5, 0)[1] == -4091


def test_a_home_record_of_another_device_is_refused(tmp_path: Path, channel: str,
                                                    emulator: MotorEmulator) -> None:
    state_file = tmp_path / "h.json"
    state_file.write_text(json.dumps({"device": "other", "method": "operator", "saved_unix_s": 0.0,
                                      "cables": [{"name": "c", "home_raw_m": 0.0, "last_rotor_ticks": 0}]}))
    with pytest.raises(ConfigError, match="holds the home of 'other'"):
        dji_can.create(config({"method": "operator"}, state_file, channel))
    state_file.write_text("{not json")
    with pytest.raises(ConfigError, match="not a home record"):
        dji_can.create(config({"method": "operator"}, state_file, channel))
