"""Behaviours of the basic steps: cables, wait, activate, safe, move_mount, scene."""

from __future__ import annotations

import math
from typing import Any

from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.context import MissionContext, cable_indices
from spirob_fleet.mission.device_sync import DeviceSync
from spirob_fleet.mission.port import cable_reading

HOLD_STALL_WALL_S = 20.0
"""A cables hold fails when the device's clock lags the wall by more than this (no telemetry)."""
POSITION_TOLERANCE_M = 0.005
"""A mount move is done when the mount has stopped within this distance of its target."""


class CablesBehaviour(Behaviour):
    """Send the settings, then hold for `hold_s` of the device's own clock (its telemetry's stamp: a
    simulation slower than real time holds for its own hold_s, not the wall's). A lagging simulation
    first catches up with the device clock (mission/device_sync.py): a release sent while it still
    replays the drone's descent would drop the barrel in the air. With `sync: false` the settings go
    at once, to the simulation's present (a release after a set_down, whose simulation has already
    felt the barrel on the pad: waiting would put it another r⁻¹ times further behind)."""

    def start(self, ctx: MissionContext) -> None:
        ctx.drive(self.step.device)
        self._sync = DeviceSync(ctx, self.step.device) if self.step.sync else None
        self._stamp0_s: float | None = None
        self._send(ctx)

    resume = start  # after a pause (the devices held), send the settings again and hold afresh

    def _send(self, ctx: MissionContext) -> None:
        if self._sync is not None and not self._sync.reached(ctx):
            return
        commands = [{"cable": s.cable, "mode": s.mode.value, "setpoint": s.setpoint} for s in self.step.set]
        ctx.fleet.set_cables(self.step.device, commands)
        self._stamp0_s = float(ctx.fleet.state(self.step.device).stamp_s)
        self._wall0_s = ctx.now_s()
        if self._sync is not None and self._sync.waited_s > 0:
            self.measured["device_sync_s"] = round(self._sync.waited_s, 2)

    def update(self, ctx: MissionContext) -> Status:
        if self._stamp0_s is None:
            self._send(ctx)
            return Status.RUNNING
        held_s = float(ctx.fleet.state(self.step.device).stamp_s) - self._stamp0_s
        if held_s >= self.step.hold_s:
            return self.succeed(held_device_s=round(held_s, 3))
        if ctx.now_s() - self._wall0_s > self.step.hold_s + HOLD_STALL_WALL_S:
            waited_s = ctx.now_s() - self._wall0_s
            return self.fail(f"{self.step.device}'s clock covered {held_s:.2f} s of the "
                             f"{self.step.hold_s:g} s hold in {waited_s:.0f} s (no telemetry?)")
        return Status.RUNNING


class WaitBehaviour(Behaviour):
    """A time, or a condition on one telemetry field (the timeout is the step's)."""

    def update(self, ctx: MissionContext) -> Status:
        step = self.step
        if step.duration_s is not None:
            return Status.SUCCESS if self.elapsed_s(ctx) >= step.duration_s else Status.RUNNING
        cond = step.until
        (index,) = cable_indices(ctx, cond.device, [cond.cable],
                                 hint="name one of its cables (or an index) in `until.cable`")
        value = cable_reading(ctx.fleet.state(cond.device), index, cond.field)
        self.measured[cond.field] = value
        above = cond.above is None or value > cond.above
        below = cond.below is None or value < cond.below
        return self.succeed(f"{cond.field} = {value:.4g}") if above and below else Status.RUNNING


class ActivateBehaviour(Behaviour):
    """Activate each device."""

    def start(self, ctx: MissionContext) -> None:
        for device in self.step.devices:
            ctx.fleet.activate(device)
            ctx.drive(device)


class SafeBehaviour(Behaviour):
    """Put each device in its safe state."""

    def start(self, ctx: MissionContext) -> None:
        action = self.step.action.value if self.step.action else None
        for device in self.step.devices:
            ctx.fleet.safe(device, action)


class MoveMountBehaviour(Behaviour):
    """Command the move, then wait until the mount has stopped at its target."""

    def start(self, ctx: MissionContext) -> None:
        ctx.drive(self.step.device)
        self.expected_s = ctx.fleet.move(self.step.device, list(self.step.position_m), self.step.speed_m_s)
        self.measured["planned_duration_s"] = self.expected_s

    resume = start  # after a pause (the mount held), command the move again

    def update(self, ctx: MissionContext) -> Status:
        state = ctx.fleet.state(self.step.device)
        error = math.dist(state.position_m, self.step.position_m)
        if state.fault:
            return self.fail(f"mount fault: {state.fault}")
        if not state.moving and error < POSITION_TOLERANCE_M:
            return self.succeed(f"at target ({error * 1000:.1f} mm)", position_error_m=error)
        return Status.RUNNING


class SceneBehaviour(Behaviour):
    """Add and remove objects in a simulated device; on hardware, do nothing and say so."""

    def start(self, ctx: MissionContext) -> None:
        device = self.step.device
        if not ctx.fleet.is_simulated(device):
            self.message = f"{device} is not simulated: scene step ignored"
            return
        for name in self.step.remove:
            ctx.fleet.remove_object(device, ctx.scene_name(device, name))
            ctx.scene_names.pop((device, name), None)
        for spec in self.step.add:
            place_object(ctx, device, spec)


def place_object(ctx: MissionContext, device: str, spec: dict[str, Any]) -> str:
    """Add one object to a device's simulation and remember its name there."""
    actual = ctx.fleet.add_object(device, dict(spec))
    ctx.scene_names[(device, spec.get("name") or actual)] = actual
    return actual
