"""The motor current rises when the arm, pulled in speed mode, meets an object (the paper's contact sensing).

As in the paper, the detection threshold is the largest current seen while moving without contact;
the same motion into a fixed object must cross it once the arm touches, and not before.
"""

from __future__ import annotations

import numpy as np

from spirob_fleet.backends.sim import create
from spirob_fleet.cable import CableCommand, CableMode

from .conftest import planar_config

OBSTACLE = {"kind": "cylinder", "name": "post", "diameter_m": 0.02, "height_m": 0.1,
            "position_m": (0.40, -0.03, 0.05), "fixed": True}


def _reach(with_obstacle: bool) -> tuple[np.ndarray, np.ndarray]:
    group = create(planar_config(seed=3))
    try:
        if with_obstacle:
            group.add_object(OBSTACLE)
        group.poll(0.0)
        group.activate()
        group.command([CableCommand(cable="left", mode=CableMode.SPEED, setpoint=-0.03),
                       CableCommand(cable="right", mode=CableMode.RELAXED)])
        current, force = [], []
        for k in range(1, 301):
            state = group.poll(0.01 * k)
            current.append(abs(state.cables[0].motor_current_a))
            force.append(group.contact_force_n("post") if with_obstacle else 0.0)
        return np.array(current), np.array(force)
    finally:
        group.close()


def test_motor_current_rises_on_contact():
    free, _ = _reach(with_obstacle=False)
    hit, force = _reach(with_obstacle=True)
    threshold = free.max()
    touching = force > 0.05
    assert touching.any(), "the arm never reached the obstacle"
    first = int(np.argmax(touching))
    crossed = hit > threshold
    crossed_ms = int(np.argmax(crossed)) * 10 if crossed.any() else None
    print(f"\nfree-motion max {threshold:.3f} A; contact at {first * 10} ms; "
          f"with contact up to {hit.max():.3f} A; threshold crossed at {crossed_ms} ms")
    assert not crossed[:first].any()  # no false alarm before the touch
    assert crossed[first:].any()
    assert hit[first + 30:].mean() > 2.0 * threshold
