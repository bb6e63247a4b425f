"""DroneLink against the built-in vehicle sim in another process over UDP loopback: a whole flight."""

from __future__ import annotations

import math

import pytest

from spirob_fleet.drone import CommandDenied, DroneLink, LinkOptions

# x4 real time; the GCS failsafe is off here (1 Hz wall heartbeats are 4 s apart in sim time) and
# tested on its own in test_drone_gcs_failsafe.py
FAST = ("--prearm-delay", "0.5", "--time-scale", "4", "--gcs-failsafe", "0", "--gust", "1.5", "--seed", "3")


def test_arm_takeoff_goto_hold_yaw_land(vehicle_sim):
    sim = vehicle_sim(*FAST)
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        s = link.state()
        assert s.autopilot == "ardupilot" and s.system_id == 1
        assert link.wait_for(
            lambda st: math.isfinite(st.position_ned_m[0]) and st.landed_state == "on_ground", 5
        )
        link.wait_for(lambda st: False, 0.6)  # let the sim's pre-arm delay pass
        assert link.set_mode("guided").mode == "guided"
        assert link.arm().armed
        up = link.takeoff(3.0, tolerance_m=0.3, timeout_s=30)
        assert -up.position_ned_m[2] >= 2.7
        with pytest.raises(CommandDenied) as refused:  # a copter in flight refuses a plain disarm
            link.disarm()
        assert refused.value.result == 4 and refused.value.call == "disarm(force=False)"
        there = link.goto_ned(6.0, -3.0, -4.0, tolerance_m=0.3, timeout_s=40)
        assert there.distance_to_m((6.0, -3.0, -4.0)) <= 0.3
        report = link.hold(duration_s=2.5, tolerance_m=0.5)  # 10 s of simulated time
        assert report.max_error_m < 0.5 and report.samples > 20
        turned = link.set_yaw(90.0, rate_deg_s=60)
        assert abs(turned.yaw_deg - 90.0) <= 3.0
        assert link.state().distance_to_m((6.0, -3.0, -4.0)) < 0.8  # turning did not fly it away
        down = link.land(timeout_s=60)
        assert not down.armed and down.landed_state == "on_ground"
        assert abs(down.position_ned_m[2]) < 0.1
        assert math.dist(down.position_ned_m[:2], (6.0, -3.0)) < 1.5  # landed where it was
        assert 14.0 < down.battery_v < 16.9


def test_rtl_returns_home_and_disarms(vehicle_sim):
    sim = vehicle_sim("--prearm-delay", "0.3", "--time-scale", "5", "--gcs-failsafe", "0", "--gust", "0.5")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        link.wait_for(lambda st: False, 0.3)
        link.set_mode("guided")
        link.arm()
        link.takeoff(4.0)
        link.goto_ned(8.0, 4.0, -4.0, tolerance_m=0.5)
        home = link.rtl(timeout_s=60)
        assert not home.armed
        assert math.hypot(*home.position_ned_m[:2]) < 1.5
        texts = link.recent_statustext()
        assert any("Disarming motors (landed)" in t for t in texts), (texts, sim.log())


def test_after_an_rtl_by_mode_the_next_take_off_climbs_where_it_is_not_to_the_old_target(vehicle_sim):
    """A mission's on_failure sends `mode rtl` (not the rtl call). The go-to's setpoint stream went on
    through the RTL, and the next mission's take-off was overridden by it: the drone flew back to the
    old target at its height and the take-off waited 60 s for an altitude it never reached (a live
    series, issue #14)."""
    sim = vehicle_sim("--prearm-delay", "0.3", "--time-scale", "5", "--gcs-failsafe", "0", "--gust", "0.5")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        link.wait_for(lambda st: False, 0.3)
        link.set_mode("guided")
        link.arm()
        link.takeoff(2.0)
        link.goto_ned(3.0, 0.0, -1.06, tolerance_m=0.3)
        link.set_mode("rtl")
        assert link.wait_for(lambda st: not st.armed, 60) is not None, sim.log()
        link.set_mode("guided")
        link.wait_for(lambda st: False, 0.5)
        link.arm()
        up = link.takeoff(2.0, timeout_s=30)
        assert -up.position_ned_m[2] >= 1.7
        assert math.hypot(*up.position_ned_m[:2]) < 1.0  # above home, not back over the old target
        link.wait_for(lambda st: False, 2.0)
        assert math.hypot(*link.state().position_ned_m[:2]) < 1.0
        link.land(timeout_s=60)


def test_a_goto_at_a_speed_moves_its_target_there_at_that_speed_and_a_cancel_ends_it(vehicle_sim):
    """Without a speed, a 3 m go-to starts the position loop at its top speed; at 0.4 m/s the vehicle
    follows the moving target and takes at least 3 / 0.4 s. A cancel ends a go-to still on its way."""
    import threading

    from spirob_fleet.drone.errors import Cancelled

    sim = vehicle_sim("--prearm-delay", "0.3", "--gcs-failsafe", "0", "--gust", "0", "--seed", "1")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        link.wait_for(lambda st: False, 0.4)
        link.set_mode("guided")
        link.arm()
        link.takeoff(2.0, tolerance_m=0.2, timeout_s=30)

        def peak_speed_m_s(goto) -> tuple[float, float]:
            """The fastest the vehicle flew during `goto` (run on a thread), and how long it took."""
            done, peak, t0 = threading.Event(), 0.0, link.clock()
            worker = threading.Thread(target=lambda: (goto(), done.set()), daemon=True)
            worker.start()
            while not done.is_set() and link.clock() - t0 < 40:
                peak = max(peak, link.state().speed_m_s)
                link.wait_for(lambda _s: False, 0.05)
            worker.join(1.0)
            assert done.is_set(), "the go-to did not end"
            return peak, link.clock() - t0

        fast, _ = peak_speed_m_s(lambda: link.goto_ned(3.0, 0.0, -2.0, tolerance_m=0.2, timeout_s=30))
        link.hold(duration_s=1.0, tolerance_m=0.5)  # settled: the plain go-to ended still moving
        slow, took_s = peak_speed_m_s(
            lambda: link.goto_ned(0.0, 0.0, -2.0, tolerance_m=0.2, timeout_s=30, speed_m_s=0.4))
        assert fast > 1.0, f"the plain go-to peaked at {fast:.2f} m/s"
        assert slow < 0.65, f"the 0.4 m/s go-to peaked at {slow:.2f} m/s"
        assert took_s >= (3.0 - 0.2) / 0.4
        assert link.state().distance_to_m((0.0, 0.0, -2.0)) < 0.3

        ended: list[BaseException] = []

        def far_goto() -> None:
            try:
                link.goto_ned(10.0, 0.0, -2.0, tolerance_m=0.2, timeout_s=60, speed_m_s=0.3)
            except Cancelled as exc:
                ended.append(exc)

        worker = threading.Thread(target=far_goto, daemon=True)
        worker.start()
        link.wait_for(lambda _s: False, 1.5)
        link.cancel()
        worker.join(5.0)
        assert ended and not worker.is_alive(), "the cancelled go-to went on"
        here = link.hold_here().position_ned_m
        link.wait_for(lambda _s: False, 2.0)
        assert link.state().distance_to_m(here) < 0.3  # its target no longer moves on
        link.land(timeout_s=60)
