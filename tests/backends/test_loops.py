"""The cable loops' signs, limits and mode switches (cable units: positive force pulls in)."""

from __future__ import annotations

import math

import pytest

from spirob_fleet.backends.loops import CableLoop, LoopGains
from spirob_fleet.cable import CableMode


def loop() -> CableLoop:
    return CableLoop(LoopGains.for_mass(1.3, 15.0, 3.0), max_speed_m_s=0.2, max_pull_n=60.0, max_push_n=100.0)


def test_gains_scale_with_mass_and_bandwidth() -> None:
    g = LoopGains.for_mass(2.0, 10.0, 2.0)
    assert g.speed_p_n_s_m == pytest.approx(2.0 * 2 * math.pi * 10.0)
    assert g.position_p_1_s == pytest.approx(2 * math.pi * 2.0)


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
    assert loop().step(CableMode.SPEED, 0.2, 0.0, -5.0, 0.001) == -100.0


def test_position_setpoint_far_away_asks_at_most_the_speed_limit() -> None:
    # at the speed limit the loop asks no more force: the reference speed is clamped to 0.2 m/s
    assert loop().step(CableMode.POSITION, -10.0, 0.0, -0.2, 0.001) == pytest.approx(0.0, abs=1e-9)


def test_switching_modes_does_not_kick() -> None:
    c = loop()
    c.step(CableMode.FORCE, 20.0, 0.0, 0.0, 0.001)
    assert c.step(CableMode.SPEED, 0.0, 0.0, 0.0, 0.001) == pytest.approx(20.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_blind_loop_does_not_drive(bad: float) -> None:
    assert loop().step(CableMode.POSITION, bad, 0.0, 0.0, 0.001) == 0.0
    assert loop().step(CableMode.SPEED, 0.0, 0.0, bad, 0.001) == 0.0
    assert loop().step(CableMode.POSITION, 0.0, bad, 0.0, 0.001) == 0.0
