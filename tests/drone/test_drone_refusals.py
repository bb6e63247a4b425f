"""Refused commands come back as typed errors carrying the MAV_RESULT, the call and the reason."""

from __future__ import annotations

import math

import pytest

from spirob_fleet.drone import (
    CommandDenied,
    DroneLink,
    InvalidArgument,
    LinkOptions,
    UnknownMode,
    WrongMode,
)
from spirob_fleet.errors import SpirobError

MAV_RESULT_FAILED = 4


def test_arm_refused_before_prearm_checks_pass(vehicle_sim):
    sim = vehicle_sim("--prearm-delay", "100")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        link.set_mode("guided")
        with pytest.raises(CommandDenied) as err:
            link.arm()
        assert err.value.result == MAV_RESULT_FAILED
        assert err.value.call == "arm()"
        assert "PreArm" in (err.value.hint or "")
        assert isinstance(err.value, SpirobError)
        assert "MAV_RESULT_FAILED" in str(err.value)
        assert not link.state().armed


def test_an_arm_asked_while_the_autopilot_still_initialises_arms_once_its_pre_arm_checks_pass(vehicle_sim):
    """Right after boot the autopilot refuses arming ("PreArm: …") for a while: a mission that armed in
    that time failed (a loaded suite run). The arm asks again until its timeout; a refusal for another
    reason stays final at once (test_refusals_in_the_wrong_mode_or_state: LAND)."""
    sim = vehicle_sim("--prearm-delay", "3")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        link.set_mode("guided")
        assert link.arm(timeout_s=15).armed


def test_refusals_in_the_wrong_mode_or_state(vehicle_sim):
    sim = vehicle_sim("--prearm-delay", "0.2", "--time-scale", "2")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        link.wait_for(lambda s: False, 0.3)
        link.set_mode("guided")
        with pytest.raises(CommandDenied) as err:  # take-off while disarmed
            link.takeoff(3.0)
        assert err.value.result == MAV_RESULT_FAILED and err.value.call == "takeoff(3.0)"
        assert "not armed" in (err.value.hint or "")
        with pytest.raises(WrongMode):  # go-to while disarmed: refused before anything is sent
            link.goto_ned(1.0, 0.0, -2.0)
        link.set_mode("land")
        with pytest.raises(CommandDenied) as err:  # LAND is not an armable mode
            link.arm()
        assert err.value.result == MAV_RESULT_FAILED and "not armable" in (err.value.hint or "")
        with pytest.raises(UnknownMode):
            link.set_mode("warp_drive")
        with pytest.raises(CommandDenied):  # a real ArduPilot mode this vehicle does not fly
            link.set_mode("circle")
        with pytest.raises(InvalidArgument):
            link.takeoff(math.nan)
        assert link.state().mode == "land" and not link.state().armed


def test_armed_without_takeoff_disarms_itself(vehicle_sim):
    sim = vehicle_sim("--prearm-delay", "0.2", "--time-scale", "2", "--auto-disarm", "2")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        link.wait_for(lambda s: False, 0.3)
        link.set_mode("guided")
        assert link.arm().armed
        gone = link.wait_for(lambda s: not s.armed, 10.0)
        assert gone is not None, "the vehicle should auto-disarm when armed on the ground without take-off"
        assert any("auto-disarm" in t for t in link.recent_statustext())
