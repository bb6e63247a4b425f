"""The PX4 path of DroneLink: custom main/sub modes, AMSL take-off, offboard with a setpoint stream."""

from __future__ import annotations

from spirob_fleet.drone import DroneLink, LinkOptions
from spirob_fleet.drone.dynamics import Multirotor
from spirob_fleet.drone.sim_autopilot import AutopilotParams, Result, SimAutopilot
from spirob_fleet.drone.sim_px4 import Px4Personality


def test_px4_flight_through_offboard_and_its_setpoint_loss_failsafe(vehicle_sim):
    sim = vehicle_sim(
        "--autopilot", "px4", "--prearm-delay", "0.2", "--time-scale", "3", "--gcs-failsafe", "0"
    )
    # 10 Hz wall setpoints are 0.3 s apart in sim time, well inside PX4's 1 s offboard-loss timeout
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20, setpoint_hz=10)) as link:
        assert link.state().autopilot == "px4"
        link.wait_for(lambda s: False, 0.3)
        assert link.set_mode("hold").mode == "loiter"  # AUTO.LOITER
        link.arm()
        up = link.takeoff(3.0)  # MAV_CMD_NAV_TAKEOFF with an AMSL altitude
        assert -up.position_ned_m[2] >= 2.7
        assert link.wait_for(lambda s: s.mode == "loiter", 10.0) is not None  # AUTO.TAKEOFF ends in loiter
        assert link.set_mode("offboard").mode == "guided"  # the link streams a setpoint before switching
        there = link.goto_ned(4.0, 2.0, -3.5, tolerance_m=0.3)
        assert there.distance_to_m((4.0, 2.0, -3.5)) <= 0.3
        turned = link.set_yaw(45.0)  # PX4: yaw rides the setpoint (no CONDITION_YAW)
        assert abs(turned.yaw_deg - 45.0) <= 3.0
        assert link.hold(duration_s=1.5, tolerance_m=0.5).max_error_m < 0.5
        link.set_setpoint(None)  # the stream stops: PX4 leaves offboard
        assert link.wait_for(lambda s: s.mode == "loiter", 10.0) is not None
        down = link.land()
        assert not down.armed and down.landed_state == "on_ground"


def test_px4_refuses_offboard_without_setpoints():
    ap = SimAutopilot(Multirotor(seed=0), AutopilotParams(prearm_delay_s=0.0))
    px4 = Px4Personality(ap)
    assert px4.set_mode(6, 0) is Result.FAILED and "Offboard rejected" in ap.messages[-1][1]
    px4.setpoint_received()
    assert px4.set_mode(6, 0) is Result.ACCEPTED
    assert px4.set_mode(4, 3) is Result.ACCEPTED and px4.custom_mode() == (4 << 16) | (3 << 24)
    assert px4.takeoff(500.0, 488.0) is Result.DENIED  # disarmed
