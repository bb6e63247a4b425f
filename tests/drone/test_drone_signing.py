"""MAVLink 2 signing: both ends reject unsigned and wrongly signed messages; the right key flies."""

from __future__ import annotations

import os
import re
import secrets

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from spirob_fleet.drone import DroneLink, DroneTimeout, LinkOptions
from spirob_fleet.drone.config import key_from_text

ARM = 400


def _key_file(path):
    path.write_text(secrets.token_hex(32))
    return path, key_from_text(path.read_text())


def _rejected(log: str) -> int:
    counts = [int(n) for n in re.findall(r"rejected (\d+) unsigned or badly signed", log)]
    return max(counts, default=0)


def test_signed_vehicle_rejects_unsigned_and_wrongly_signed_commands(vehicle_sim, tmp_path):
    path, key = _key_file(tmp_path / "drone.key")
    _, wrong_key = _key_file(tmp_path / "other.key")
    sim = vehicle_sim("--prearm-delay", "0.2", "--signing-key-file", str(path))
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20), key) as link:
        link.wait_for(lambda s: False, 0.3)
        assert link.set_mode("guided").mode == "guided"  # the signed link's commands are obeyed
        for attacker_key in (None, wrong_key):
            raw = mavutil.mavlink_connection(sim.url, source_system=254, source_component=190)
            if attacker_key is not None:
                raw.setup_signing(attacker_key, sign_outgoing=True)
            try:
                for _ in range(3):
                    raw.mav.heartbeat_send(
                        mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4
                    )
                    raw.mav.command_long_send(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)
                assert raw.recv_match(type="COMMAND_ACK", blocking=True, timeout=1.0) is None
            finally:
                raw.close()
            assert not link.state().armed, "an unsigned / wrongly signed arm must not arm the vehicle"
        link.wait_for(lambda s: False, 0.3)
        assert _rejected(sim.log()) >= 12  # 2 attackers x 3 x (heartbeat + command)
        assert link.arm().armed  # the signed link still commands it
        link.disarm()


def test_signed_link_rejects_unsigned_and_wrongly_signed_vehicles(vehicle_sim, tmp_path):
    path, key = _key_file(tmp_path / "drone.key")
    other_path, _ = _key_file(tmp_path / "other.key")
    # the vehicle sends first, as SITL does to 14550
    good = vehicle_sim("--signing-key-file", str(path), "--time-scale", "3", udpout=True)
    with DroneLink(good.url, LinkOptions(connect_timeout_s=20), key) as link:
        assert link.state().autopilot == "ardupilot"
    # both impostors start at once (their start-up overlaps) and are heard before the link listens
    impostors = [
        vehicle_sim(*args, "--time-scale", "3", udpout=True)
        for args in ((), ("--signing-key-file", str(other_path)))
    ]
    for sim in impostors:
        sim.wait_ready()
        link = DroneLink(sim.url, LinkOptions(connect_timeout_s=1.5), key)  # heartbeats come at 3 Hz wall
        with pytest.raises(DroneTimeout) as err:
            link.connect()
        assert "signing is on" in str(err.value)
        assert link.rejected_packets > 0
