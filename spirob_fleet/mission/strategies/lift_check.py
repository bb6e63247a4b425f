"""Lift evidence on drone steps: the scene objects' heights before, during and after each drone action.

spec.py has no `check_lifted` step yet, so this reuses the `drone` step type: its behaviour is the
DroneLink action of spirob_fleet.mission.drone_step, unchanged, plus measured values taken from the
simulations of the mission's scene (nothing on hardware, where there is no ground truth):
`objects_z_m` ({"device/object": [z at the start, z at the end]}), `objects_rise_m`, the drone's own
`drone_rise_m` (from its telemetry), `lifted` ({"device/object": bool}: the object rose with the
drone, by at least LIFTED_FRACTION of a climb of at least MIN_CLIMB_M), and `track`: samples every
SAMPLE_S through the action of the drone's height (telemetry), each object's height and the arm's
base height (its mount, in the simulation) with the simulation's own clock.

The arm's simulation may run slower than real time (a curled arm holding a barrel needs ~1.5 CPU-s
per simulated second): it then lags the device clock and replays the drone's path later (see
backends/sim.py). Waiting for it at every step does not converge (each wait adds lag the slower
simulation must replay), so the steps wait only where the physics needs it: a `hold` (a hover to
act from, e.g. before a whip) starts once the simulation has caught up with its start, and a descent
ends once the simulation has reached the drone's arrival (so that a release after "lower the
barrel" finds the barrel lowered there too). Each wait is at most SYNC_WALL_S.

Whether a held object went up with the drone is judged on the simulation's own clock, with no
waiting: a `whip_curl` that found its target held records it, with the arm's base (mount) height
and the object's height in the simulation then, in `ctx.variables[HELD_KEY]`; at the end of every
drone step, if the simulated mount has by then risen at least MIN_CLIMB_M above that reference,
the object must have risen by at least LIFTED_FRACTION of it (`held_lift`), else the step *fails*
(it is no longer in the arm). An arm whose cables are all relaxed has let go: not judged.
"""

from __future__ import annotations

import time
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
SAMPLE_S = 0.25
"""Wall time between two samples of the track."""
SYNC_WALL_S = 60.0
"""The longest wait for the arm's simulation to catch up."""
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


def _drone_up_m(ctx: MissionContext, device: str) -> float | None:
    link = ctx.drones.get(device)
    if link is None:
        return None
    up = -float(link.state().position_ned_m[2])
    return up if up == up else None  # NaN before the first position


def _sim_sample(ctx: MissionContext, device: str) -> dict[str, Any]:
    """The arm's base height and clock in its simulation (empty if it cannot tell)."""
    out: dict[str, Any] = {}
    try:
        out["sim_s"] = round(float(ctx.fleet.state(device).stamp_s), 3)
        points = _body_points(ctx, device)
        if points is not None and len(points):
            out["mount_z_m"] = round(float(points[-1][2]), 4)  # the arm's base unit, at its mount
    except (SpirobError, AttributeError, IndexError, TypeError):
        pass
    return out


def _body_points(ctx: MissionContext, device: str) -> Any:
    """The arm's unit positions in its simulation (tip first), through whichever fleet runs it (the
    FleetPort has no body_points: the live fleet's client or the local fleet's backend)."""
    client = getattr(ctx.fleet, "client", None)
    if client is not None:
        return client.command(device, "body_points")["value"]
    backend = getattr(ctx.fleet, "backends", {}).get(device)
    return None if backend is None else backend.body_points()


def _device_now_s(ctx: MissionContext, device: str) -> float | None:
    """The device clock now, as the agent tells it (its simulation's stamp plus its lag); None when
    the fleet has no lag to tell (in-process devices run on one simulated clock)."""
    client = getattr(ctx.fleet, "client", None)
    if client is None:
        return None
    try:
        reply = client.command(device, "state")
    except SpirobError:
        return None
    lag = reply.get("sim_lag_s")
    return None if lag is None else float(reply["stamp_s"]) + float(lag)


def _holds(ctx: MissionContext, device: str) -> bool:
    """The arm still pulls at least one cable (it has not let go)."""
    try:
        modes = ctx.fleet.state(device).modes
    except SpirobError:
        return False
    return any(getattr(m, "value", m) != "relaxed" for m in modes)


class DroneLiftBehaviour(DroneBehaviour):
    """The `drone` step's behaviour, met by the arm's simulation at its start and end, plus the scene
    objects' heights through it; fails a climb that left a held object behind."""

    def start(self, ctx: MissionContext) -> None:
        self._ctx_started = False
        self._devices = sorted({device for device, _ in ctx.scene_names})
        self._sync = self._sync_targets(ctx) if self._devices and self.step.action == "hold" else {}
        self._sync_until = time.monotonic() + SYNC_WALL_S
        self._track: list[dict[str, Any]] = []
        self._end_sync: dict[str, float] | None = None
        self._waited_s = {"start": 0.0, "end": 0.0}
        self._wait_from = time.monotonic()
        if not self._sync:
            self._begin(ctx)

    def _begin(self, ctx: MissionContext) -> None:
        self._waited_s["start"] = round(time.monotonic() - self._wait_from, 3)
        self._z0 = object_heights(ctx)
        self._up0 = _drone_up_m(ctx, self.step.device)
        self._t0 = time.monotonic()
        self._next_sample = self._t0
        self._ctx_started = True
        super().start(ctx)

    def _sync_targets(self, ctx: MissionContext) -> dict[str, float]:
        """The device clock now, per simulated device that has one: where its simulation must get."""
        out = {}
        for device in self._devices:
            now = _device_now_s(ctx, device)
            if now is not None:
                out[device] = now
        return out

    def _caught_up(self, ctx: MissionContext, targets: dict[str, float]) -> bool:
        if time.monotonic() > self._sync_until:
            return True
        for device, target in targets.items():
            try:
                if float(ctx.fleet.state(device).stamp_s) < target:
                    return False
            except SpirobError:
                continue
        return True

    def _sample(self, ctx: MissionContext) -> None:
        now = time.monotonic()
        if now < self._next_sample:
            return
        self._next_sample = now + SAMPLE_S
        up = _drone_up_m(ctx, self.step.device)
        sample: dict[str, Any] = {"t_s": round(now - self._t0, 3),
                                  "drone_up_m": None if up is None else round(up, 4),
                                  "objects_z_m": object_heights(ctx)}
        for device in self._devices:
            sample[device] = _sim_sample(ctx, device)
        self._track.append(sample)

    def update(self, ctx: MissionContext) -> Status:
        if not self._ctx_started:
            if not self._caught_up(ctx, self._sync):
                return Status.RUNNING
            self._begin(ctx)
        if self._z0:
            self._sample(ctx)
        status = super().update(ctx)
        if status is Status.RUNNING or not self._devices:
            return status
        up1 = _drone_up_m(ctx, self.step.device)
        descended = self._up0 is not None and up1 is not None and self._up0 - up1 >= MIN_CLIMB_M
        if status is Status.SUCCESS and descended:
            if self._end_sync is None:
                self._end_sync = self._sync_targets(ctx)
                self._sync_until = time.monotonic() + SYNC_WALL_S
                self._wait_from = time.monotonic()
            if not self._caught_up(ctx, self._end_sync):
                return Status.RUNNING
            self._waited_s["end"] = round(time.monotonic() - self._wait_from, 3)
        self.measured["sim_wait_s"] = self._waited_s
        if not self._z0:
            return status
        self._next_sample = 0.0
        self._sample(ctx)
        evidence = lift_evidence(self._z0, object_heights(ctx), self._up0, up1)
        evidence["track"] = self._track
        held = held_lift(ctx, self._track[-1])
        if held:
            evidence["held_lift"] = held
        self.measured.update(evidence)
        if status is not Status.SUCCESS:
            return status
        dropped = [k for k, v in held.items() if v.get("lifted") is False]
        if dropped:
            text = ", ".join(f"{k} rose {held[k]['object_rise_m']:.3f} m" for k in dropped)
            rise = held[dropped[0]]["mount_rise_m"]
            return self.fail(f"the arm's base rose {rise:.3f} m in its simulation since the grasp but "
                             f"{text} (not lifted: it is no longer in the arm)")
        return status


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
