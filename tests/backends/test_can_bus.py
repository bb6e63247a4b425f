"""One owner per CAN bus: devices sharing a command frame merge their currents; conflicts are refused."""

from __future__ import annotations

import time
import uuid
from pathlib import Path
from typing import Any

import can
import pytest
import yaml

from spirob_fleet.backends import dji_can
from spirob_fleet.backends.can_bus import BusOwners
from spirob_fleet.backends.dji_protocol import decode_command
from spirob_fleet.backends.motor_emulator import CableLoad, MotorEmulator
from spirob_fleet.cable import CableCommand, CableMode
from spirob_fleet.cli import main
from spirob_fleet.commands.fleet import _bus_groups
from spirob_fleet.device_config import DeviceConfig, load_device_file
from spirob_fleet.errors import ConfigError
from spirob_fleet.motors import M2006

RADIUS_M = 0.012
LIMITS = {"min_length_m": -0.2, "max_length_m": 0.2, "max_speed_m_s": 0.3, "max_tension_n": 60.0}


def device(name: str, ids: list[int], channel: str) -> dict[str, Any]:
    return {
        "name": name, "kind": "cable_group", "design": "array_arm", "backend": "dji_can",
        "backends": {"dji_can": {"interface": "virtual", "channel": channel, "feedback_timeout_s": 0.5}},
        "homing": {"method": "operator"},
        "cables": [{"name": f"c{i}", "motor": "M2006", "bus_id": i, "spool_radius_m": RADIUS_M,
                    "limits": LIMITS} for i in ids],
    }


def run(groups: list[dji_can.DjiCanGroup], seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for g in groups:
            g.poll(time.monotonic())
        time.sleep(0.002)


def test_two_devices_in_one_frame_keep_each_others_currents() -> None:
    channel = f"bus-{uuid.uuid4().hex}"
    keys = [("M2006", i) for i in (1, 2, 3, 4)]  # all four in command frame 0x200
    loads = {k: CableLoad(spool_radius_m=RADIUS_M) for k in keys}
    forces_n = {1: 10.0, 2: 14.0, 3: 20.0, 4: 25.0}
    with MotorEmulator(channel, keys, loads=loads, seed=3) as emu:
        buses = BusOwners()
        a = dji_can.create(DeviceConfig.model_validate(device("gripper", [1, 2], channel)), buses)
        b = dji_can.create(DeviceConfig.model_validate(device("arm", [3, 4], channel)), buses)
        listener = can.Bus(interface="virtual", channel=channel)
        try:
            assert buses.describe() == {f"virtual:{channel}": ["gripper", "arm"]}
            for group, ids in ((a, (1, 2)), (b, (3, 4))):
                group.home(confirm_straight=True)
                group.activate()
                group.command([CableCommand(cable=f"c{i}", mode=CableMode.FORCE, setpoint=forces_n[i])
                               for i in ids])
            run([a, b], 1.2)  # each cable winds in until the load's tension meets its force, then stands
            for i, force in forces_n.items():
                # within 10 %: a cable still creeping loses some current to back EMF on a loaded host
                expected_a = force * RADIUS_M / M2006.torque_constant_nm_a
                assert emu.motor(("M2006", i)).current_a == pytest.approx(expected_a, rel=0.1), f"motor {i}"
            while listener.recv(timeout=0.0) is not None:
                pass
            time.sleep(0.05)
            frames = []
            while (msg := listener.recv(timeout=0.0)) is not None:
                if msg.arbitration_id == 0x200:
                    frames.append(decode_command(msg.data))
            assert frames and all(all(word > 0 for word in f) for f in frames)  # one sender, every slot set
            b.close()  # one device leaves: its motors go limp, the other's keep their currents
            run([a], 0.3)
            assert emu.motor(("M2006", 3)).current_a == pytest.approx(0.0, abs=0.02)
            assert emu.motor(("M2006", 1)).current_a == pytest.approx(10.0 * RADIUS_M / 0.18, rel=0.1)
        finally:
            listener.shutdown()
            b.close()
            a.close()
        assert buses.describe() == {}


def test_an_id_taken_by_another_device_on_the_bus_is_refused() -> None:
    channel = f"bus-{uuid.uuid4().hex}"
    keys = [("M2006", 1), ("M2006", 2)]
    with MotorEmulator(channel, keys, seed=3):
        buses = BusOwners()
        a = dji_can.create(DeviceConfig.model_validate(device("gripper", [1, 2], channel)), buses)
        try:
            refused = r"(?s)'arm' cannot join.*arm/c2 \(M2006 id 2\) and gripper/c2"
            with pytest.raises(ConfigError, match=refused):
                dji_can.create(DeviceConfig.model_validate(device("arm", [2, 3], channel)), buses)
            assert buses.describe() == {f"virtual:{channel}": ["gripper"]}
        finally:
            a.close()


def _write(folder: Path, spec: dict[str, Any]) -> Path:
    path = folder / f"{spec['name']}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_check_names_both_files_of_an_id_conflict(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first = _write(tmp_path, device("gripper", [1, 2], "can0"))
    second = _write(tmp_path, device("arm", [2, 3], "can0"))
    assert main(["check", str(tmp_path)]) == ConfigError.exit_code
    err = capsys.readouterr().err
    assert str(first) in err and str(second) in err and "M2006 id 2" in err
    # on another computer the same ids are another bus
    other = device("arm", [2, 3], "can0")
    other["backends"]["dji_can"]["host"] = "drone"
    _write(tmp_path, other)
    assert main(["check", str(tmp_path)]) == 0
    assert "no conflicts" in capsys.readouterr().out


def test_the_project_device_files_pass_check(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(Path(__file__).resolve().parents[2] / "devices")]) == 0


def test_up_refuses_a_conflict_and_serves_a_shared_bus_from_one_process(tmp_path: Path) -> None:
    a, b = device("gripper", [1, 2], "can0"), device("arm", [2, 3], "can0")
    configs = [(_write(tmp_path, s), load_device_file(_write(tmp_path, s))) for s in (a, b)]
    with pytest.raises(ConfigError, match=r"(?s)arm\.yaml.*gripper\.yaml"):
        _bus_groups(configs, None)
    b = device("arm", [3, 4], "can0")
    c = {**device("lone", [1], "can1")}
    paths = [_write(tmp_path, a), _write(tmp_path, b), _write(tmp_path, c)]
    configs = [(p, load_device_file(p)) for p in paths]
    groups = _bus_groups(configs, None)
    assert [[cfg.name for _, cfg in g] for g in groups] == [["gripper", "arm"], ["lone"]]
    on_sim = _bus_groups(configs, "sim")
    assert [[cfg.name for _, cfg in g] for g in on_sim] == [["gripper"], ["arm"], ["lone"]]
