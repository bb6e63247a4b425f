"""The vehicle actions of DroneLink: mode, arm, take-off, go-to, hold, yaw, land, return to launch.

Each is confirmed twice: by COMMAND_ACK (a refusal raises CommandDenied carrying the MAV_RESULT)
and by telemetry (the effect not seen in time raises NotConfirmed). Only standard MAVLink commands
and ArduPilot/PX4 standard modes are used, so the same calls fly SITL, a real autopilot or the sim.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from spirob_fleet.drone.errors import CommandDenied, InvalidArgument, NotConfirmed, UnknownMode, WrongMode
from spirob_fleet.drone.modes import Autopilot, canonical, known_modes, mode_request
from spirob_fleet.drone.state import VehicleState

if TYPE_CHECKING:
    from collections.abc import Callable

POSITION_ONLY = 0x0DF8  # SET_POSITION_TARGET_LOCAL_NED: use x y z, ignore velocity, accel, yaw, yaw rate
POSITION_YAW = 0x09F8  # … and use yaw
MAV_CMD = {"arm": 400, "takeoff": 22, "land": 21, "rtl": 20, "set_mode": 176, "yaw": 115}
FORCE_MAGIC = 21196
PREARM_RETRY_S = 0.5
"""An arm refused for a pre-arm check (an autopilot still initialising after boot) is asked again this
often until the arm's timeout; any other refusal is final at once."""


@dataclass(frozen=True, slots=True)
class HoldReport:
    """How well a hold kept its point: the largest distance seen and how many samples it checked."""

    point_ned_m: tuple[float, float, float]
    max_error_m: float
    samples: int
    duration_s: float


def _finite(call: str, **values: float) -> None:
    for name, v in values.items():
        if not isinstance(v, int | float) or not math.isfinite(v):
            raise InvalidArgument(
                f"{name} must be a finite number, got {v!r}", call=call, args=tuple(values.values())
            )


class Actions:
    """Mixed into DroneLink: needs `command_long`, `state`, `wait_for`, `set_setpoint`."""

    command_long: Callable[..., int]
    state: Callable[[], VehicleState]
    wait_for: Callable[..., VehicleState | None]
    set_setpoint: Callable[..., None]
    clock: Callable[[], float]
    cancel: Callable[[], None]

    def _autopilot(self) -> Autopilot:
        return Autopilot(self.state().autopilot)

    def _confirm(
        self,
        predicate: Callable[[VehicleState], bool],
        timeout_s: float,
        call: str,
        args: tuple[Any, ...],
        what: str,
    ) -> VehicleState:
        s = self.wait_for(predicate, timeout_s)
        if s is None:
            now = self.state()
            raise NotConfirmed(
                f"accepted, but telemetry did not show {what} within {timeout_s:.1f} s "
                f"(mode {now.mode}, armed {now.armed}, at {_fmt(now.position_ned_m)})",
                call=call,
                args=args,
                result=0,
            )
        return s

    def set_mode(self, name: str, timeout_s: float = 5.0) -> VehicleState:
        """Switch flight mode by name ('guided', 'loiter', 'land', 'rtl', 'stabilize', …)."""
        call, ap = f"set_mode({name!r})", self._autopilot()
        req = mode_request(ap, name)
        if req is None:
            raise UnknownMode(
                f"{ap.value} has no mode {name!r}",
                call=call,
                args=(name,),
                hint=f"known: {', '.join(known_modes(ap))}",
            )
        want = canonical(name)
        if ap is Autopilot.PX4 and want == "guided":  # PX4 leaves offboard unless setpoints already stream
            s = self.state()
            self.set_setpoint(POSITION_ONLY, (*s.position_ned_m, 0.0))
        elif want != "guided":
            # leaving guided ends what guided flew to: a stream left running would take the vehicle
            # back to that target the moment it is next guided (after an RTL, over the next take-off)
            self.set_setpoint(None)
        self.command_long(
            MAV_CMD["set_mode"],
            (req.base_mode, req.custom_mode, req.custom_sub_mode),
            call=call,
            args=(name,),
        )
        return self._confirm(lambda s: s.mode == want, timeout_s, call, (name,), f"mode {want}")

    def arm(self, timeout_s: float = 5.0) -> VehicleState:
        """Arm the motors. A refusal for a pre-arm check (the autopilot's "PreArm: …", as after boot)
        is asked again every PREARM_RETRY_S until timeout_s, then raised; any other (LAND/RTL, …) at once."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.command_long(MAV_CMD["arm"], (1,), call="arm()")
                break
            except CommandDenied as exc:
                if "PreArm" not in (exc.hint or "") or time.monotonic() + PREARM_RETRY_S >= deadline:
                    raise
                self.wait_for(lambda s: False, PREARM_RETRY_S)
        return self._confirm(lambda s: s.armed, max(0.5, deadline - time.monotonic()), "arm()", (), "armed")

    def disarm(self, force: bool = False, timeout_s: float = 5.0) -> VehicleState:
        """Disarm (refused in flight unless force=True, which drops a flying vehicle)."""
        call = f"disarm(force={force})"
        self.command_long(MAV_CMD["arm"], (0, FORCE_MAGIC if force else 0), call=call, args=(force,))
        return self._confirm(lambda s: not s.armed, timeout_s, call, (force,), "disarmed")

    def takeoff(self, alt_m: float, tolerance_m: float = 0.3, timeout_s: float = 30.0) -> VehicleState:
        """Climb to alt_m above home (ArduPilot: in GUIDED, armed); done when telemetry shows the altitude."""
        call = f"takeoff({alt_m})"
        _finite(call, alt_m=alt_m, tolerance_m=tolerance_m)
        if not 0.5 <= alt_m <= 120.0:
            raise InvalidArgument(f"alt_m {alt_m} must be within 0.5..120 m", call=call, args=(alt_m,))
        s = self.state()
        self.set_setpoint(None)  # a streamed target from before overrides ArduPilot's take-off climb
        param7 = alt_m
        if Autopilot(s.autopilot) is Autopilot.PX4:  # PX4 takes an AMSL altitude
            param7 = (s.home_amsl_m if math.isfinite(s.home_amsl_m) else 0.0) + alt_m
        self.command_long(
            MAV_CMD["takeoff"], (0, 0, 0, math.nan, math.nan, math.nan, param7), call=call, args=(alt_m,)
        )
        done = self._confirm(
            lambda st: -st.position_ned_m[2] >= alt_m - tolerance_m,
            timeout_s,
            call,
            (alt_m,),
            f"altitude {alt_m} m",
        )
        n, e, _ = done.position_ned_m
        self._hold_point = (n, e, -alt_m)
        if done.mode == "guided":
            self.set_setpoint(POSITION_ONLY, (n, e, -alt_m, 0.0))
        return done

    def _need_guided(self, call: str, args: tuple[Any, ...]) -> VehicleState:
        s = self.state()
        if s.mode != "guided" or not s.armed:
            raise WrongMode(
                f"needs mode guided and armed (mode {s.mode}, armed {s.armed})",
                call=call,
                args=args,
                hint="arm and take off in guided first (set_mode('guided'), arm(), takeoff(alt_m))",
            )
        return s

    def set_position_target_ned(
        self, north_m: float, east_m: float, down_m: float, yaw_deg: float | None = None
    ) -> tuple[float, float, float]:
        """Send (and keep streaming) a NED position target without waiting: for behaviour-style callers
        that check `state().distance_to_m(point)` themselves. Needs guided and armed."""
        call = f"set_position_target_ned({north_m}, {east_m}, {down_m})"
        args = (north_m, east_m, down_m, yaw_deg)
        _finite(call, north_m=north_m, east_m=east_m, down_m=down_m)
        if yaw_deg is not None:
            _finite(call, yaw_deg=yaw_deg)
        self._need_guided(call, args)
        point = (float(north_m), float(east_m), float(down_m))
        if yaw_deg is None:
            self.set_setpoint(POSITION_ONLY, (*point, 0.0))
        else:
            self.set_setpoint(POSITION_YAW, (*point, math.radians(yaw_deg)))
        self._hold_point = point
        return point

    def goto_ned(
        self,
        north_m: float,
        east_m: float,
        down_m: float,
        tolerance_m: float = 0.3,
        timeout_s: float = 60.0,
        yaw_deg: float | None = None,
        speed_m_s: float | None = None,
    ) -> VehicleState:
        """Fly to a local NED point (down negative is up); done when telemetry is within tolerance_m.
        With `speed_m_s`, the target moves from where the vehicle is to the point at that speed, and
        the vehicle follows it (a single far target starts the position loop at its top speed: 1.5
        m/s from 1.24 m in the built-in vehicle, which shakes a load out of the arm)."""
        args = (north_m, east_m, down_m, tolerance_m, timeout_s)
        call = f"goto_ned({north_m}, {east_m}, {down_m})"
        _finite(call, tolerance_m=tolerance_m, timeout_s=timeout_s)
        if tolerance_m <= 0 or timeout_s <= 0:
            raise InvalidArgument("tolerance_m and timeout_s must be > 0", call=call, args=args)
        if speed_m_s is not None:
            _finite(call, speed_m_s=speed_m_s)
            if speed_m_s <= 0:
                raise InvalidArgument("speed_m_s must be > 0", call=call, args=args)
            _finite(call, north_m=north_m, east_m=east_m, down_m=down_m)
            self._need_guided(call, args)
            leg = _Leg(self, self.state().position_ned_m, (north_m, east_m, down_m), speed_m_s, yaw_deg)
            return self._confirm(
                lambda s: leg.moved_on() and s.distance_to_m(leg.point) <= tolerance_m,
                timeout_s,
                call,
                args,
                f"the vehicle within {tolerance_m} m of {_fmt(leg.point)} (at {speed_m_s} m/s)",
            )
        point = self.set_position_target_ned(north_m, east_m, down_m, yaw_deg)
        return self._confirm(
            lambda s: s.distance_to_m(point) <= tolerance_m,
            timeout_s,
            call,
            args,
            f"the vehicle within {tolerance_m} m of {_fmt(point)}",
        )

    def hold_here(self) -> VehicleState:
        """Cancel what is in flight and hold where the vehicle is now: in guided a position setpoint
        at its estimate, otherwise LOITER (ArduPilot) / AUTO.LOITER (PX4)."""
        self.cancel()
        s = self.state()
        if s.armed and s.mode == "guided" and all(map(math.isfinite, s.position_ned_m)):
            self.set_setpoint(POSITION_ONLY, (*s.position_ned_m, 0.0))
            self._hold_point = tuple(s.position_ned_m)
            return s
        if s.armed:
            return self.set_mode("loiter")
        return s

    def hold(self, duration_s: float = 0.0, tolerance_m: float = 0.5, settle_s: float = 10.0) -> HoldReport:
        """Stop where it is (guided: a setpoint at the last go-to point or here; else LOITER), then check
        for duration_s that it stays within tolerance_m; NotConfirmed if it strays."""
        call = f"hold({duration_s}, {tolerance_m})"
        _finite(call, duration_s=duration_s, tolerance_m=tolerance_m)
        s = self.state()
        if s.mode == "guided":
            point = getattr(self, "_hold_point", None)
            if point is None or s.distance_to_m(point) > 3.0 * tolerance_m:
                point = s.position_ned_m
            self.set_setpoint(POSITION_ONLY, (*point, 0.0))
        else:
            self.set_mode("loiter")
            point = self.state().position_ned_m
        self._confirm(
            lambda st: st.speed_m_s < 0.3 and st.distance_to_m(point) <= tolerance_m,
            settle_s,
            call,
            (duration_s, tolerance_m),
            "the vehicle settled",
        )
        start, worst, n = self.clock(), 0.0, 0
        while self.clock() - start < duration_s:
            st = self.wait_for(lambda _s: False, 0.05) or self.state()
            err = st.distance_to_m(point)
            worst, n = max(worst, err), n + 1
            if err > tolerance_m:
                raise NotConfirmed(
                    f"strayed {err:.2f} m from {_fmt(point)} (tolerance {tolerance_m} m)",
                    call=call,
                    args=(duration_s, tolerance_m),
                    result=0,
                )
        return HoldReport(
            point_ned_m=tuple(point), max_error_m=worst, samples=n, duration_s=self.clock() - start
        )

    def set_yaw(
        self,
        yaw_deg: float,
        rate_deg_s: float = 30.0,
        relative: bool = False,
        tolerance_deg: float = 3.0,
        timeout_s: float = 30.0,
    ) -> VehicleState:
        """Turn to a heading (degrees clockwise from north, or by yaw_deg when relative)."""
        call = f"set_yaw({yaw_deg})"
        args = (yaw_deg, rate_deg_s, relative)
        _finite(call, yaw_deg=yaw_deg, rate_deg_s=rate_deg_s)
        s = self._need_guided(call, args)
        goal = (s.yaw_deg + yaw_deg if relative else yaw_deg) % 360.0
        if Autopilot(s.autopilot) is Autopilot.PX4:  # PX4 offboard: yaw rides on the position setpoint
            point = getattr(self, "_hold_point", None) or s.position_ned_m
            self.set_setpoint(POSITION_YAW, (*point, math.radians(goal)))
        else:
            direction = 0 if not relative else (1 if yaw_deg >= 0 else -1)  # 0: shortest way (absolute)
            self.command_long(
                MAV_CMD["yaw"],
                (abs(yaw_deg) if relative else goal, rate_deg_s, direction, 1 if relative else 0),
                call=call,
                args=args,
            )

        def there(st: VehicleState) -> bool:
            return abs((st.yaw_deg - goal + 180.0) % 360.0 - 180.0) <= tolerance_deg

        return self._confirm(there, timeout_s, call, args, f"heading {goal:.1f}°")

    def land(self, timeout_s: float = 90.0) -> VehicleState:
        """Land where it is; done when telemetry shows it disarmed on the ground."""
        self.set_setpoint(None)
        self.command_long(MAV_CMD["land"], (0, 0, 0, math.nan, math.nan, math.nan, math.nan), call="land()")
        return self._confirm(
            lambda s: not s.armed and s.landed_state in ("on_ground", "undefined"),
            timeout_s,
            "land()",
            (),
            "disarmed on the ground",
        )

    def rtl(self, timeout_s: float = 180.0, wait_landed: bool = True) -> VehicleState:
        """Return to launch; done when in RTL (wait_landed: when disarmed on the ground at home)."""
        self.set_setpoint(None)
        self.command_long(MAV_CMD["rtl"], (), call="rtl()")
        s = self._confirm(lambda st: st.mode == "rtl" or not st.armed, 5.0, "rtl()", (), "mode rtl")
        if not wait_landed:
            return s
        return self._confirm(lambda st: not st.armed, timeout_s, "rtl()", (), "landed and disarmed")


def _fmt(p: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{c:.2f}" for c in p) + ")"


class _Leg:
    """A go-to's target moving at a speed: `moved_on()` puts it where it is due now (called with each
    telemetry sample, from the go-to's wait) and says whether it has reached the end point."""

    def __init__(self, link: Actions, start: tuple[float, float, float], point: tuple[float, float, float],
                 speed_m_s: float, yaw_deg: float | None) -> None:
        self.link, self.start, self.speed_m_s, self.yaw_deg = link, start, speed_m_s, yaw_deg
        self.point = (float(point[0]), float(point[1]), float(point[2]))
        self.length_m = math.dist(start, self.point) if all(map(math.isfinite, start)) else 0.0
        self.t0 = link.clock()
        self.done = False
        self.moved_on()

    def moved_on(self) -> bool:
        if self.done:
            return True
        due_m = self.speed_m_s * (self.link.clock() - self.t0)
        f = 1.0 if self.length_m <= 0 else min(1.0, due_m / self.length_m)
        self.done = f >= 1.0  # (the end point itself: a start not known, not finite, has length 0)
        target = self.point if self.done else tuple(
            a + (b - a) * f for a, b in zip(self.start, self.point, strict=True))
        self.link.set_position_target_ned(*target, self.yaw_deg)
        return self.done
