"""What the simulation says about an octopus grasp: first touch, and whether the object is held.

Only for simulated devices (their scene answers `object_poses` and `contact_force_n`); on hardware
the watch does nothing and the step's outcome rests on the cables alone. The object watched is the
target's (by name), or the scene object nearest the target position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.context import MissionContext

MIN_HOLD_CONTACT_N = 0.05
"""The arm touches the object when their normal contact force is above this."""
HELD_FRACTION = 0.9
"""The object is held when the arm touches it in at least this fraction of the hold check's samples."""
DROP_M = 0.03
"""The object is dropped if it ends this much lower than it started (it fell off the arm)."""
NEAREST_OBJECT_M = 0.15
"""A position target watches the scene object nearest to it, if within this distance."""


@dataclass
class SceneWatch:
    """Samples the watched object's contact force and pose during the grasp."""

    device: str
    name: str | None
    start_position: tuple[float, float, float] | None = None
    first_touch_s: float | None = None
    hold_forces: list[float] = field(default_factory=list)

    @classmethod
    def open(cls, ctx: MissionContext, device: str, target: Any, position: tuple | None) -> SceneWatch:
        """A watch on the target's object, or an idle one (hardware, or no object near the target)."""
        if not ctx.fleet.is_simulated(device):
            return cls(device, None)
        try:
            poses = ctx.fleet.object_poses(device)
        except SpirobError:
            return cls(device, None)
        name = None
        if target.object is not None:
            name = ctx.scene_name(device, target.object)
        elif position is not None and poses:
            near = min(poses, key=lambda n: math.dist(poses[n][0][:2], position[:2]))
            if math.dist(poses[near][0][:2], position[:2]) < NEAREST_OBJECT_M:
                name = near
        if name not in poses:
            return cls(device, None)
        return cls(device, name, tuple(float(v) for v in poses[name][0]))

    def sample(self, ctx: MissionContext, phase: Any) -> None:
        """One tick: note the first touch, and the contact force while the grasp is checked."""
        if self.name is None:
            return
        force = ctx.fleet.contact_force_n(self.device, self.name)
        if self.first_touch_s is None and force > MIN_HOLD_CONTACT_N:
            self.first_touch_s = ctx.now_s()
        if str(phase) == "holding":
            self.hold_forces.append(force)

    def restart(self) -> None:
        """A new attempt at the same object: its first touch and hold check start over."""
        self.first_touch_s = None
        self.hold_forces = []

    def touch(self, origin_s: float) -> dict[str, Any]:
        """When the scene first saw the arm touch the object (from `origin_s`); empty on hardware."""
        if self.name is None:
            return {}
        return {"scene_first_touch_s": None if self.first_touch_s is None else self.first_touch_s - origin_s}

    def outcome(self, ctx: MissionContext, origin_s: float) -> dict[str, Any]:
        """grasp_held and what decided it (empty on hardware); times from `origin_s`."""
        if self.name is None or not self.hold_forces or self.start_position is None:
            return {}
        end = ctx.fleet.object_poses(self.device)[self.name][0]
        touching = sum(f > MIN_HOLD_CONTACT_N for f in self.hold_forces) / len(self.hold_forces)
        dropped = end[2] < self.start_position[2] - DROP_M
        start_p = math.hypot(*self.start_position[:2])
        return {
            "grasp_held": bool(touching >= HELD_FRACTION and not dropped),
            "scene_object": self.name,
            "scene_first_touch_s": None if self.first_touch_s is None else self.first_touch_s - origin_s,
            "hold_contact_fraction": touching,
            "hold_contact_force_n": sum(self.hold_forces) / len(self.hold_forces),
            "object_dropped": dropped,
            "object_moved_m": math.dist(end, self.start_position),
            "object_towards_base_m": start_p - math.hypot(*end[:2]),
        }
