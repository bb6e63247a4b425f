"""`set_down`: lower what the arm holds until its cables feel the surface take the weight, then hold.

After a grasp the curl cables are locked round the load (position mode), so their motors' tension
carries its weight. Once the load rests on a surface, the tension falls. Measured in the drone_arm
simulation (issue #14): a 0.5 kg barrel held at ~30 N (±0.5 N while it swung), 24.6 N within 1 cm of
touching down, then falling further as the arm was pushed down onto it. A put-down at a fixed height
cannot know where the surface is: the barrel hangs 0.2–0.27 m lower or higher than where it was
grasped (the curl draws the handle up), so the release dropped it and it tipped over.

1. *sync* — a simulation slower than real time first catches up with the device clock
   (mission/device_sync.py), so the carry's tension is read where the drone is now;
2. *baseline* — the mean tension of the load cables over `baseline_s` of device time: the carry;
3. *lower* — the drone's target goes down by INCREMENT_M at a time, at `speed_m_s`. The next
   increment is sent only once the arm's telemetry is stamped after the last one was sent: on a
   lagging simulation the descent waits for it and never runs ahead of what the cables can tell;
4. *set down* — UNLOADED_READINGS telemetry readings in a row with the mean tension `unload_fraction`
   below the carry's: the drone holds where it is (it lags its descending target by a few cm, so it
   stops short of it), and the step succeeds. A target lowered `max_descent_m` without it fails the
   step, the drone held there too (nothing took the load: no surface within reach).
"""

from __future__ import annotations

from typing import Any

from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.build import register_leaf
from spirob_fleet.mission.context import MissionContext, MissionError
from spirob_fleet.mission.device_sync import DeviceSync
from spirob_fleet.mission.port import cable_index, cable_reading

INCREMENT_M = 0.01
"""The descent moves the drone's target by this much at a time."""
UNLOADED_READINGS = 2
"""Set down when this many telemetry readings in a row say so (one reading's noise is ±0.5 N)."""
MIN_CARRY_TENSION_N = 2.0
"""A carry whose load cables pull less than this holds nothing there is to feel set down."""


class SetDownBehaviour(Behaviour):
    """sync → baseline → lower → hold on the tension's fall."""

    def start(self, ctx: MissionContext) -> None:
        step = self.step
        self.link = ctx.drones.get(step.drone)
        if self.link is None:
            raise MissionError(f"no link to the drone {step.drone!r}",
                               hint="run the mission with the drone's device file in the devices folder")
        ctx.drive(step.device)
        names = ctx.fleet.cable_names(step.device)
        try:
            self.cables = [cable_index(names, c) for c in step.load_cables]
        except KeyError as exc:
            raise MissionError(f"{step.device}: {exc.args[0]}",
                               hint="name the cables that carry the load in `load_cables`") from None
        self._begin(ctx)

    def _begin(self, ctx: MissionContext) -> None:
        self.phase = "sync"
        self.sync = DeviceSync(ctx, self.step.device)
        self.samples: list[float] = []
        self.baseline_from_s: float | None = None

    def resume(self, ctx: MissionContext) -> None:
        """After a pause (the engine held the drone): measure the carry again and lower from there."""
        self._begin(ctx)

    def _tension_n(self, state: Any) -> float:
        return sum(cable_reading(state, i, "tension_n") for i in self.cables) / len(self.cables)

    def _send(self, ctx: MissionContext) -> None:
        """The target one increment lower; the next waits for telemetry stamped after this moment."""
        self.target_d += INCREMENT_M  # NED: down is positive
        self.link.set_position_target_ned(self.north, self.east, self.target_d, None)
        self.sent_s = ctx.now_s()
        self.sync = DeviceSync(ctx, self.step.device)

    def _hold(self) -> float:
        """Hold where the drone is (it lags its descending target); the drone's descent (m)."""
        held = self.link.hold_here().position_ned_m
        descent_m = held[2] - self.start_d
        self.measured.update(descent_m=round(descent_m, 3), held_ned_m=[round(v, 4) for v in held],
                             target_descent_m=round(self.target_d - self.start_d, 3))
        return descent_m

    def update(self, ctx: MissionContext) -> Status:
        step = self.step
        if not self.sync.reached(ctx):
            return Status.RUNNING
        state = ctx.fleet.state(step.device)
        stamp = float(state.stamp_s)
        if self.phase == "sync":
            self.north, self.east, self.target_d = self.link.state().position_ned_m
            self.start_d = self.target_d
            self.baseline_from_s = stamp
            self.phase = "baseline"
        if self.phase == "baseline":
            self.samples.append(self._tension_n(state))
            if stamp - self.baseline_from_s < step.baseline_s:
                return Status.RUNNING
            self.carry_n = sum(self.samples) / len(self.samples)
            self.measured["carry_tension_n"] = round(self.carry_n, 2)
            if self.carry_n < MIN_CARRY_TENSION_N:
                return self.fail(f"the load cables pull {self.carry_n:.1f} N: nothing held to set down "
                                 f"(at least {MIN_CARRY_TENSION_N:g} N)")
            self.threshold_n = (1.0 - step.unload_fraction) * self.carry_n
            self.unloaded, self.last_stamp = 0, stamp
            self.phase = "lower"
            self._send(ctx)
            return Status.RUNNING
        descent_m = self.target_d - self.start_d
        if stamp != self.last_stamp:  # a fresh reading, after the last increment was sent
            self.last_stamp = stamp
            tension = self._tension_n(state)
            self.unloaded = self.unloaded + 1 if tension < self.threshold_n else 0
            if self.unloaded >= UNLOADED_READINGS:
                held = self._hold()
                return self.succeed(
                    f"set down after {held:.2f} m: the load cables fell from {self.carry_n:.1f} N "
                    f"to {tension:.1f} N", set_down_tension_n=round(tension, 2))
        if ctx.now_s() - self.sent_s < INCREMENT_M / step.speed_m_s:
            return Status.RUNNING
        if descent_m >= step.max_descent_m - 1e-9:
            held = self._hold()
            return self.fail(f"lowered {held:.2f} m and the load cables still pull "
                             f"{self._tension_n(state):.1f} N of the carry's {self.carry_n:.1f} N: nothing "
                             "took the load")
        self._send(ctx)
        return Status.RUNNING


register_leaf("set_down", SetDownBehaviour)
