"""A simulated mount follows its poses smoothly on the simulation's clock (no teleporting jumps)."""

from __future__ import annotations

import numpy as np
import pytest

from spirob_fleet.backends.sim import create
from spirob_fleet.fleet.stamp_map import RESTART_S, StampMap

from .conftest import drone_arm_config

CLIMB_M_S = 0.4
POSE_HZ = 20.0


@pytest.fixture
def hanging():
    group = create(drone_arm_config())
    try:
        group.poll(100.0)  # the device clock's epoch: sim time 0 is device time 100 s
        yield group
    finally:
        group.close()


def _mount_z(group) -> float:
    return float(group.world.data.mocap_pos[group.world._mount_id][2])


def test_poses_are_interpolated_tick_by_tick_between_their_stamps(hanging) -> None:
    # a climb at 0.4 m/s published at 20 Hz, all of it known before the simulation gets there
    # (a lagging simulation replays it): the mount moves every tick, never more than the climb allows
    z0 = _mount_z(hanging)
    for k in range(11):
        t = 100.0 + k / POSE_HZ
        hanging.set_mount_pose((0.0, 0.0, z0 + CLIMB_M_S * k / POSE_HZ), (1.0, 0.0, 0.0, 0.0),
                               velocity_m_s=(0.0, 0.0, CLIMB_M_S), at_s=t)
    heights = []
    for tick in range(1, 501):
        hanging.poll(100.0 + tick * 0.001)
        heights.append(_mount_z(hanging))
    steps = np.diff(heights)
    assert steps.max() <= CLIMB_M_S * 0.001 * 1.001 and steps.min() >= 0.0
    assert heights[249] - z0 == pytest.approx(CLIMB_M_S * 0.249, abs=1e-6)  # placed before tick 250's physics
    assert heights[-1] - z0 == pytest.approx(CLIMB_M_S * 0.499, abs=1e-6)


def test_after_the_newest_pose_the_mount_moves_on_along_its_velocity_then_holds(hanging) -> None:
    z0 = _mount_z(hanging)
    hanging.set_mount_pose((0.0, 0.0, z0), (1.0, 0.0, 0.0, 0.0), velocity_m_s=(0.0, 0.0, CLIMB_M_S),
                           at_s=100.0)
    hanging.poll(100.05)
    assert _mount_z(hanging) - z0 == pytest.approx(CLIMB_M_S * 0.049, abs=1e-6)
    hanging.poll(100.5)
    assert _mount_z(hanging) - z0 == pytest.approx(CLIMB_M_S * 0.1, abs=1e-6)  # extrapolated 0.1 s at most


def test_a_pose_without_a_stamp_places_the_mount_at_once(hanging) -> None:
    hanging.set_mount_pose((0.5, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0))
    hanging.poll(100.002)
    assert hanging.world.data.mocap_pos[hanging.world._mount_id] == pytest.approx([0.5, 0.0, 1.0])


def test_stamp_map_keeps_the_publishers_spacing_and_drops_the_delivery_jitter() -> None:
    stamps = StampMap()
    delays = [0.030, 0.012, 0.045, 0.010, 0.020, 0.060]
    mapped = [stamps.local_s(1000.0 + 0.05 * k, 5.0 + 0.05 * k + d) for k, d in enumerate(delays)]
    # after the fastest delivery (10 ms) every sample is mapped with that delay: the publisher's spacing
    assert np.diff(mapped[3:]) == pytest.approx([0.05, 0.05])
    assert all(m <= 5.0 + 0.05 * k + d + 1e-12 for k, (m, d) in enumerate(zip(mapped, delays, strict=True)))


def test_stamp_map_starts_again_when_the_publishers_clock_restarts_and_without_a_stamp_is_arrival() -> None:
    stamps = StampMap()
    stamps.local_s(1000.0, 5.0)
    restarted = stamps.local_s(3.0, 6.0)  # the publisher restarted: its stamps fell back 997 s
    assert restarted == pytest.approx(6.0) and RESTART_S < 997
    assert stamps.local_s(3.05, 6.06) == pytest.approx(6.05)
    assert stamps.local_s(None, 7.0) == 7.0
