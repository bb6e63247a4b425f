"""A second endpoint (QGC/MAVProxy) watches the vehicle through the link and its commands pass through."""

from __future__ import annotations

import os
import secrets

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from spirob_fleet.drone import DroneLink, LinkOptions
from spirob_fleet.drone.config import key_from_text

LOITER, DO_SET_MODE = 5, 176


def test_forwarded_ground_station_sees_everything_and_commands_through_a_signed_link(
    vehicle_sim, tmp_path, udp_port
):
    key_path = tmp_path / "drone.key"
    key_path.write_text(secrets.token_hex(32))
    key = key_from_text(key_path.read_text())
    sim = vehicle_sim("--prearm-delay", "0.2", "--signing-key-file", str(key_path))
    port = udp_port
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=250)  # no key: it only watches
    try:
        opts = LinkOptions(connect_timeout_s=20, forward=f"udpout:127.0.0.1:{port}")
        with DroneLink(sim.url, opts, key) as link:
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
            assert hb is not None and hb.get_srcSystem() == 1 and hb.autopilot == 3
            assert gcs.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=5) is not None
            gcs.mav.command_long_send(1, 1, DO_SET_MODE, 0, 1, LOITER, 0, 0, 0, 0, 0)  # unsigned, from QGC
            assert link.wait_for(lambda s: s.mode == "loiter", 5.0) is not None
            acks = []  # the link's own acks are forwarded too; find the one for QGC's command
            while not any(a.command == DO_SET_MODE for a in acks):
                ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
                assert ack is not None, f"no ack for the forwarded command, saw {[a.command for a in acks]}"
                acks.append(ack)
            assert acks[-1].result == 0 and acks[-1].target_system == 250
            assert link.forwarder.passed_through >= 1 and link.forwarder.forwarded > 5
    finally:
        gcs.close()


def test_two_links_share_one_vehicle_without_taking_each_others_acks(vehicle_sim):
    sim = vehicle_sim("--prearm-delay", "0.2")
    mission = DroneLink(sim.url, LinkOptions(connect_timeout_s=20))  # component 190
    bridge = DroneLink(sim.url, LinkOptions(connect_timeout_s=20, source_component=195))
    with mission, bridge:
        mission.wait_for(lambda s: False, 0.3)
        mission.set_mode("guided")
        assert bridge.wait_for(lambda s: s.mode == "guided", 5.0) is not None  # both see the vehicle
        assert bridge._find_ack(DO_SET_MODE, 0) is None  # the ack was addressed to the mission's link
        bridge.set_mode("loiter")
        assert mission.wait_for(lambda s: s.mode == "loiter", 5.0) is not None
