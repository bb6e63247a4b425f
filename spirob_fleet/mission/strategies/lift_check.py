"""Lift evidence on drone steps: the scene objects' heights before and after each drone action.

spec.py has no `check_lifted` step yet, so this reuses the `drone` step type: its behaviour is the
DroneLink action of spirob_fleet.mission.drone_step, unchanged, plus measured values taken from the
simulations of the mission's scene (nothing on hardware, where there is no ground truth):
`objects_z_m` ({"device/object": [z at the start, z at the end]}), `objects_rise_m`, the drone's own
`drone_rise_m` (from its telemetry), and `lifted` ({"device/object": bool}: the object rose with the
drone, by at least LIFTED_FRACTION of a climb of at least MIN_CLIMB_M). A climb whose object stayed
on the ground is thus recorded as such; making the mission fail on it needs a step of its own.
"""

from __future__ import annotations

from typing import Any

from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.behaviour import Status
from spirob_fleet.mission.build import register_leaf
from spirob_fleet.mission.context import MissionContext
from spirob_fleet.mission.drone_step import DroneBehaviour

MIN_CLIMB_M = 0.2
"""A drone action counts as a climb (and `lifted` is judged) when the drone rose at least this much …"""
LIFTED_FRACTION = 0.8
"""… and an object is lifted with it when it rose by at least this fraction of the drone's climb."""


def object_heights(ctx: MissionContext) -> dict[str, float]:
    """World z (m) of every mission object in a simulated device, keyed "device/object"."""
    heights: dict[str, float] = {}
    by_device: dict[str, list[tuple[str, str]]] = {}
    for (device, name), actual in ctx.scene_names.items():
        by_device.setdefault(device, []).append((name, actual))
    for device, names in by_device.items():
        try:
            if not ctx.fleet.is_simulated(device):
                continue
            poses = ctx.fleet.object_poses(device)
        except SpirobError:
            continue  # evidence only: a device that cannot answer leaves it out
        for name, actual in names:
            if actual in poses:
                heights[f"{device}/{name}"] = round(float(poses[actual][0][2]), 4)
    return heights


def _drone_up_m(ctx: MissionContext, device: str) -> float | None:
    link = ctx.drones.get(device)
    if link is None:
        return None
    up = -float(link.state().position_ned_m[2])
    return up if up == up else None  # NaN before the first position


class DroneLiftBehaviour(DroneBehaviour):
    """The `drone` step's behaviour, plus the scene objects' heights at its start and end."""

    def start(self, ctx: MissionContext) -> None:
        self._z0 = object_heights(ctx)
        self._up0 = _drone_up_m(ctx, self.step.device)
        super().start(ctx)

    def update(self, ctx: MissionContext) -> Status:
        status = super().update(ctx)
        if status is not Status.RUNNING and self._z0:
            self.measured.update(lift_evidence(self._z0, object_heights(ctx), self._up0,
                                               _drone_up_m(ctx, self.step.device)))
        return status


def lift_evidence(z0: dict[str, float], z1: dict[str, float], up0: float | None,
                  up1: float | None) -> dict[str, Any]:
    """Measured values from the objects' heights and the drone's height before and after an action."""
    keys = [k for k in z0 if k in z1]
    out: dict[str, Any] = {
        "objects_z_m": {k: [z0[k], z1[k]] for k in keys},
        "objects_rise_m": {k: round(z1[k] - z0[k], 4) for k in keys},
    }
    if up0 is None or up1 is None:
        return out
    climb = up1 - up0
    out["drone_rise_m"] = round(climb, 4)
    if climb >= MIN_CLIMB_M:
        out["lifted"] = {k: z1[k] - z0[k] >= LIFTED_FRACTION * climb for k in keys}
    return out


register_leaf("drone", DroneLiftBehaviour)
