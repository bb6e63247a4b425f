"""From a device file to a flying, signed link: the path `spirob-fleet up` takes for `backend: sim`."""

from __future__ import annotations

import secrets
import subprocess

import pytest

from spirob_fleet.drone import DroneLink, LinkSetupError
from spirob_fleet.drone.launch import load_drone, sim_argv


def test_device_file_starts_a_signed_sim_and_the_link_reaches_it(tmp_path, monkeypatch, udp_port):
    port = udp_port
    monkeypatch.setenv("SPIROB_TEST_DRONE_KEY", secrets.token_hex(32))  # the file only names the variable
    device = tmp_path / "drone.yaml"
    device.write_text(
        "name: drone\nkind: drone\nbackend: sim\nbackends:\n"
        f"  sim:\n    listen: udpin:127.0.0.1:{port}\n    prearm_delay_s: 0.2\n    time_scale: 3\n"
        "    link:\n      connect_timeout_s: 20\n"
        "      signing: {name: test_key, key_env: SPIROB_TEST_DRONE_KEY}\n"
        "  mavlink:\n    url: udp:127.0.0.1:14550\n"
    )
    settings = load_drone(device)
    assert settings.url == f"udpout:127.0.0.1:{port}"
    argv = sim_argv(device)
    assert argv is not None and "--device" in argv
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        with DroneLink.from_settings(settings) as link:
            link.wait_for(lambda s: False, 0.3)
            link.set_mode("guided")
            assert link.arm().armed
            link.disarm()
    finally:
        proc.kill()
        _, err = proc.communicate(timeout=5)
    assert "(signed," in err
    mavlink_device = device.read_text().replace("backend: sim", "backend: mavlink")
    device.write_text(mavlink_device)
    assert sim_argv(device) is None  # a real autopilot or SITL: nothing to start


def test_a_missing_serial_device_is_a_link_setup_error():
    with pytest.raises(LinkSetupError) as err:
        DroneLink("/dev/spirob-no-such-tty").connect()
    assert "URL forms" in (err.value.hint or "")
