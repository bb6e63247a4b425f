"""Helpers of the dji_can tests: poll a group on the wall clock, as its agent does."""

from __future__ import annotations

import time

from spirob_fleet.backends import dji_can
from spirob_fleet.cable import GroupState


def run(group: dji_can.DjiCanGroup, seconds: float) -> GroupState:
    """Poll `group` every 2 ms for `seconds`; the last state."""
    end = time.monotonic() + seconds
    state = group.poll(time.monotonic())
    while time.monotonic() < end:
        time.sleep(0.002)
        state = group.poll(time.monotonic())
    return state
