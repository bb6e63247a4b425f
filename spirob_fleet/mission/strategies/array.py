"""Array pick cycle of the multi-SpiRob gripper on a rigid arm (the paper's Figure 6B).

Phases, each timed: *approach* (the mount above the object, the gripper opened: the opening group
pulled with `open_tension_n`, which curls every arm outwards and up, out of the object's way),
*descend* (to `grasp_height_m` above the object, still open), *curl* (the opening group relaxed and
the grasping group pulled in to `curl_pull_m`, the setpoint ramped over `curl_ramp_s`; its tension
capped at `curl_tension_n`: once it reaches the cap, or the ramp is done without it, the cable is held
at that tension for the rest of the curl: the arms unroll down round the object and curl in under and
around it, entangling with it, and the grasp is tight before the mount rises; with `hold_grasp:
length` the grasping cable is then held at the length the curl reached), *lift* (the mount up by at most
`max_lift_m`, at `lift_speed_m_s`, to `lift_height_m` above where the object was), *check* (after
`settle_s`: the hold — the object rose by `hold_rise_fraction` of the mount's lift, 90 % by default,
and the grasping cable still carries `hold_min_tension_n`), *carry* (sideways by `carry_offset_m`,
0.3 m, or to `carry_to_m`), *hover* (`hover_s`, 2 s, standing still), *release* (the grasping group
relaxed, the opening group pulled with `release_tension_n` for `release_s`: the arms curl open and
let go; the object must fall `release_drop_fraction` of its height). The pick is strict: through the
carry and the hover the object must stay where it sat in the gripper after the check (within
`hold_drift_m`); the first phase in which a check fails is the result's `lost_in` (lift, carry, hover
or release; None for a pick), the gripper is opened and the step fails.

Cable groups and the paper's names. In the simulation (spirob_fleet.sim.scenes, gripper) cable 0 of
each arm faces outwards (the *outer* group, the paper's Group 1) and cables 1–2 inwards (the *inner*
group, Group 2). A pulled cable shortens its own side, so pulling the outer group curls each arm
outwards and up ("pulling the outer cables causes all the robots to curl up", Figure 6A) — the open
gripper, wider than its circle, that goes over an object; pulling the inner group uncurls them and
bends them on inwards, past straight, round the object ("pulling the inner cables causes the robots
to uncurl"). So here the grasp is the inner pull (`GRASP_GROUP`) and the open the outer pull
(`OPEN_GROUP`): the paper's naming, read with the cables where the sim has them. An outer pull cannot
be the grasp with cables on the outside of the arms (it bends them away from the object).

Heights are of the mount's flange above the object's reported position (its pose origin: the base
of a tree or pot, the centre of a ball). The object's position comes from the scene (simulation) or
a perception source; its motion is the hold check's evidence.
"""

from __future__ import annotations

import math
from typing import Any

from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.context import MissionContext, MissionError, cable_indices

GRASP_GROUP = "inner"
"""The device cable that bends the arms in around the object (see the module's docstring)."""
OPEN_GROUP = "outer"
"""The device cable that curls the arms outwards, opening the gripper."""
CURL_START_MAX_M = 0.045
"""The curl's ramp starts where the grasping cable is, but no further out than this (inside the device's
max_length_m, 0.05 m): with the arms curled open it has paid out ~6 cm. The ramp then goes to
−curl_pull_m — absolute, from the cable's zero (the straight arms at start), not from its current length:
a relaxed cable pays out slack while the other group bends the arms, and a pull from there only takes
it up."""
POSITION_TOLERANCE_M = 0.005
"""A mount move is done when the mount has stopped within this distance of its target."""


class ArrayPickBehaviour(Behaviour):
    """`array_pick`: approach → descend → curl → lift → check → carry → hover → release."""

    def start(self, ctx: MissionContext) -> None:
        step = self.step
        ctx.drive(step.gripper)
        ctx.drive(step.mount)
        names = ctx.fleet.cable_names(step.gripper)
        self.grasp_i, self.open_i = cable_indices(
            ctx, step.gripper, [GRASP_GROUP, OPEN_GROUP],
            hint=f"an array gripper has cables {GRASP_GROUP!r} and {OPEN_GROUP!r}")
        self.grasp, self.open = names[self.grasp_i], names[self.open_i]
        self.object_start = ctx.object_position(step.gripper, step.object)
        x, y, z = self.object_start
        self.targets = {
            "approach": (x, y, z + step.approach_height_m),
            "descend": (x, y, z + step.grasp_height_m),
            "lift": (x, y, z + min(step.lift_height_m, step.grasp_height_m + step.max_lift_m)),
        }
        if step.carry_to_m is not None:
            self.targets["carry"] = tuple(float(v) for v in step.carry_to_m)
        else:
            lift = self.targets["lift"]
            dx, dy = step.carry_offset_m
            self.targets["carry"] = (lift[0] + dx, lift[1] + dy, lift[2])
        self.lost_in: str | None = None
        self.max_drift_m = 0.0
        self.in_gripper_m: tuple[float, ...] | None = None
        self.phase_s: dict[str, float] = {}
        self.peak_grasp_tension_n = 0.0
        self.capped = False
        self.pulling = False
        self.held: bool | None = None
        self.curl_from_m = 0.0
        self._open_gripper(ctx)
        ctx.fleet.set_cables(step.gripper, [{"cable": self.open, "mode": "force",
                                             "setpoint": step.open_tension_n}])
        self._enter(ctx, "approach")

    resume = start  # after a pause: start the cycle again from the approach (the object may have moved)

    # --- phases ------------------------------------------------------------------------------------
    def _open_gripper(self, ctx: MissionContext) -> None:
        ctx.fleet.set_cables(self.step.gripper, [
            {"cable": self.grasp, "mode": "relaxed", "setpoint": 0.0},
            {"cable": self.open, "mode": "relaxed", "setpoint": 0.0},
        ])

    def _enter(self, ctx: MissionContext, phase: str) -> None:
        step, fleet = self.step, ctx.fleet
        self.phase, self.phase_started_s = phase, ctx.now_s()
        if phase in self.targets:
            speed = step.lift_speed_m_s if phase == "lift" else step.mount_speed_m_s
            fleet.move(step.mount, list(self.targets[phase]), min(speed, step.mount_speed_m_s))
        elif phase == "curl":
            self.curl_from_m = min(CURL_START_MAX_M, fleet.state(step.gripper).cables[self.grasp_i].length_m)
            fleet.set_cables(step.gripper, [
                {"cable": self.grasp, "mode": "position", "setpoint": self.curl_from_m},
                {"cable": self.open, "mode": "relaxed", "setpoint": 0.0},
            ])
        elif phase == "release":
            fleet.set_cables(step.gripper, [
                {"cable": self.grasp, "mode": "relaxed", "setpoint": 0.0},
                {"cable": self.open, "mode": "force", "setpoint": step.release_tension_n},
            ])

    def _done(self, ctx: MissionContext, phase: str) -> None:
        self.phase_s[phase] = round(ctx.now_s() - self.phase_started_s, 3)

    def _mount_arrived(self, ctx: MissionContext, target: tuple[float, ...]) -> bool:
        state = ctx.fleet.state(self.step.mount)
        if state.fault:
            raise MissionError(f"{self.step.mount}: mount fault: {state.fault}")
        return not state.moving and math.dist(state.position_m, target) < POSITION_TOLERANCE_M

    def update(self, ctx: MissionContext) -> Status:
        step, fleet = self.step, ctx.fleet
        gstate = fleet.state(step.gripper)
        grasp = gstate.cables[self.grasp_i]
        t = ctx.now_s() - self.phase_started_s
        phase = self.phase
        if phase in ("carry", "hover") and self._drifted(ctx):
            return self._lost(ctx, phase, f"it fell out of the gripper during the {phase} (moved "
                                          f"{self.max_drift_m * 1000:.0f} mm from where it sat)")
        if phase == "hover":
            if t < step.hover_s:
                return Status.RUNNING
            self._done(ctx, "hover")
            self.object_before_release = ctx.object_position(step.gripper, step.object)
            self._enter(ctx, "release")
            return Status.RUNNING
        if phase in ("approach", "descend", "lift", "carry"):
            if phase in ("lift", "carry"):
                self.peak_grasp_tension_n = max(self.peak_grasp_tension_n, grasp.tension_n)
            if not self._mount_arrived(ctx, self.targets[phase]):
                return Status.RUNNING
            self._done(ctx, phase)
            if phase == "lift":
                self._enter(ctx, "check")
            elif phase == "carry":
                self._after_carry(ctx, grasp.tension_n)
                self._enter(ctx, "hover")
            else:
                self._enter(ctx, "descend" if phase == "approach" else "curl")
            return Status.RUNNING
        if phase == "curl":
            self.peak_grasp_tension_n = max(self.peak_grasp_tension_n, grasp.tension_n)
            if not self.pulling and (grasp.tension_n >= step.curl_tension_n or t >= step.curl_ramp_s):
                # the cap reached, or the ramp done short of it (arms closed loosely round an object, e.g.
                # outside a pot wider than the gripper: 3 N after the 3 cm ramp, seed 2018342793): pull
                # with curl_tension_n from now on, so the grasp tightens during the curl's remaining time
                # and not, as before, at the start of the lift, with the mount already rising
                fleet.set_cables(step.gripper, [{"cable": self.grasp, "mode": "force",
                                                 "setpoint": step.curl_tension_n}])
                self.capped, self.pulling = grasp.tension_n >= step.curl_tension_n, True
            elif not self.pulling:
                ramp = min(1.0, t / step.curl_ramp_s)
                setpoint = self.curl_from_m + (-step.curl_pull_m - self.curl_from_m) * ramp
                fleet.set_cables(step.gripper, [{"cable": self.grasp, "mode": "position",
                                                 "setpoint": setpoint}])
            if t < step.curl_time_s:
                return Status.RUNNING
            self.measured["curl_tension_n"] = round(grasp.tension_n, 3)
            self.measured["curl_pulled_m"] = round(-grasp.length_m, 4)
            self.measured["curl_capped"] = self.capped
            self.object_before_lift = ctx.object_position(step.gripper, step.object)
            raised = self.object_before_lift[2] - self.object_start[2]
            self.measured["curl_raised_object_m"] = round(raised, 4)
            self.mount_before_lift = fleet.state(step.mount).position_m
            self.grasp_before_lift_m = grasp.length_m
            if step.hold_grasp == "length":  # no payout while the object's weight pulls the arms open
                fleet.set_cables(step.gripper, [{"cable": self.grasp, "mode": "position",
                                                 "setpoint": grasp.length_m}])
            else:  # the cable pulls with curl_tension_n through the lift (as since the ramp's end)
                fleet.set_cables(step.gripper, [{"cable": self.grasp, "mode": "force",
                                                 "setpoint": step.curl_tension_n}])
            self._done(ctx, "curl")
            self._enter(ctx, "lift")
            return Status.RUNNING
        if phase == "check":
            if t < step.settle_s:
                return Status.RUNNING
            self._done(ctx, "check")
            return self._check_hold(ctx, gstate)
        if phase == "release":
            if t < step.release_s:
                return Status.RUNNING
            self._done(ctx, "release")
            return self._after_release(ctx, gstate)
        return Status.RUNNING

    def _check_hold(self, ctx: MissionContext, gstate: Any) -> Status:
        step, fleet = self.step, ctx.fleet
        grasp = gstate.cables[self.grasp_i]
        tension_n = grasp.tension_n
        self.measured["hold_grasp_mode"] = str(gstate.modes[self.grasp_i])
        self.measured["lift_grasp_payout_m"] = round(grasp.length_m - self.grasp_before_lift_m, 4)
        obj = ctx.object_position(step.gripper, step.object)
        mount = fleet.state(step.mount).position_m
        mount_rise = mount[2] - self.mount_before_lift[2]
        # the rise during the lift only: a curl that scoops the object up (or knocks it onto the arms) and
        # leaves it there while the mount goes up is not a hold
        object_rise = obj[2] - self.object_before_lift[2]
        loaded = tension_n >= step.hold_min_tension_n
        rose = object_rise >= step.hold_rise_fraction * mount_rise
        self.held = loaded and rose
        self.measured.update(
            object_lift_m=round(object_rise, 4),
            mount_lift_m=round(mount_rise, 4),
            hold_tension_n=round(tension_n, 3),
            held=self.held,
        )
        if fleet.is_simulated(step.gripper):
            self.measured["contact_force_n"] = round(
                fleet.contact_force_n(step.gripper, ctx.scene_name(step.gripper, step.object)), 3)
        self.object_before_release = obj
        if not self.held:
            why = (f"it did not rise with the gripper (needs {step.hold_rise_fraction:.0%} of the lift)"
                   if not rose else "the grasping cable is not loaded")
            return self._lost(ctx, "lift", f"{why} (object +{object_rise * 1000:.0f} mm for mount "
                                           f"+{mount_rise * 1000:.0f} mm, {tension_n:.1f} N)")
        self.in_gripper_m = tuple(o - m for o, m in zip(obj, mount, strict=True))
        self._enter(ctx, "carry")
        return Status.RUNNING

    def _drifted(self, ctx: MissionContext) -> bool:
        """Whether the object has left the place it had in the gripper after the check (carry, hover)."""
        assert self.in_gripper_m is not None
        obj = ctx.object_position(self.step.gripper, self.step.object)
        mount = ctx.fleet.state(self.step.mount).position_m
        drift = math.dist([o - m for o, m in zip(obj, mount, strict=True)], self.in_gripper_m)
        self.max_drift_m = max(self.max_drift_m, drift)
        self.measured["max_drift_m"] = round(self.max_drift_m, 4)
        return drift > self.step.hold_drift_m

    def _lost(self, ctx: MissionContext, phase: str, why: str) -> Status:
        """The object was lost in `phase`: note it, open the gripper (release) and fail after it."""
        self.held = False
        self.lost_in = phase
        self.measured.update(lost_in=phase, held=False)
        self.hold_failure = f"{self.step.object!r} not held: lost in the {phase}: {why}"
        self.object_before_release = ctx.object_position(self.step.gripper, self.step.object)
        self._enter(ctx, "release")
        return Status.RUNNING

    def _after_carry(self, ctx: MissionContext, tension_n: float) -> None:
        step = self.step
        obj = ctx.object_position(step.gripper, step.object)
        mount = ctx.fleet.state(step.mount).position_m
        self.measured["carried_m"] = round(math.dist(obj[:2], self.object_before_lift[:2]), 4)
        self.measured["carried_offset_m"] = round(math.dist(obj[:2], mount[:2]), 4)
        self.measured["carry_tension_n"] = round(tension_n, 3)

    def _after_release(self, ctx: MissionContext, gstate: Any) -> Status:
        step = self.step
        obj = ctx.object_position(step.gripper, step.object)
        self.measured["release_tension_n"] = round(gstate.cables[self.open_i].tension_n, 3)
        self.measured["phase_s"] = self.phase_s
        self.measured["peak_grasp_tension_n"] = round(self.peak_grasp_tension_n, 3)
        if ctx.fleet.is_simulated(step.gripper):
            force = ctx.fleet.contact_force_n(step.gripper, ctx.scene_name(step.gripper, step.object))
            self.measured["contact_after_release_n"] = round(force, 3)
        mount_z = ctx.fleet.state(step.mount).position_m[2]
        drop_m = self.object_before_release[2] - obj[2]
        self.measured["object_drop_m"] = round(drop_m, 4)
        self.measured["object_final_m"] = [round(v, 4) for v in obj]
        self.measured["mount_final_z_m"] = round(mount_z, 4)
        if not self.held:
            self.measured.setdefault("lost_in", "lift")
            return self.fail(self.hold_failure)
        height_m = self.object_before_release[2] - self.object_start[2]
        if drop_m < step.release_drop_fraction * height_m:
            self.held = False
            self.measured.update(held=False, lost_in="release")
            return self.fail(f"{step.object!r} not released: it fell {drop_m * 1000:.0f} mm of its "
                             f"{height_m * 1000:.0f} mm when the gripper opened")
        self.measured["lost_in"] = None
        return self.succeed(f"{step.object!r} picked: lifted {self.measured['object_lift_m'] * 1000:.0f} mm, "
                            f"carried {self.measured['carried_m'] * 1000:.0f} mm, hovered "
                            f"{step.hover_s:g} s, released")

    def stop(self, ctx: MissionContext) -> None:
        """Leave the gripper open and unloaded (both groups relaxed)."""
        if hasattr(self, "grasp"):
            self._open_gripper(ctx)
