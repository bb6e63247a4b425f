"""The World: pacing at a multiple of real time, every object kind, instability reported as a fault."""

from __future__ import annotations

import math

import pytest

from spirob_fleet.backends.sim import create
from spirob_fleet.cable import Lifecycle
from spirob_fleet.design import preset
from spirob_fleet.sim import SimOptions, World, scenes

from .conftest import gripper_config


class _FakeClock:
    """A clock that only moves when the world sleeps (so pacing is checked without timing)."""

    def __init__(self) -> None:
        self.now = 100.0
        self.slept = 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept += seconds
        self.now += seconds


def test_run_paces_to_the_chosen_multiple_of_real_time():
    world = World(scenes.build("table", preset("fig2d_taper15"), SimOptions()))
    clock = _FakeClock()
    factor = world.run(0.5, realtime_factor=2.0, clock=clock, sleep=clock.sleep)
    assert world.time_s == pytest.approx(0.5, abs=1e-9)
    assert clock.slept == pytest.approx(0.25, abs=0.006)  # 0.5 s of sim at 2x takes 0.25 s of wall time
    assert factor == pytest.approx(2.0, rel=0.03)
    free = world.run(0.1)  # as fast as it can: no sleeping, a real (positive) rate
    assert free > 0 and world.time_s == pytest.approx(0.6, abs=1e-9)


@pytest.mark.parametrize("spec", [
    {"kind": "cylinder", "diameter_m": 0.0056, "height_m": 0.05},
    {"kind": "cylinder", "diameter_m": 0.115, "height_m": 0.05},
    {"kind": "sphere", "diameter_m": 0.04},
    {"kind": "box", "size_m": (0.03, 0.04, 0.05)},
    {"kind": "egg", "diameter_m": 0.043, "length_m": 0.057},
    {"kind": "tree", "branches": 16},
    {"kind": "pot", "diameter_m": 0.16},
])
def test_every_object_kind_stands_in_the_gripper_scene(spec):
    group = create(gripper_config(mount_position_m=(0.0, 0.0, 0.8)))
    try:
        name = group.add_object({**spec, "position_m": (0.0, 0.0, 0.1)})
        group.poll(0.0)
        group.poll(0.3)
        (x, y, z), _ = group.object_poses()[name]
        assert abs(x) < 0.05 and abs(y) < 0.05 and -0.001 <= z < 0.11  # fell onto the floor, stayed near
        group.remove_object(name)
        assert name not in group.object_poses()
    finally:
        group.close()


def test_instability_puts_the_device_in_fault():
    group = create(gripper_config())
    try:
        group.poll(0.0)
        group.activate()
        group.poll(0.05)
        group.world.data.qvel[:] = 1e12  # a blow-up MuJoCo catches and resets
        group.poll(0.06)
        assert group.lifecycle is Lifecycle.FAULT and "unstable" in group.fault
        # the reset is the acknowledgement: physics back at the start pose, motors relaxed
        group.reset_fault()
        assert group.lifecycle is Lifecycle.INACTIVE and group.fault is None
        state = group.poll(0.1)
        assert state.fault is None and all(math.isfinite(c.length_m) for c in state.cables)
    finally:
        group.close()
