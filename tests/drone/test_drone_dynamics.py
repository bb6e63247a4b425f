"""The vehicle sim's multirotor dynamics and ArduPilot-like mode logic, stepped in-process (fast)."""

from __future__ import annotations

import math

import pytest

from spirob_fleet.drone.dynamics import G_M_S2, Multirotor, Target
from spirob_fleet.drone.sim_autopilot import MODE, AutopilotParams, Landed, Result, SimAutopilot

DT = 1.0 / 400


def _fly(vehicle: Multirotor, target: Target, seconds: float, on: bool = True) -> list[float]:
    errors = []
    for _ in range(int(seconds / DT)):
        vehicle.step(DT, target, on)
        errors.append(math.dist(vehicle.pos, target.position_ned_m))
    return errors


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_position_hold_under_gusts_within_half_a_metre(seed):
    v = Multirotor(seed=seed, gust_m_s=1.5, position_noise_m=0.02)
    errors = _fly(v, Target(position_ned_m=(0.0, 0.0, -5.0)), 40.0)
    settled = errors[int(10 / DT) :]
    assert max(settled) < 0.5
    assert sum(settled) / len(settled) < 0.25


def test_the_same_seed_flies_the_same_path_and_another_seed_does_not():
    paths = []
    for seed in (7, 7, 8):
        v = Multirotor(seed=seed, gust_m_s=2.0)
        _fly(v, Target(position_ned_m=(3.0, 1.0, -4.0)), 5.0)
        paths.append(tuple(v.pos))
    assert paths[0] == paths[1] and paths[0] != paths[2]


def test_a_hanging_payload_sags_the_hover_then_the_integrators_hold_it():
    v = Multirotor(seed=0, gust_m_s=0.0, position_noise_m=0.0)
    target = Target(position_ned_m=(0.0, 0.0, -5.0))
    _fly(v, target, 15.0)
    hover_n = v.thrust_n
    assert hover_n == pytest.approx(v.params.mass_kg * G_M_S2, rel=0.02)
    v.set_payload(1.5)
    errors = _fly(v, target, 20.0)
    assert max(errors) > 0.2  # it sags first: the controller does not know the payload
    assert errors[-1] < 0.05  # then the velocity integrator carries it
    assert v.thrust_n == pytest.approx((v.params.mass_kg + 1.5) * G_M_S2, rel=0.02)
    with pytest.raises(ValueError):
        v.set_payload(-1.0)


def test_motors_off_it_stays_on_the_ground():
    v = Multirotor(seed=0, gust_m_s=3.0)
    _fly(v, Target(position_ned_m=(0.0, 0.0, -5.0)), 3.0, on=False)
    assert v.on_ground and v.pos[2] == 0.0 and v.thrust_n == 0.0


def _autopilot(**kw) -> SimAutopilot:
    return SimAutopilot(Multirotor(seed=0, gust_m_s=0.5), AutopilotParams(**kw))


def _run(ap: SimAutopilot, seconds: float, heartbeat: bool = True) -> None:
    for k in range(int(seconds / DT)):
        if heartbeat and k % 400 == 0:
            ap.gcs_heartbeat()
        ap.step(DT)


def test_arming_refusals_and_auto_disarm_like_arducopter():
    ap = _autopilot(prearm_delay_s=1.0, auto_disarm_s=3.0)
    ap.set_mode(MODE["guided"])
    assert ap.arm() is Result.FAILED and "PreArm" in ap.messages[-1][1]
    _run(ap, 1.1)
    ap.set_mode(MODE["land"])
    assert ap.arm() is Result.FAILED and "not armable" in ap.messages[-1][1]
    ap.set_mode(MODE["guided"])
    assert ap.takeoff(3.0) is Result.FAILED  # not armed
    assert ap.arm() is Result.ACCEPTED
    _run(ap, 2.9)
    assert ap.armed
    _run(ap, 0.2)
    assert not ap.armed, "armed on the ground without take-off for auto_disarm_s"


def test_takeoff_land_disarms_after_touchdown():
    ap = _autopilot(prearm_delay_s=0.0)
    ap.set_mode(MODE["guided"])
    ap.arm()
    assert ap.takeoff(3.0) is Result.ACCEPTED and ap.landed_state() is Landed.TAKEOFF
    _run(ap, 8.0)
    assert ap.landed_state() is Landed.IN_AIR and abs(ap.vehicle.pos[2] + 3.0) < 0.3
    assert ap.disarm() is Result.FAILED  # not in flight
    ap.set_mode(MODE["land"])
    assert ap.landed_state() is Landed.LANDING
    _run(ap, 4.0)
    assert ap.armed and ap.vehicle.vel[2] == pytest.approx(0.5, abs=0.1)  # LAND_SPEED
    _run(ap, 6.0)
    assert not ap.armed and ap.vehicle.on_ground and ap.landed_state() is Landed.ON_GROUND


def test_gcs_failsafe_returns_home_and_lands():
    ap = _autopilot(prearm_delay_s=0.0, gcs_failsafe_s=2.0, rtl_alt_m=6.0)
    ap.set_mode(MODE["guided"])
    ap.arm()
    ap.takeoff(3.0)
    _run(ap, 6.0)
    ap.position_target((8.0, -4.0, -3.0), None, None)
    _run(ap, 10.0)
    assert ap.mode == MODE["guided"] and not ap.gcs_failsafe  # heartbeats keep coming
    _run(ap, 2.5, heartbeat=False)
    assert ap.gcs_failsafe and ap.mode == MODE["rtl"]
    assert any("GCS Failsafe" in text for _, text in ap.messages)
    _run(ap, 40.0, heartbeat=False)
    assert not ap.armed and math.hypot(ap.vehicle.pos[0], ap.vehicle.pos[1]) < 1.0


def test_position_targets_only_count_in_guided_while_flying():
    ap = _autopilot(prearm_delay_s=0.0)
    ap.set_mode(MODE["guided"])
    ap.arm()
    assert not ap.position_target((5.0, 0.0, -3.0), None, None)  # on the ground: ignored (ArduPilot too)
    ap.takeoff(2.0)
    assert ap.position_target((5.0, 0.0, -3.0), None, None)
    ap.set_mode(MODE["loiter"])
    assert not ap.position_target((9.0, 0.0, -3.0), None, None)
