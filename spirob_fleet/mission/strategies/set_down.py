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
3. *lower* — the drone's target goes down at `speed_m_s` (in steps of INCREMENT_M), at most
   `max_descent_m`. Every tick records where the drone is, on the mission's clock;
4. *set down* — the load cables' mean tension over the last WINDOW_S of readings `unload_fraction`
   below the carry's (UNLOADED_READINGS fresh readings in a row). The drone goes back to where it
   was when the first of them was stamped, and
   holds there; the step succeeds once it is there. On hardware and in-process that is where it is
   (a few mm). A simulation slower than real time feels the touch-down late, after the drone has
   gone on down (at most to `max_descent_m`; its soft arm presses on the load meanwhile). Waiting
   for it to catch up before every step down instead would make each wait longer than the last
   (a simulation at r× real time ends each wait r⁻¹ times further behind: live at r ≈ 0.65, the
   first try of this step was still lowering after 460 s);
5. *bottom* — a target lowered `max_descent_m` with nothing felt: once the arm's telemetry has caught
   up with the drone's arrival there, and still nothing, the step fails with the drone held (nothing
   took the load: no surface within reach).
"""

from __future__ import annotations

import bisect
import collections
from typing import Any

from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.build import register_leaf
from spirob_fleet.mission.context import MissionContext, MissionError, drone_link
from spirob_fleet.mission.device_sync import DeviceSync
from spirob_fleet.mission.port import cable_index, cable_reading

INCREMENT_M = 0.01
"""The descending target moves in steps of this much (one command each)."""
WINDOW_S = 0.5
"""The tension judged is the mean over this much device time of readings. Live, the arm's mount follows
the drone's published poses, and the load cables' readings swing ±4 N about a 30 N carry at ~10 Hz
(measured, issue #14: 25–34 N with the drone hovering; in-process ±0.7 N)."""
UNLOADED_READINGS = 2
"""Set down when the window's mean says so this many fresh readings in a row."""
MIN_CARRY_TENSION_N = 2.0
"""A carry whose load cables pull less than this holds nothing there is to feel set down."""
ARRIVE_S = 1.0
"""The drone reaches its target this long after it (its position loop lags a slow descent by ~1 s) …"""
THERE_M = 0.02
"""… and is back at the set-down point when within this of it."""
RETURN_WALL_S = 20.0
"""The drone has this long (mission time) to get back to the set-down point."""


class SetDownBehaviour(Behaviour):
    """sync → baseline → lower → (set down → return) or (bottom → fail)."""

    def start(self, ctx: MissionContext) -> None:
        step = self.step
        self.link = drone_link(ctx, step.drone)
        ctx.drive(step.device)
        names = ctx.fleet.cable_names(step.device)
        try:
            self.cables = [cable_index(names, c) for c in step.load_cables]
        except KeyError as exc:
            raise MissionError(f"{step.device}: {exc.args[0]}",
                               hint="name the cables that carry the load in `load_cables`") from None
        self.carry_n: float | None = None
        self.start_d: float | None = None  # the drone's down (m) when the descent first began
        self.history_s: list[float] = []  # mission time of each tick in the descent …
        self.history_d: list[float] = []  # … and the drone's down (m) then
        self._sync(ctx)

    def resume(self, ctx: MissionContext) -> None:
        """After a pause (the engine held the drone): catch up again, then lower on from where it is
        (the carry measured before the pause stands)."""
        self._sync(ctx)

    def _sync(self, ctx: MissionContext) -> None:
        self.phase = "sync"
        self.sync = DeviceSync(ctx, self.step.device)

    def _tension_n(self, state: Any) -> float:
        return sum(cable_reading(state, i, "tension_n") for i in self.cables) / len(self.cables)

    def _clock_offset_s(self, ctx: MissionContext, stamp_s: float) -> float:
        """Device clock minus mission clock: a reading stamped s was taken at mission time s − this."""
        device_now = ctx.fleet.device_clock_s(self.step.device)
        return (stamp_s if device_now is None else device_now) - ctx.now_s()

    def _down_at(self, mission_s: float) -> float:
        """Where the drone was (down, m) at a mission time of the descent."""
        i = bisect.bisect_right(self.history_s, mission_s) - 1
        return self.history_d[max(0, i)] if self.history_d else self.start_d

    def _start_lowering(self, ctx: MissionContext, state: Any) -> None:
        north, east, down = self.link.state().position_ned_m
        if self.start_d is None:
            self.north, self.east, self.start_d = north, east, down
        self.lower_from_d, self.lower_t0 = down, ctx.now_s()
        self.target_d = down
        self.offset_s = self._clock_offset_s(ctx, float(state.stamp_s))
        self.unloaded, self.first_unloaded_s, self.last_stamp = 0, None, float(state.stamp_s)
        self.phase = "lower"

    def update(self, ctx: MissionContext) -> Status:
        step = self.step
        if not self.sync.reached(ctx):
            return Status.RUNNING
        state = ctx.fleet.state(step.device)
        stamp = float(state.stamp_s)
        if self.phase == "sync":
            if self.carry_n is not None:  # resumed: lower on
                self._start_lowering(ctx, state)
                return Status.RUNNING
            self.samples: list[float] = []
            self.window: collections.deque[tuple[float, float]] = collections.deque()
            self.baseline_from_s = stamp
            self.phase = "baseline"
        if self.phase == "baseline":
            self.samples.append(self._tension_n(state))
            self.window.append((stamp, self.samples[-1]))
            if stamp - self.baseline_from_s < step.baseline_s:
                return Status.RUNNING
            self.carry_n = sum(self.samples) / len(self.samples)
            self.measured["carry_tension_n"] = round(self.carry_n, 2)
            if self.carry_n < MIN_CARRY_TENSION_N:
                return self.fail(f"the load cables pull {self.carry_n:.1f} N: nothing held to set down "
                                 f"(at least {MIN_CARRY_TENSION_N:g} N)")
            self.threshold_n = (1.0 - step.unload_fraction) * self.carry_n
            self._start_lowering(ctx, state)
            return Status.RUNNING
        if self.phase == "return":
            return self._returning(ctx)
        now = ctx.now_s()
        self.history_s.append(now)
        self.history_d.append(self.link.state().position_ned_m[2])
        if stamp != self.last_stamp:  # a fresh reading
            self.last_stamp = stamp
            self.window.append((stamp, self._tension_n(state)))
            while self.window[0][0] < stamp - WINDOW_S:
                self.window.popleft()
            tension = sum(t for _, t in self.window) / len(self.window)
            if tension < self.threshold_n:
                self.unloaded += 1
                self.first_unloaded_s = stamp if self.first_unloaded_s is None else self.first_unloaded_s
            else:
                self.unloaded, self.first_unloaded_s = 0, None
            if self.unloaded >= UNLOADED_READINGS:
                return self._set_down(ctx, tension)
        if self.phase == "bottom":
            if self.bottom_sync is None and now - self.bottom_s >= ARRIVE_S:
                self.bottom_sync = DeviceSync(ctx, step.device)
            if self.bottom_sync is None or not self.bottom_sync.reached(ctx):
                return Status.RUNNING
            descent_m = self.link.hold_here().position_ned_m[2] - self.start_d
            return self.fail(f"lowered {descent_m:.2f} m and the load cables still pull "
                             f"{self._tension_n(state):.1f} N of the carry's {self.carry_n:.1f} N: nothing "
                             "took the load", descent_m=round(descent_m, 3),
                             target_descent_m=round(self.target_d - self.start_d, 3))
        wanted = min(self.lower_from_d + step.speed_m_s * (now - self.lower_t0),
                     self.start_d + step.max_descent_m)
        if wanted - self.target_d >= INCREMENT_M - 1e-9 or wanted >= self.start_d + step.max_descent_m:
            if wanted != self.target_d:
                self.target_d = wanted
                self.link.set_position_target_ned(self.north, self.east, self.target_d, None)
            if self.target_d >= self.start_d + step.max_descent_m - 1e-9:
                self.phase, self.bottom_s, self.bottom_sync = "bottom", now, None
        return Status.RUNNING

    def _set_down(self, ctx: MissionContext, tension_n: float) -> Status:
        """Felt: back to where the drone was when the first unloaded reading was stamped, and hold."""
        felt_mission_s = self.first_unloaded_s - self.offset_s
        self.set_down_d = self._down_at(felt_mission_s)
        self.link.set_position_target_ned(self.north, self.east, self.set_down_d, None)
        self.measured.update(set_down_tension_n=round(tension_n, 2),
                             felt_late_s=round(max(0.0, ctx.now_s() - felt_mission_s), 2),
                             descent_m=round(self.set_down_d - self.start_d, 3),
                             deepest_descent_m=round(max(self.history_d) - self.start_d, 3))
        self.tension_n, self.phase, self.return_s = tension_n, "return", ctx.now_s()
        return self._returning(ctx)

    def _returning(self, ctx: MissionContext) -> Status:
        down = self.link.state().position_ned_m[2]
        if abs(down - self.set_down_d) <= THERE_M:
            return self.succeed(f"set down after {self.set_down_d - self.start_d:.2f} m: the load cables "
                                f"fell from {self.carry_n:.1f} N to {self.tension_n:.1f} N")
        if ctx.now_s() - self.return_s > RETURN_WALL_S:
            return self.fail(f"the drone did not get back to the set-down point ({self.set_down_d:.2f} m "
                             f"down) in {RETURN_WALL_S:g} s: it is at {down:.2f} m")
        return Status.RUNNING


register_leaf("set_down", SetDownBehaviour)
