"""Whip and curl on a 3-cable arm (the paper's Figure 5D–E): a sawtooth whips, an open-loop curl grasps.

Phases: *pull* — the whip cable's length is ramped from its zero (0 m paid out, the straight arm) to
`-whip_pull_m` over `whip_time_s` (the sawtooth's rising edge, position setpoints every tick; the
others relaxed: a pull from the current length would start from wherever a limp cable had drifted),
the arm curls towards
that cable; *release* — the whip cable is relaxed at once (the sawtooth's falling edge): the body's
elasticity, inertia and gravity throw it out to the other side; *curl* — after `RELEASE_S`, the other
cables are pulled with `curl_tension_n` for `curl_time_s` (open loop) and the arm curls up where the
whip has thrown it, around whatever it hit. Measured: the whip cable's pulled length, its peak speed
and tension, each curl cable's tension and length at the end, and in simulation, with a target
object, the contact force on it after the curl (held if > 0) and how far the curl lifted it
(`target_rise_m`: a wrapped handle of a free object is pulled up towards the arm's base; an arm that
only presses on it does not lift it — evidence only, a fixed object never rises). The device
reports no tip pose, so the tip speed is not measured here (tests and benchmarks take it from the
simulation's body).

The phases are timed on the device's clock (its telemetry's `stamp_s`), not the mission's: a
simulation slower than real time lags behind the wall clock (the agent reports `sim_lag`), and the
whip's 0.35 s swing must be 0.35 s of the arm's own time. Each phase's device and wall durations are
measured (`phase_s`, `phase_wall_s`).
"""

from __future__ import annotations

from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.context import MissionContext, MissionError, cable_indices
from spirob_fleet.mission.strategies.lift_check import held_reference

RELEASE_S = 0.35
"""Time from the release to the curl command: the whip's swing out (in simulation, 0.25 s curled the
1 m arm before it reached a bar 14 cm out and 0.5 s after it had bounced off; 0.35 s wrapped it)."""

HELD_CONTACT_N = 0.0
"""The target is held when the arm presses on it with more than this …"""
HOLD_WINDOW_S = 0.3
"""… at the end of the curl and in at least HOLD_FRACTION of the ticks of its last HOLD_WINDOW_S."""
HOLD_FRACTION = 0.8
STALL_WALL_S = 20.0
"""The whip fails if the device's clock has not covered a phase in this much wall time (no telemetry)."""


def whip_cables(ctx: MissionContext, step) -> tuple[list[str], int, list[int]]:
    """The device's cable names and the indices of the step's whip cable and curl cables (distinct);
    MissionError for a cable the device does not have."""
    names = ctx.fleet.cable_names(step.device)
    whip, *curl = cable_indices(ctx, step.device, [step.whip_cable, *step.curl_cables],
                                hint="name the device's cables or their indices")
    if whip in curl or len(set(curl)) != len(curl) or not curl:
        raise MissionError(f"{step.device}: whip cable {step.whip_cable!r} and curl cables "
                           f"{step.curl_cables} must be distinct",
                           hint="e.g. whip_cable: 0, curl_cables: [1, 2]")
    return names, whip, curl


class WhipCurlBehaviour(Behaviour):
    """`whip_curl`: pull → release → curl, open loop, on the step's cables."""

    def start(self, ctx: MissionContext) -> None:
        step = self.step
        device = step.device
        ctx.drive(device)
        self.names, self.whip, self.curl = whip_cables(ctx, step)
        names = self.names
        start = self._target_position(ctx)
        self.target_z0 = None if start is None else start[2]
        if start is not None:  # where the target was when the whip began (a missed one may have moved it)
            self.measured["target_start_m"] = [round(v, 4) for v in start]
        if ctx.fleet.is_simulated(device):  # and where the arm hung: its base and its tip (a swinging arm)
            points = ctx.fleet.body_points(device)
            self.measured["arm_tip_start_m"] = [round(v, 4) for v in points[0]]
            self.measured["arm_base_start_m"] = [round(v, 4) for v in points[-1]]
        state = ctx.fleet.state(device)
        self.start_length_m = state.cables[self.whip].length_m
        self.phase = "pull"
        self.phase_started_s = state.stamp_s
        self.phase_wall_started_s = ctx.now_s()
        self.phase_s: dict[str, float] = {}
        self.phase_wall_s: dict[str, float] = {}
        self.peak_speed_m_s = 0.0
        self.peak_tension_n = 0.0
        self.contacts: list[float] = []
        relax = [{"cable": names[i], "mode": "relaxed", "setpoint": 0.0} for i in self.curl]
        ctx.fleet.set_cables(device, relax)
        self._send_pull(ctx, 0.0)

    def _send_pull(self, ctx: MissionContext, t_s: float) -> None:
        fraction = min(1.0, max(0.0, t_s) / self.step.whip_time_s)
        setpoint = -self.step.whip_pull_m * fraction
        ctx.fleet.set_cables(self.step.device, [{"cable": self.names[self.whip], "mode": "position",
                                                 "setpoint": setpoint}])

    def _next(self, ctx: MissionContext, phase: str, stamp_s: float) -> None:
        wall = ctx.now_s()
        self.phase_s[self.phase] = round(stamp_s - self.phase_started_s, 4)
        self.phase_wall_s[self.phase] = round(wall - self.phase_wall_started_s, 4)
        self.phase, self.phase_started_s, self.phase_wall_started_s = phase, stamp_s, wall

    def resume(self, ctx: MissionContext) -> None:
        """After a pause: the whip is a dynamic move, so start it again from the pull."""
        self.start(ctx)

    def update(self, ctx: MissionContext) -> Status:
        step, fleet = self.step, ctx.fleet
        state = fleet.state(step.device)
        whip = state.cables[self.whip]
        self.peak_speed_m_s = max(self.peak_speed_m_s, abs(whip.speed_m_s))
        self.peak_tension_n = max(self.peak_tension_n, whip.tension_n)
        t = state.stamp_s - self.phase_started_s
        if ctx.now_s() - self.phase_wall_started_s > STALL_WALL_S:
            return self.fail(f"{step.device}'s clock covered {t:.2f} s of the {self.phase} phase in "
                             f"{STALL_WALL_S:g} s (no telemetry?)")
        if self.phase == "pull":
            if t < step.whip_time_s:
                self._send_pull(ctx, t)
                return Status.RUNNING
            self.measured["whip_pulled_m"] = round(-whip.length_m, 5)
            self.measured["whip_start_length_m"] = round(self.start_length_m, 5)
            release = {"cable": self.names[self.whip], "mode": "relaxed", "setpoint": 0.0}
            fleet.set_cables(step.device, [release])
            self._next(ctx, "release", state.stamp_s)
            return Status.RUNNING
        if self.phase == "release":
            if t < RELEASE_S:
                return Status.RUNNING
            fleet.set_cables(step.device, [{"cable": self.names[i], "mode": "force",
                                            "setpoint": step.curl_tension_n} for i in self.curl])
            self._next(ctx, "curl", state.stamp_s)
            return Status.RUNNING
        if t >= step.curl_time_s - HOLD_WINDOW_S:
            self._sample_contact(ctx)
        if t < step.curl_time_s:
            return Status.RUNNING
        self._next(ctx, "done", state.stamp_s)
        return self._finish(ctx, state)

    def _target(self, ctx: MissionContext) -> str | None:
        target = self.step.target.object if self.step.target is not None else None
        if target is None or not ctx.fleet.is_simulated(self.step.device):
            return None
        return ctx.scene_name(self.step.device, target)

    def _target_position(self, ctx: MissionContext) -> tuple[float, float, float] | None:
        target = self._target(ctx)
        if target is None:
            return None
        poses = ctx.fleet.object_poses(self.step.device)
        if target not in poses:
            return None
        x, y, z = poses[target][0]
        return float(x), float(y), float(z)

    def _target_z(self, ctx: MissionContext) -> float | None:
        position = self._target_position(ctx)
        return None if position is None else position[2]

    def _sample_contact(self, ctx: MissionContext) -> None:
        target = self._target(ctx)
        if target is not None:
            self.contacts.append(ctx.fleet.contact_force_n(self.step.device, target))

    def _finish(self, ctx: MissionContext, state) -> Status:
        step = self.step
        self.measured.update(
            phase_s=self.phase_s,
            phase_wall_s=self.phase_wall_s,
            whip_peak_speed_m_s=round(self.peak_speed_m_s, 4),
            whip_peak_tension_n=round(self.peak_tension_n, 3),
            curl_tension_n={self.names[i]: round(state.cables[i].tension_n, 3) for i in self.curl},
            curl_length_m={self.names[i]: round(state.cables[i].length_m, 5) for i in self.curl},
            tip_speed_m_s=None,
        )
        target = self._target(ctx)
        if target is None:
            return self.succeed("whipped and curled (open loop)")
        force = ctx.fleet.contact_force_n(step.device, target)
        touching = sum(c > HELD_CONTACT_N for c in self.contacts) / max(1, len(self.contacts))
        z1 = self._target_z(ctx)
        rise = None if z1 is None or self.target_z0 is None else z1 - self.target_z0
        held = force > HELD_CONTACT_N and touching >= HOLD_FRACTION
        self.measured.update(contact_force_n=round(force, 4), contact_fraction=round(touching, 3), held=held,
                             target_rise_m=None if rise is None else round(rise, 4))
        if not held:
            lifted = "" if rise is None else f", lifted {rise:.3f} m"
            return self.fail(f"curled, but {step.target.object!r} is not held "
                             f"({force:.2f} N at the end, touching {100 * touching:.0f} % of the last "
                             f"{HOLD_WINDOW_S:g} s{lifted})")
        held_reference(ctx, step.device, step.target.object)
        return self.succeed(f"{step.target.object!r} held ({force:.2f} N contact)")

    def stop(self, ctx: MissionContext) -> None:
        """Leave the curl on if it succeeded (the object is held); nothing else to undo."""
