"""The one transmission and the one cable loop: signs, limits, mode switches (positive force pulls in)."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from spirob_fleet.cable import CableMode
from spirob_fleet.drivetrain import CableLoop, LoopGains, Transmission
from spirob_fleet.motors import ENCODER_TICKS, GM6020, M2006

SPOOL = Transmission(M2006, 0.012, 1)


def loop(gains: LoopGains | None = None) -> CableLoop:
    return CableLoop(gains or LoopGains(), SPOOL, max_speed_m_s=0.2, max_tension_n=60.0)


@pytest.mark.parametrize("direction", [1, -1])
def test_transmission_round_trips_and_signs(direction: int) -> None:
    t = Transmission(GM6020, 0.015, direction)
    assert t.length_m(t.output_rad(-0.04)) == pytest.approx(-0.04)
    assert t.speed_m_s(t.output_rad_s(0.1)) == pytest.approx(0.1)
    assert t.tension_n(t.current_a(25.0)) == pytest.approx(25.0)
    assert t.force_n(t.torque_nm(7.0)) == pytest.approx(7.0)
    # pulling in (positive force) turns the motor the way `direction` says, and shortens the cable
    assert math.copysign(1, t.current_a(10.0)) == direction
    assert t.length_m(direction * 1.0) < 0
    assert t.rotor_ticks_to_output_rad(ENCODER_TICKS) == pytest.approx(2 * math.pi)


def test_gearbox_and_reflected_mass() -> None:
    assert SPOOL.rotor_ticks_to_output_rad(36 * ENCODER_TICKS) == pytest.approx(2 * math.pi)
    assert SPOOL.rotor_rpm_to_output_rad_s(36 * 60) == pytest.approx(2 * math.pi)
    assert SPOOL.reflected_mass_kg == pytest.approx(M2006.rotor_inertia_kg_m2 / 0.012**2)
    assert SPOOL.max_force_n == pytest.approx(0.18 * 10.0 / 0.012)


def test_bad_transmission_and_gains_are_refused() -> None:
    with pytest.raises(ValueError, match="spool radius"):
        Transmission(GM6020, 0.0)
    with pytest.raises(ValueError, match="direction"):
        Transmission(GM6020, 0.01, 2)
    with pytest.raises(ValidationError):
        LoopGains(speed_bandwidth_rad_s=-1.0)
    with pytest.raises(ValidationError):
        LoopGains.model_validate({"speed_bandwidth_hz": 15})


def test_speed_gain_scales_with_the_spool_inertia() -> None:
    # the same bandwidths give the same closed loop on any spool: P gain = reflected mass · bandwidth
    small = CableLoop(LoopGains(), Transmission(M2006, 0.006), max_speed_m_s=0.2, max_tension_n=1e3)
    big = CableLoop(LoopGains(), Transmission(M2006, 0.012), max_speed_m_s=0.2, max_tension_n=1e3)
    f_small = small.step(CableMode.SPEED, 0.0, 0.0, 0.001, 1e-9)
    f_big = big.step(CableMode.SPEED, 0.0, 0.0, 0.001, 1e-9)
    assert f_small / f_big == pytest.approx(4.0, rel=1e-3)


def test_signs() -> None:
    # paying out faster than asked → pull; cable longer than its setpoint → pull (pay in)
    assert loop().step(CableMode.SPEED, 0.0, 0.0, 0.05, 0.001) > 0
    assert loop().step(CableMode.SPEED, 0.0, 0.0, -0.05, 0.001) < 0
    assert loop().step(CableMode.POSITION, -0.01, 0.0, 0.0, 0.001) > 0
    assert loop().step(CableMode.POSITION, 0.01, 0.0, 0.0, 0.001) < 0
    assert loop().step(CableMode.FORCE, 12.5, 0.0, 0.3, 0.001) == 12.5
    assert loop().step(CableMode.RELAXED, 0.0, 0.0, 0.3, 0.001) == 0.0


def test_limits_clamp_pull_and_push() -> None:
    assert loop().step(CableMode.SPEED, -0.2, 0.0, 5.0, 0.001) == 60.0  # never beyond max tension
    assert loop().step(CableMode.SPEED, 0.2, 0.0, -5.0, 0.001) == pytest.approx(-SPOOL.max_force_n)


def test_position_setpoint_far_away_asks_at_most_the_speed_limit() -> None:
    # at the speed limit the loop asks no more force: the reference speed is clamped to 0.2 m/s
    assert loop(LoopGains(speed_integral_rad_s=0.0)).step(CableMode.POSITION, -10.0, 0.0, -0.2, 0.001) \
        == pytest.approx(0.0, abs=1e-9)


def test_switching_modes_does_not_kick() -> None:
    c = loop()
    c.step(CableMode.FORCE, 20.0, 0.0, 0.0, 0.001)
    assert c.step(CableMode.SPEED, 0.0, 0.0, 0.0, 0.001) == pytest.approx(20.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_blind_loop_does_not_drive(bad: float) -> None:
    assert loop().step(CableMode.POSITION, bad, 0.0, 0.0, 0.001) == 0.0
    assert loop().step(CableMode.SPEED, 0.0, 0.0, bad, 0.001) == 0.0
    assert loop().step(CableMode.POSITION, 0.0, bad, 0.0, 0.001) == 0.0
