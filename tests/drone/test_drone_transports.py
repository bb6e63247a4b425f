"""DroneLink over TCP (as SITL's 5760 without MAVProxy), signed, and over a serial device (a pty)."""

from __future__ import annotations

import secrets

from spirob_fleet.drone import DroneLink, LinkOptions
from spirob_fleet.drone.config import key_from_text


def test_signed_link_over_tcp_arms_and_disarms(vehicle_sim, tmp_path):
    key_path = tmp_path / "k.key"
    key_path.write_text(secrets.token_hex(32))
    sim = vehicle_sim("--prearm-delay", "0.2", "--signing-key-file", str(key_path), tcp=True)
    sim.wait_ready()
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20), key_from_text(key_path.read_text())) as link:
        assert link.url.startswith("tcp:") and link.state().autopilot == "ardupilot"
        link.wait_for(lambda s: False, 0.3)
        link.set_mode("guided")
        assert link.arm().armed
        assert not link.disarm().armed


def test_link_over_a_serial_device_a_pty(vehicle_sim):
    sim = vehicle_sim("--prearm-delay", "0.2", pty=True)
    assert sim.url.startswith("/dev/")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20), baud=115200) as link:
        assert link.state().autopilot == "ardupilot"
        link.wait_for(lambda s: False, 0.3)
        assert link.set_mode("guided").mode == "guided"
        assert link.arm().armed
        assert not link.disarm().armed
