"""The bus owner's loop thread asks for SCHED_FIFO: granted it runs above every normal task, refused it
says why and runs as before (its ticks then come late under load, and the loop scales its gains down)."""

from __future__ import annotations

import os
import threading

import pytest

from spirob_fleet.backends.realtime import request_realtime
from spirob_fleet.cable.models import CableMode
from spirob_fleet.drivetrain.loop import MAX_BANDWIDTH_DT, CableLoop, LoopGains


def _in_a_thread() -> tuple[str | None, int]:
    out: list = []

    def run() -> None:
        out.append((request_realtime(), os.sched_getscheduler(0)))

    t = threading.Thread(target=run)
    t.start()
    t.join()
    return out[0]


def test_the_calling_thread_gets_fifo_or_a_reason_and_only_that_thread() -> None:
    refused, policy = _in_a_thread()
    if refused is None:
        assert policy == os.SCHED_FIFO
    else:
        assert "SCHED_FIFO refused" in refused and policy == os.SCHED_OTHER
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the test's own thread is untouched


def test_a_priority_outside_fifos_range_is_refused() -> None:
    with pytest.raises(ValueError, match=r"outside 1\.\.99"):
        request_realtime(0)


class _Spool:
    reflected_mass_kg = 0.5
    max_force_n = 1000.0


def test_a_late_tick_moves_the_speed_loop_at_most_deadbeat() -> None:
    """On a spool of mass m, one tick of dt under force F changes the speed by F·dt/m. At 300 rad/s a
    10 ms tick would overshoot the error threefold (and ring); the loop caps it at one error's worth."""
    gains = LoopGains(speed_bandwidth_rad_s=300.0, speed_integral_rad_s=0.0)
    for dt_s in (0.001, 0.01, 0.05):
        loop = CableLoop(gains, _Spool(), max_speed_m_s=1.0, max_tension_n=1000.0)  # type: ignore[arg-type]
        force_n = loop.step(CableMode.SPEED, 0.0, 0.0, 0.1, dt_s)  # paying out at 0.1 m/s, asked 0
        correction_m_s = force_n * dt_s / _Spool.reflected_mass_kg
        assert correction_m_s <= 0.1 * MAX_BANDWIDTH_DT + 1e-12
        if dt_s == 0.001:
            assert correction_m_s == pytest.approx(0.1 * 300.0 * 0.001)  # on time: the full gain
