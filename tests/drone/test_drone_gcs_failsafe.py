"""The vehicle's GCS failsafe: no ground-station heartbeat for N s while flying → it lands by itself."""

from __future__ import annotations

import os
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from spirob_fleet.drone import DroneLink, LinkOptions

LAND, GUIDED = 9, 4


def test_gcs_heartbeat_loss_makes_the_vehicle_land_and_disarm(vehicle_sim):
    sim = vehicle_sim(
        "--prearm-delay",
        "0.2",
        "--time-scale",
        "2",
        "--gcs-failsafe",
        "3",
        "--gcs-failsafe-action",
        "land",
        "--gust",
        "0.5",
    )
    link = DroneLink(sim.url, LinkOptions(connect_timeout_s=20)).connect()
    try:
        link.wait_for(lambda s: False, 0.3)
        link.set_mode("guided")
        link.arm()
        link.takeoff(2.5)
        assert link.state().mode == "guided"  # 1 Hz heartbeats keep the failsafe quiet while flying
    finally:
        link.close()  # the ground station goes silent
    watcher = mavutil.mavlink_connection(sim.url, source_system=253)  # listens, sends no heartbeat
    try:
        watcher.mav.command_long_send(1, 1, 511, 0, 32, 100_000, 0, 0, 0, 0, 0)  # LOCAL_POSITION_NED 10 Hz
        modes, texts, armed, z = [], [], True, None
        deadline = time.monotonic() + 40
        while armed and time.monotonic() < deadline:
            m = watcher.recv_match(
                type=["HEARTBEAT", "STATUSTEXT", "LOCAL_POSITION_NED"], blocking=True, timeout=1
            )
            if m is None:
                continue
            if m.get_type() == "HEARTBEAT":
                modes.append(m.custom_mode)
                armed = bool(m.base_mode & 128)
            elif m.get_type() == "STATUSTEXT":
                texts.append(m.text)
            else:
                z = m.z
    finally:
        watcher.close()
    assert "GCS Failsafe" in texts
    assert LAND in modes and not armed
    assert z is not None and abs(z) < 0.1
