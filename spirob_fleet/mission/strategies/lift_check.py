"""The `check_lifted` step: did a held object go up with the arm? Judged in the arm's simulation.

A `whip_curl` or `whip_grasp` that finds its target held records it (`held_reference`), with the
arm's base (mount) height and the object's height in the simulation then, in
`ctx.variables[HELD_KEY]`. A later `check_lifted` (after the climb) waits until the arm's simulation
has caught up with the device clock (it may run slower than real time: a curled arm holding a barrel
needs ~1.5 CPU-s per simulated second; mission/device_sync.py), then compares: once the base has risen
at least MIN_CLIMB_M since the grasp, the object must have risen by at least LIFTED_FRACTION of it,
else the step fails (it is no longer in the arm). An arm whose cables are all relaxed has let go.
On hardware there is no scene to judge from: the step says so (`judged: false`) and succeeds.

This used to ride on the `drone` step by registering that step type a second time; it is its own
step now, so the `drone` step stays the DroneLink action of spirob_fleet.mission.drone_step.
"""

from __future__ import annotations

from typing import Any

from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.context import MissionContext
from spirob_fleet.mission.device_sync import DeviceSync

MIN_CLIMB_M = 0.2
"""The rise of the arm's base since the grasp is a climb (and `lifted` is judged) from this much …"""
LIFTED_FRACTION = 0.8
"""… and the object is lifted with it when it rose by at least this fraction of that climb."""
HELD_KEY = "_held_objects"
"""ctx.variables key: {"device/object": {"device", "mount_z_m", "object_z_m"}} of the objects a
whip_curl holds, with the simulated heights when it found them held."""


def object_heights(ctx: MissionContext) -> dict[str, float]:
    """World z (m) of every mission object in a simulated device, keyed "device/object"."""
    heights: dict[str, float] = {}
    for device, names in _by_device(ctx).items():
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


def _by_device(ctx: MissionContext) -> dict[str, list[tuple[str, str]]]:
    by_device: dict[str, list[tuple[str, str]]] = {}
    for (device, name), actual in ctx.scene_names.items():
        by_device.setdefault(device, []).append((name, actual))
    return by_device


def _sim_sample(ctx: MissionContext, device: str) -> dict[str, Any]:
    """The arm's base height and clock in its simulation (empty if it cannot tell)."""
    out: dict[str, Any] = {}
    try:
        out["sim_s"] = round(float(ctx.fleet.state(device).stamp_s), 3)
        points = ctx.fleet.body_points(device)
        if len(points):
            out["mount_z_m"] = round(float(points[-1][2]), 4)  # the arm's base unit, at its mount
    except (SpirobError, AttributeError, IndexError, TypeError):
        pass
    return out


def _holds(ctx: MissionContext, device: str) -> bool:
    """The arm still pulls at least one cable (it has not let go)."""
    try:
        modes = ctx.fleet.state(device).modes
    except SpirobError:
        return False
    return any(getattr(m, "value", m) != "relaxed" for m in modes)


class CheckLiftedBehaviour(Behaviour):
    """Wait for the arm's simulation to reach the device clock, then judge the held object's rise."""

    def start(self, ctx: MissionContext) -> None:
        self._sync = DeviceSync(ctx, self.step.device)

    def update(self, ctx: MissionContext) -> Status:
        step = self.step
        if not self._sync.reached(ctx):
            return Status.RUNNING  # the arm's simulation has not reached the device clock yet
        self.measured["device_sync_s"] = round(self._sync.waited_s, 2)
        if not ctx.fleet.is_simulated(step.device):
            return self.succeed("not judged: no scene on hardware", judged=False)
        sample = {step.device: _sim_sample(ctx, step.device), "objects_z_m": object_heights(ctx)}
        key = f"{step.device}/{step.object}"
        held = held_lift(ctx, sample).get(key)
        if held is None:
            return self.fail(f"{step.object!r} is not held by {step.device} (no grasp found it held, "
                             "or the arm let go)", judged=True)
        self.measured.update(judged=True, **held)
        if held["lifted"] is None:
            return self.fail(f"the arm's base rose only {held['mount_rise_m']:.3f} m since the grasp "
                             f"(less than {MIN_CLIMB_M} m): climb before checking")
        if not held["lifted"]:
            return self.fail(f"the arm's base rose {held['mount_rise_m']:.3f} m since the grasp but "
                             f"{step.object!r} rose {held['object_rise_m']:.3f} m (not lifted: it is no "
                             "longer in the arm)")
        return self.succeed(f"{step.object!r} rose {held['object_rise_m']:.3f} m with the arm's base "
                            f"({held['mount_rise_m']:.3f} m)")


def held_reference(ctx: MissionContext, device: str, name: str) -> None:
    """Record that `device` holds the mission object `name`, with the simulated heights now."""
    heights = object_heights(ctx)
    sample = _sim_sample(ctx, device)
    key = f"{device}/{name}"
    ctx.variables.setdefault(HELD_KEY, {})[key] = {
        "device": device, "mount_z_m": sample.get("mount_z_m"), "object_z_m": heights.get(key)}


def held_lift(ctx: MissionContext, sample: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """For each held object whose arm still pulls: its rise and its arm's base rise in the simulation
    since the grasp, and `lifted` once the base rose at least MIN_CLIMB_M (None before)."""
    out: dict[str, dict[str, Any]] = {}
    for key, ref in ctx.variables.get(HELD_KEY, {}).items():
        device = ref["device"]
        mount_z = sample.get(device, {}).get("mount_z_m")
        object_z = sample.get("objects_z_m", {}).get(key)
        if None in (mount_z, object_z, ref["mount_z_m"], ref["object_z_m"]) or not _holds(ctx, device):
            continue
        mount_rise, object_rise = mount_z - ref["mount_z_m"], object_z - ref["object_z_m"]
        lifted = None if mount_rise < MIN_CLIMB_M else bool(object_rise >= LIFTED_FRACTION * mount_rise)
        out[key] = {"mount_rise_m": round(mount_rise, 4), "object_rise_m": round(object_rise, 4),
                    "sim_s": sample.get(device, {}).get("sim_s"), "lifted": lifted}
    return out
