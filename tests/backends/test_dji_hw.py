"""Real DJI motors on a real CAN bus; opt-in: SPIROB_HW_CAN=can0 SPIROB_HW_MOTORS=GM6020:1,GM6020:2.

Nothing is moved: the motors are read, held where they are (position hold at the present length)
for half a second, then left without torque. Unhook the cables if in doubt.
"""

from __future__ import annotations

import math
import os
import time

import pytest

from spirob_fleet.backends import dji_can
from spirob_fleet.cable import Lifecycle
from spirob_fleet.device_config import DeviceConfig

CHANNEL = os.environ.get("SPIROB_HW_CAN")
pytestmark = pytest.mark.skipif(not CHANNEL, reason="real CAN hardware: set SPIROB_HW_CAN=can0 to run")


def test_real_motors_report_and_hold() -> None:
    motors = os.environ.get("SPIROB_HW_MOTORS", "GM6020:1")
    cables = []
    for i, item in enumerate(motors.split(",")):
        kind, bus_id = item.split(":")
        cables.append({"name": f"c{i}", "motor": kind, "bus_id": int(bus_id)})
    cfg = DeviceConfig.model_validate({
        "name": "hw_check", "kind": "cable_group", "design": "hw", "backend": "dji_can",
        "backends": {"dji_can": {"interface": os.environ.get("SPIROB_HW_INTERFACE", "socketcan"),
                                 "channel": CHANNEL}},
        "homing": {"method": "operator"},
        "cables": cables,
    })
    group = dji_can.create(cfg)
    try:
        state = group.poll(time.monotonic())
        assert state.lifecycle is Lifecycle.CONFIGURED, state.fault
        assert all(math.isfinite(c.length_m) for c in state.cables)
        group.home(confirm_straight=True)  # the check holds the motors where they are: any pose is "home"
        group.activate()
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            state = group.poll(time.monotonic())
            time.sleep(0.01)
        assert state.lifecycle is Lifecycle.ACTIVE, state.fault
        assert all(abs(c.length_m - s) < 0.002 for c, s in zip(state.cables, state.setpoints, strict=True))
    finally:
        group.make_safe()
        group.close()
