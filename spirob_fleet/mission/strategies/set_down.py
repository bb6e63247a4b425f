"""`set_down`: lower what the arm holds until its cables feel the surface take the weight, then hold.

After a grasp the curl cables are locked round the load (position mode), so their motors' tension
carries its weight. Once the load rests on a surface, the tension falls. Measured in the drone_arm
simulation (issue #14): a 0.5 kg barrel held at ~30 N (±0.5 N while it swung), 24.6 N within 1 cm of
touching down, then falling further as the arm was pushed down onto it. A put-down at a fixed height
cannot know where the surface is: the barrel hangs 0.2–0.27 m lower or higher than where it was
grasped (the curl draws the handle up), so the release dropped it and it tipped over.

Every reading is placed on the mission's clock by its stamp (the device clock's offset from the
mission's, taken once), and every tick records where the drone is then:
1. *baseline* — the drone hovers `baseline_s`; the mean tension of the load cables in the readings of
   that time is the carry;
2. *lower* — then the drone's target goes down at `speed_m_s` (in steps of INCREMENT_M), at most
   `max_descent_m`, and never more than `max_unconfirmed_m` below where it was when the newest reading
   was taken: the drone goes no further than the readings can tell it to stop (see 3);
3. *set down* — the load cables' mean tension over the last WINDOW_S of readings of the descent
   `unload_fraction` below the carry's (UNLOADED_READINGS fresh readings in a row). The drone goes
   back to `back_off_m` above where it was when the first of them was stamped and holds there; the
   step succeeds once it is there. (The judgement lags the touch: a mean over WINDOW_S falls 15 % some
   0.5 s after the load first rests, 2–3 cm lower at 0.05 m/s, and there the arm presses it onto
   whatever touched first. Measured, issue #14: of 2 barrels in 50 trials that tipped over at the
   release, one, hung 14° off vertical, had been pressed onto its rim; released 5 cm back up it fell a
   few mm onto its base and stood. The other was dragged 12 cm by a gust first and tipped either way.)
   On hardware and in-process the drone is where its readings were taken (a few mm), and the bound
   of 2 never binds. A simulation slower than real time sends its readings late: L s late, the drone
   may descend only `max_unconfirmed_m` per L s. Without that bound it went on down to
   `max_descent_m` before the readings of the touch came, and its soft arm pressed the barrel onto
   the pad 12–23 cm (live, issue #14: 2 of 9 barrels so pressed tipped over or were pushed through
   the pad). The step does not wait for the simulation to catch up before it starts: every such wait
   ends r⁻¹ times further behind for a simulation at r× real time;
4. *bottom* — a target lowered `max_descent_m` with nothing felt: once the arm's telemetry has caught
   up with the drone's arrival there, and still nothing, the step fails with the drone held (nothing
   took the load: no surface within reach).
"""

from __future__ import annotations

import bisect
import collections
from typing import Any

from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.context import MissionContext, cable_indices, drone_link
from spirob_fleet.mission.device_sync import DeviceSync
from spirob_fleet.mission.port import cable_reading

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
    """baseline → lower → (set down → return) or (bottom → fail), judged on the readings' own time."""

    def start(self, ctx: MissionContext) -> None:
        step = self.step
        self.link = drone_link(ctx, step.drone)
        ctx.drive(step.device)
        self.cables = cable_indices(ctx, step.device, step.load_cables,
                                    hint="name the cables that carry the load in `load_cables`")
        state = ctx.fleet.state(step.device)
        self.offset_s = self._clock_offset_s(ctx, float(state.stamp_s))
        self.last_stamp = float(state.stamp_s)
        self.north, self.east, self.start_d = self.link.state().position_ned_m
        self.history_s: list[float] = []  # mission time of each tick …
        self.history_d: list[float] = []  # … and the drone's down (m) then
        self.samples: list[float] = []  # the load cables' mean tension in the hover's readings
        self.window: collections.deque[tuple[float, float]] = collections.deque()
        self.carry_n: float | None = None
        self.unloaded, self.first_unloaded_s = 0, None
        self.bottom_s: float | None = None
        self.bottom_sync: DeviceSync | None = None
        self.set_down_d: float | None = None
        self.lowered_s: float | None = None  # mission time the descent began
        self.newest_taken_s: float | None = None  # mission time the newest reading was taken at
        self.target_s: list[float] = []  # mission time of each target sent …
        self.target_history_d: list[float] = []  # … and its down (m)
        self._hover(ctx, self.start_d)

    def resume(self, ctx: MissionContext) -> None:
        """After a pause (the engine held the drone where it was): measure the carry again if it was
        not yet, then lower on from where the drone is."""
        if self.set_down_d is None:
            self._hover(ctx, self.link.state().position_ned_m[2])

    def _hover(self, ctx: MissionContext, down_m: float) -> None:
        """Hover here; the descent starts after the baseline (or at once, the carry known)."""
        now = ctx.now_s()
        self._send_target(now, down_m)
        if self.carry_n is None:
            self.samples.clear()
            self.baseline_from_s = now
        self.lower_t0 = now + (self.step.baseline_s if self.carry_n is None else 0.0)
        self.pace_t0: float | None = None  # the descent's pace: from this time …
        self.pace_from_d = down_m  # … and this target (reset while the readings hold it back)

    def _send_target(self, now: float, down_m: float) -> None:
        self.target_d = down_m
        self.target_s.append(now)
        self.target_history_d.append(down_m)
        self.link.set_position_target_ned(self.north, self.east, down_m, None)

    def _confirmed_limit_d(self) -> float:
        """The deepest target the readings allow: `max_unconfirmed_m` below the target the drone had
        when the newest reading was taken (before any reading of the step: below the start)."""
        if self.newest_taken_s is None:
            return self.start_d + self.step.max_unconfirmed_m
        i = bisect.bisect_right(self.target_s, self.newest_taken_s) - 1
        return self.target_history_d[max(0, i)] + self.step.max_unconfirmed_m

    def _tension_n(self, state: Any) -> float:
        return sum(cable_reading(state, i, "tension_n") for i in self.cables) / len(self.cables)

    def _clock_offset_s(self, ctx: MissionContext, stamp_s: float) -> float:
        """Device clock minus mission clock: a reading stamped s was taken at mission time s − this."""
        device_now = ctx.fleet.device_clock_s(self.step.device)
        return (stamp_s if device_now is None else device_now) - ctx.now_s()

    def _down_at(self, mission_s: float) -> float:
        """Where the drone was (down, m) at a mission time of the step."""
        i = bisect.bisect_right(self.history_s, mission_s) - 1
        return self.history_d[max(0, i)] if self.history_d else self.start_d

    def update(self, ctx: MissionContext) -> Status:
        step = self.step
        if self.set_down_d is not None:
            return self._returning(ctx)
        now = ctx.now_s()
        self.history_s.append(now)
        self.history_d.append(self.link.state().position_ned_m[2])
        state = ctx.fleet.state(step.device)
        stamp = float(state.stamp_s)
        if stamp != self.last_stamp:  # a fresh reading, taken at mission time stamp − offset
            self.last_stamp = stamp
            taken_s = stamp - self.offset_s
            if self.newest_taken_s is None or taken_s > self.newest_taken_s:
                self.newest_taken_s = taken_s
            status = self._judge(ctx, stamp, self._tension_n(state))
            if status is not None:
                return status
        if now < self.lower_t0:
            return Status.RUNNING  # the hover of the baseline
        bottom_d = self.start_d + step.max_descent_m
        if self.bottom_s is None:
            if self.pace_t0 is None:
                self.pace_t0 = now  # pace_from_d: the hover's target (_hover)
                self.lowered_s = now if self.lowered_s is None else self.lowered_s
            paced_d = self.pace_from_d + step.speed_m_s * (now - self.pace_t0)
            wanted = min(paced_d, bottom_d, self._confirmed_limit_d())
            if wanted < min(paced_d, bottom_d) - 1e-9:
                # the readings lag: the descent waits for them, then goes on at its pace from here
                self.pace_t0, self.pace_from_d = now, self.target_d
            at_bottom = wanted >= bottom_d - 1e-9
            if at_bottom or wanted - self.target_d >= INCREMENT_M - 1e-9:
                self._send_target(now, wanted)
                if at_bottom:
                    self.bottom_s = now
            return Status.RUNNING
        if self.bottom_sync is None and now - self.bottom_s >= ARRIVE_S:
            self.bottom_sync = DeviceSync(ctx, step.device)  # the readings of the arrival there
        if self.bottom_sync is None or not self.bottom_sync.reached(ctx):
            return Status.RUNNING
        descent_m = self.link.hold_here().position_ned_m[2] - self.start_d
        if self.carry_n is None:
            return self.fail("no reading of the load cables during the hover (no telemetry?)")
        return self.fail(f"lowered {descent_m:.2f} m and the load cables still pull "
                         f"{self._tension_n(state):.1f} N of the carry's {self.carry_n:.1f} N: nothing "
                         "took the load", descent_m=round(descent_m, 3),
                         target_descent_m=round(self.target_d - self.start_d, 3))

    def _judge(self, ctx: MissionContext, stamp: float, tension_n: float) -> Status | None:
        """One reading: into the carry's baseline (taken in the hover), or judged (taken in the descent)."""
        step = self.step
        taken_s = stamp - self.offset_s
        if taken_s < self.baseline_from_s:
            return None  # from before the step (or the pause)
        self.window.append((stamp, tension_n))
        while self.window[0][0] < stamp - WINDOW_S:
            self.window.popleft()
        if taken_s < self.lower_t0:
            self.samples.append(tension_n)
            return None
        if self.carry_n is None:
            if not self.samples:
                return None  # no reading from the hover: nothing to judge by (the bottom fails the step)
            self.carry_n = sum(self.samples) / len(self.samples)
            self.threshold_n = (1.0 - step.unload_fraction) * self.carry_n
            self.measured["carry_tension_n"] = round(self.carry_n, 2)
            if self.carry_n < MIN_CARRY_TENSION_N:
                self.link.hold_here()
                return self.fail(f"the load cables pull {self.carry_n:.1f} N: nothing held to set down "
                                 f"(at least {MIN_CARRY_TENSION_N:g} N)")
        mean_n = sum(t for _, t in self.window) / len(self.window)
        if mean_n < self.threshold_n:
            self.unloaded += 1
            self.first_unloaded_s = taken_s if self.first_unloaded_s is None else self.first_unloaded_s
        else:
            self.unloaded, self.first_unloaded_s = 0, None
        if self.unloaded < UNLOADED_READINGS:
            return None
        # felt: back to where the drone was when the first unloaded reading was taken, and hold there
        felt_d = self._down_at(self.first_unloaded_s)
        self.set_down_d = felt_d - step.back_off_m
        self.link.set_position_target_ned(self.north, self.east, self.set_down_d, None)
        self.measured.update(set_down_tension_n=round(mean_n, 2),
                             lowering_s=round(ctx.now_s() - (self.lowered_s or ctx.now_s()), 2),
                             felt_late_s=round(max(0.0, ctx.now_s() - self.first_unloaded_s), 2),
                             felt_descent_m=round(felt_d - self.start_d, 3),
                             descent_m=round(self.set_down_d - self.start_d, 3),
                             deepest_descent_m=round(max(self.history_d) - self.start_d, 3))
        self.tension_n, self.return_s = mean_n, ctx.now_s()
        return self._returning(ctx)

    def _returning(self, ctx: MissionContext) -> Status:
        down = self.link.state().position_ned_m[2]
        if abs(down - self.set_down_d) <= THERE_M:
            back = f", held {self.step.back_off_m:.2f} m back up" if self.step.back_off_m else ""
            return self.succeed(f"set down after {self.set_down_d - self.start_d:.2f} m: the load cables "
                                f"fell from {self.carry_n:.1f} N to {self.tension_n:.1f} N{back}")
        if ctx.now_s() - self.return_s > RETURN_WALL_S:
            return self.fail(f"the drone did not get back to the set-down point ({self.set_down_d:.2f} m "
                             f"down) in {RETURN_WALL_S:g} s: it is at {down:.2f} m")
        return Status.RUNNING
