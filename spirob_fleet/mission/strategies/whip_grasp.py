"""`whip_grasp`: the drone's hover-and-grasp (paper Fig. 5F) closed on what the arm's motors sense.

One step flies the drone (through the link's non-blocking `set_position_target_ned`, so the real
DroneLink and the simulated-time vehicle alike) and drives the 3-cable arm:

1. *plan* — the hover point from where the target is (`ctx.object_position`: the scene, or a
   perception source; its 1σ error per reading is `target_error_m`): the mean of its readings while
   it stands still (whip_target.TargetEstimate, read every 0.2 s while the drone flies and the arm
   hangs), `standoff_m` before it along the whip (north at yaw 0) and `above_m` above it, plus the
   offset the last miss asked for; a target knocked a little way is aimed at where it stands now
   (the mean starts again from there), one knocked away (MOVED_M) or over (TIPPED_DEG) ends the step;
2. *approach* — fly to `clear_m` above the hover point (the arm clear of the target) while the
   cables straighten and the target is read (at least MIN_READINGS times), descend, and hang limp
   for `settle_s` of the arm's own clock; the whip starts once the drone is within `tolerance_m` of
   the hover point and within half of it along the whip, where the catch is ~3 cm deep (and, on a
   simulation slower than real time, once its clock has caught up with that moment: until then its
   arm still hangs where the drone was; mission/device_sync.py);
3. *whip* — the sawtooth's pull on the whip cable, its release, then the throw: the curl cables pull
   with `throw_tension_n`;
4. *contact* — sensed on the curl cables (current-controlled, so their tension is the setpoint and
   their encoders tell the motion): winding in stalls (slower than STALL_SPEED_M_S for
   STALL_WINDOW_S) before the curl has packed to `pack_fraction` of an empty curl, or the throw's
   `curl_time_s` ends with the curl still that short: the arm is stopped by something. From that
   moment (not on a timer) the throw's pull wraps the arm round it for `wrap_s`, then the grip
   (`grip_tension_n`) tightens; a throw that packs like an empty curl is a miss at once;
5. *verdict* — after `grip_s`, held when every curl cable is still longer than `pack_fraction` of
   the empty curl (an arm round a handle cannot pack tight); else a miss. Held, the curl cables
   are locked at their lengths (position mode) for the climb.
6. *re-plan* — relax, rise by `clear_m`, and plan again from a fresh reading of the target (a miss
   may have pushed it): no contact → a `step_m` toward the target (not below `min_standoff_m`, where
   the hanging arm would lean on it: back to `standoff_m` instead); a contact that slipped (the arm
   met the barrel before its handle) → half a step back. At most `attempts` whips.

The empty curl's length comes from one whip in the clear (0.6 m south of the first hover point,
raised by `clear_m`) unless `empty_curl_length_m` is given. Contact forces and the target's rise in
the simulation are recorded per attempt as evidence only; the decisions use the cables alone.
"""

from __future__ import annotations

import math
from typing import Any

from spirob_fleet.drone.frames import tilt_deg
from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.context import MissionContext, MissionError, drone_link
from spirob_fleet.mission.device_sync import DeviceSync
from spirob_fleet.mission.strategies.lift_check import held_reference
from spirob_fleet.mission.strategies.whip import STALL_WALL_S, whip_cables
from spirob_fleet.mission.strategies.whip_target import TargetEstimate

STALL_SPEED_M_S = 0.02
"""A curl cable winding in slower than this (m/s) has stopped …"""
STALL_WINDOW_S = 0.05
"""… when it stays that slow this long (device time): the arm met something (the encoders' speed
jitters by a few mm/s while the drone sways, so a single reading at exactly zero is never seen)."""
CALIBRATION_SOUTH_M = 0.6
"""The empty curl is measured this far south of the first hover point (nothing within the arm's reach)."""
SETTLE_WALL_S = 15.0
"""A whip waits at most this long (mission time) for gusts to bring the drone within `tolerance_m`."""
FLY_WALL_S = 60.0
"""A flight leg that has not arrived in this much mission time fails the step."""
MOVED_M = 1.0
"""The target moved this far since the first reading: knocked away (or the reading is wrong). Nearer,
the next whip is planned from where it stands now. Measured (issue #14): a whip that meets the barrel's
body knocks the 0.5 kg barrel 0.35-0.40 m: 4 trials of four benchmark runs (~190 trials) ended there
when this was 0.3 m, with whips left to plan from where it stood."""
MIN_READINGS = 5
"""The drone descends to the hover point once the target's mean has this many readings (whip_target)."""
TIPPED_DEG = 45.0
"""The target's up axis this far from vertical: knocked over (its handle is no longer on top)."""


class WhipGraspBehaviour(Behaviour):
    """plan → approach → whip → contact → verdict → re-plan, for at most `attempts` whips."""

    def start(self, ctx: MissionContext) -> None:
        step = self.step
        self.link = drone_link(ctx, step.drone)
        ctx.drive(step.device)
        self.names, self.whip, self.curl = whip_cables(ctx, step)
        if step.target.object is None:
            raise MissionError("whip_grasp needs `target: {object: …}` (its position is read before each "
                               "attempt)", hint="name the object in the scene or the perception source")
        self.offset = [0.0, 0.0]  # standoff, height: what the misses asked for
        self.estimate = TargetEstimate(step.target_error_m)
        self.attempt = 0
        self.attempts: list[dict[str, Any]] = []
        self.empty_m = step.empty_curl_length_m
        self.measured.update(attempts=self.attempts)
        self._plan(ctx, calibrate=self.empty_m is None)

    # --- planning and flying ------------------------------------------------------------------
    def _plan(self, ctx: MissionContext, calibrate: bool = False) -> None:
        step = self.step
        self._read(ctx)
        self.calibrating = calibrate
        self._aim()
        if calibrate:
            self.hover = (self.hover[0] - CALIBRATION_SOUTH_M, self.hover[1], self.hover[2] - step.clear_m)
            self.seen["hover_ned_m"] = [round(v, 4) for v in self.hover]
        n, e, d = self.hover
        self._fly(ctx, (n, e, d - (0.0 if calibrate else step.clear_m)), "approach")
        self._cables(ctx, [{"cable": self.names[i], "mode": "position", "setpoint": 0.0}
                           for i in range(len(self.names))])

    def _read(self, ctx: MissionContext) -> None:
        """One reading of the target into its mean; MissionError when it was knocked away or over."""
        step = self.step
        reading = ctx.object_position(step.device, step.target.object)  # scene/perception: ENU
        self.estimate.add(reading, ctx.now_s())
        moved = math.dist(self.estimate.first, reading)
        if moved > MOVED_M:
            raise MissionError(f"{step.target.object!r} moved {moved:.2f} m since the first whip (knocked "
                               "away?)", hint="place it again and rerun the step")
        tilt = self._tilt_deg(ctx)
        if tilt > TIPPED_DEG:
            raise MissionError(f"{step.target.object!r} is tilted {tilt:.0f}° (knocked over?)",
                               hint="stand it up again and rerun the step")

    def _tilt_deg(self, ctx: MissionContext) -> float:
        """The target's up axis from vertical, as the source reads it (0 when it gives no orientation)."""
        pose = ctx.fleet.object_poses(self.step.device).get(ctx.scene_name(self.step.device,
                                                                             self.step.target.object))
        if pose is None or len(pose) < 2 or pose[1] is None:
            return 0.0
        return tilt_deg(pose[1])

    def _aim(self) -> None:
        """The hover point from the target's mean reading and the offset the misses asked for."""
        step = self.step
        east, north, up = self.estimate.mean()
        standoff = step.standoff_m + self.offset[0]
        self.hover = (north - standoff, east, -(up + step.above_m + self.offset[1]))
        self.seen = {"target_enu_m": [round(v, 4) for v in (east, north, up)],
                     "target_readings": self.estimate.count,
                     "hover_ned_m": [round(v, 4) for v in self.hover],
                     "offset_m": [round(v, 4) for v in self.offset]}

    def _fly(self, ctx: MissionContext, point: tuple[float, float, float], phase: str) -> None:
        self.link.set_position_target_ned(*point, 0.0)
        self.leg = point
        self._enter(ctx, phase)

    def _there(self, tolerance_m: float) -> bool:
        position = self.link.state().position_ned_m
        return all(map(math.isfinite, position)) and math.dist(position, self.leg) <= tolerance_m

    def _steady(self) -> bool:
        """The drone close enough to whip: within `tolerance_m` of the hover point and within half of
        it along the whip (north), where the catch is narrowest (the handle is 2 cm thick; across it,
        the bar is 14 cm long). Measured (issue #14): gated on 3 cm alone, the whips started with the
        drone still 2.5–3 cm off, the whole of the tolerance, most of it along the whip."""
        position = self.link.state().position_ned_m
        return (all(map(math.isfinite, position)) and math.dist(position, self.leg) <= self.step.tolerance_m
                and abs(position[0] - self.leg[0]) <= self.step.tolerance_m / 2)

    def _enter(self, ctx: MissionContext, phase: str) -> None:
        self.phase = phase
        self.phase_wall_s = ctx.now_s()
        self.phase_device_s = ctx.fleet.state(self.step.device).stamp_s

    def _cables(self, ctx: MissionContext, commands: list[dict[str, Any]]) -> None:
        ctx.fleet.set_cables(self.step.device, commands)

    def _relax(self, ctx: MissionContext, indices: list[int]) -> None:
        self._cables(ctx, [{"cable": self.names[i], "mode": "relaxed", "setpoint": 0.0} for i in indices])

    # --- the tick -----------------------------------------------------------------------------------
    def update(self, ctx: MissionContext) -> Status:
        step = self.step
        state = ctx.fleet.state(step.device)
        t = state.stamp_s - self.phase_device_s
        waited = ctx.now_s() - self.phase_wall_s
        if self.phase in ("approach", "descend") and waited > FLY_WALL_S:
            return self.fail(f"the drone did not reach {self.leg} in {FLY_WALL_S:g} s ({self.phase})")
        stalled = waited > STALL_WALL_S + SETTLE_WALL_S + step.settle_s
        if self.phase not in ("approach", "descend", "sync") and stalled:
            return self.fail(f"{step.device}'s clock covered {t:.2f} s of the {self.phase} phase in "
                             f"{waited:.0f} s (no telemetry?)")
        if self.phase in ("approach", "settle") and self.estimate.due(ctx.now_s()):
            self._read(ctx)  # the target stands still while the arm hangs clear of it or limp
            if self.phase == "approach" and not self.calibrating:
                self._aim()
                n, e, d = self.hover
                self.leg = (n, e, d - step.clear_m)
                self.link.set_position_target_ned(*self.leg, 0.0)
        if self.phase == "approach":
            read = self.calibrating or self.estimate.count >= MIN_READINGS
            if read and self._there(step.tolerance_m * 2):
                if self.calibrating:
                    self._relax(ctx, list(range(len(self.names))))
                    self._enter(ctx, "settle")
                else:
                    self._fly(ctx, self.hover, "descend")
            return Status.RUNNING
        if self.phase == "descend":
            if self._there(step.tolerance_m):
                self._relax(ctx, list(range(len(self.names))))
                self._enter(ctx, "settle")
            return Status.RUNNING
        if self.phase == "settle":  # the arm hangs limp settle_s, then the whip waits for the drone
            there = self._there(step.tolerance_m * 3) if self.calibrating else self._steady()
            if t >= step.settle_s and (there or waited > SETTLE_WALL_S):
                position = self.link.state().position_ned_m
                self.seen["whip_from_ned_m"] = [round(v, 4) for v in position]
                self.seen["whip_error_m"] = round(math.dist(position, self.leg), 4)
                self.sync = DeviceSync(ctx, step.device)  # the whip acts on the arm where the drone is now
                self.phase = "sync"
            else:
                return Status.RUNNING
        if self.phase == "sync":
            if self.sync.reached(ctx):
                self._start_whip(ctx, ctx.fleet.state(step.device))
            return Status.RUNNING
        if self.phase == "pull":
            self.slow_since_s = None
            fraction = min(1.0, t / step.whip_time_s)
            self._cables(ctx, [{"cable": self.names[self.whip], "mode": "position",
                                "setpoint": -step.whip_pull_m * fraction}])
            if t >= step.whip_time_s:
                self._relax(ctx, [self.whip])
                self._enter(ctx, "release")
            return Status.RUNNING
        if self.phase == "release":
            if t >= step.release_s:
                self._curl(ctx, step.throw_tension_n)
                self._enter(ctx, "throw")
            return Status.RUNNING
        self._evidence(ctx)
        lengths = [state.cables[i].length_m for i in self.curl]
        if self.phase == "throw":
            speeds = [state.cables[i].speed_m_s for i in self.curl]
            slow = t > 0.1 and all(v > -STALL_SPEED_M_S for v in speeds)
            if not slow:
                self.slow_since_s = None
            elif self.slow_since_s is None:
                self.slow_since_s = t
            stopped = slow and t - self.slow_since_s >= STALL_WINDOW_S
            short = min(lengths) > self._pack_m()  # not packed as tight as an empty curl
            if not self.calibrating and short and (stopped or t >= step.curl_time_s):
                self.seen["contact_s"] = round(t, 3)
                self.seen["contact_by"] = "stall" if stopped else "length"
                self.seen["contact_curl_length_m"] = [round(v, 4) for v in lengths]
                self._enter(ctx, "wrap")  # the throw's pull goes on round the handle from here
            elif t >= step.curl_time_s:
                if self.calibrating:
                    return self._calibrated(ctx, lengths)
                return self._verdict(ctx, lengths)  # packed like an empty curl: a miss
            return Status.RUNNING
        if self.phase == "wrap":
            if t >= step.wrap_s:
                self._curl(ctx, step.grip_tension_n)
                self._enter(ctx, "grip")
            return Status.RUNNING
        if t < step.grip_s:  # grip
            return Status.RUNNING
        return self._verdict(ctx, lengths)

    def _start_whip(self, ctx: MissionContext, state: Any) -> None:
        """The pull starts: what the arm hangs like now (in the simulation, once it has caught up
        with where the drone was when it was steady)."""
        step = self.step
        self.peak_contact_n = 0.0
        self.seen["hang_length_m"] = [round(c.length_m, 4) for c in state.cables]
        if self.sync.target_s is not None:
            self.seen["device_sync_s"] = round(self.sync.waited_s, 2)
        if ctx.fleet.is_simulated(step.device):  # evidence: how far the tip hangs off the base
            points = ctx.fleet.body_points(step.device)
            self.seen["sim_tip_off_base_m"] = [round(points[0][i] - points[-1][i], 4) for i in (0, 1)]
            self.seen["sim_base_enu_m"] = [round(v, 4) for v in points[-1]]
        self._enter(ctx, "pull")

    def _curl(self, ctx: MissionContext, tension_n: float) -> None:
        self._cables(ctx, [{"cable": self.names[i], "mode": "force", "setpoint": tension_n}
                           for i in self.curl])

    def _lock(self, ctx: MissionContext) -> None:
        """Hold the curl cables at the length they have now (position mode, within the motors' own
        tension limit; the whip cable stays relaxed, paid out beyond its position range), so that the
        hook round the handle cannot open while the climb loads it. (Measured, issue #14: with or
        without the lock the barrel still slides off the hook as the climb begins.)"""
        state = ctx.fleet.state(self.step.device)
        self._cables(ctx, [{"cable": self.names[i], "mode": "position",
                            "setpoint": round(state.cables[i].length_m, 5)} for i in self.curl])
        self.measured["locked_length_m"] = {self.names[i]: round(state.cables[i].length_m, 4)
                                            for i in self.curl}

    def _pack_m(self) -> float:
        return self.step.pack_fraction * (self.empty_m if self.empty_m is not None else -math.inf)

    def _calibrated(self, ctx: MissionContext, lengths: list[float]) -> Status:
        self.empty_m = sum(lengths) / len(lengths)
        self.measured["empty_curl_length_m"] = round(self.empty_m, 4)
        self._relax(ctx, list(range(len(self.names))))
        self._plan(ctx)
        return Status.RUNNING

    def _verdict(self, ctx: MissionContext, lengths: list[float]) -> Status:
        step = self.step
        held = min(lengths) > self._pack_m()
        self.attempt += 1
        record = {**self.seen, "curl_length_m": [round(v, 4) for v in lengths], "held": held,
                  "contact": "contact_s" in self.seen}
        record.update(self._sim_evidence(ctx))
        self.attempts.append(record)
        self.measured.update(attempt_count=self.attempt, pack_length_m=round(self._pack_m(), 4))
        if held:
            self._lock(ctx)
            held_reference(ctx, step.device, step.target.object)
            return self.succeed(f"{step.target.object!r} held after {self.attempt} whip(s) "
                                f"(curl stopped at {max(lengths):.3f} m, an empty one packs to "
                                f"{self.empty_m:.3f} m)")
        if self.attempt >= step.attempts:
            return self.fail(f"{step.target.object!r} not held after {self.attempt} whips (every curl packed "
                             f"as tight as an empty one)")
        self._replan(record["contact"])
        self._relax(ctx, list(range(len(self.names))))
        self._plan(ctx)
        return Status.RUNNING

    def _replan(self, contact: bool) -> None:
        """The next standoff from what the cables saw: no contact → a step toward the target (below
        `min_standoff_m` the hanging arm would lean on it: back to the planned standoff instead); a
        contact that slipped (the arm met the barrel before its handle) → half a step back."""
        step = self.step
        if contact:
            self.offset[0] += step.step_m / 2
            return
        self.offset[0] -= step.step_m
        if step.standoff_m + self.offset[0] < step.min_standoff_m:
            self.offset[0] = 0.0

    # --- evidence (simulation only) -------------------------------------------------------------
    def _evidence(self, ctx: MissionContext) -> None:
        if not ctx.fleet.is_simulated(self.step.device):
            return
        name = ctx.scene_name(self.step.device, self.step.target.object)
        self.peak_contact_n = max(self.peak_contact_n, ctx.fleet.contact_force_n(self.step.device, name))

    def _sim_evidence(self, ctx: MissionContext) -> dict[str, Any]:
        if not ctx.fleet.is_simulated(self.step.device):
            return {}
        name = ctx.scene_name(self.step.device, self.step.target.object)
        return {"sim_contact_force_n": round(ctx.fleet.contact_force_n(self.step.device, name), 3),
                "sim_peak_contact_n": round(self.peak_contact_n, 3)}

    def resume(self, ctx: MissionContext) -> None:
        """After a pause: plan the attempt again from where the target is now."""
        self._relax(ctx, list(range(len(self.names))))
        self._plan(ctx, calibrate=self.empty_m is None)

    def stop(self, ctx: MissionContext) -> None:
        """Leave the grip on when held (the object is in the arm); the engine's safe pass does the rest."""
