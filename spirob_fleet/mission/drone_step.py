"""The `drone` step: one drone action, run on a worker thread so the mission keeps ticking.

The drone is `ctx.drones[name]`: on the live fleet a RemoteDrone (drone/remote.py), which asks the
drone's agent, the one holder of the vehicle's MAVLink link, to run the action and waits for its end.
The action ends when the autopilot acknowledged it *and* telemetry confirmed it (a go-to is done
when the vehicle is there). The behaviour starts that call on its own thread and reports RUNNING
until it returns; a typed DroneError fails the step with its MAV_RESULT in the measured values.
"""

from __future__ import annotations

import math
import threading
from typing import Any

from spirob_fleet.drone.errors import Cancelled
from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.context import MissionContext, MissionError, waypoint_ned_m

RESUMABLE = ("goto", "hold", "yaw")
"""Actions a pause cancels (the drone holds) and a resume starts again; the others (arm, mode,
take-off, land, RTL) are the autopilot's own sequences and finish while paused."""
STOP_JOIN_S = 5.0
"""How long an interrupted step waits for its cancelled call to return."""
DEFAULT_TIMEOUT_S = {"mode": 5.0, "arm": 10.0, "takeoff": 60.0, "goto": 90.0, "yaw": 30.0, "land": 120.0,
                     "rtl": 240.0}


def _call(link: Any, step: Any, goto_ned_m: tuple[float, float, float] | None = None) -> dict[str, Any]:
    """Run the action on the link (blocking) and return what it measured (a goto goes to `goto_ned_m`)."""
    timeout = step.timeout_s or DEFAULT_TIMEOUT_S.get(step.action, 30.0)
    action = step.action
    if action == "arm":
        link.set_mode("guided")
        state = link.arm(timeout_s=timeout)
    elif action == "mode":
        state = link.set_mode(step.mode, timeout_s=timeout)
    elif action == "takeoff":
        state = link.takeoff(step.altitude_m, timeout_s=timeout)
    elif action == "goto":
        n, e, d = goto_ned_m if goto_ned_m is not None else step.position_ned_m
        speed = {} if step.speed_m_s is None else {"speed_m_s": step.speed_m_s}
        state = link.goto_ned(n, e, d, tolerance_m=step.tolerance_m, timeout_s=timeout, **speed)
    elif action == "hold":
        report = link.hold(step.duration_s or 0.0, tolerance_m=step.tolerance_m)
        return {
            "max_error_m": report.max_error_m,
            "samples": report.samples,
            "point_ned_m": list(report.point_ned_m),
            "held_s": report.duration_s,
        }
    elif action == "yaw":
        state = link.set_yaw(math.degrees(step.yaw_rad), timeout_s=timeout)
    elif action == "land":
        state = link.land(timeout_s=timeout)
    elif action == "rtl":
        state = link.rtl(timeout_s=timeout)
    elif action == "disarm":
        state = link.disarm(timeout_s=timeout)
    else:  # the spec's Literal makes this unreachable for validated steps
        raise MissionError(f"unknown drone action {action!r}")
    return {"position_ned_m": list(state.position_ned_m), "mode": state.mode, "armed": state.armed}


class DroneBehaviour(Behaviour):
    """Start the DroneLink call on a thread; succeed or fail when it returns."""

    def start(self, ctx: MissionContext) -> None:
        link = ctx.drones.get(self.step.device)
        if link is None:
            raise MissionError(
                f"no drone {self.step.device!r} to drive (its agent is not in this mission's fleet)",
                hint="run the mission with the drone's device file in the devices folder, and its agent "
                "running (`spirob-fleet up`)",
            )
        goto_ned_m = None
        if self.step.waypoint is not None:
            goto_ned_m = waypoint_ned_m(ctx, self.step.waypoint)
            self.measured["waypoint"] = self.step.waypoint
        self.outcome: dict[str, Any] | SpirobError | None = None
        self._done = threading.Event()

        def work() -> None:
            try:
                self.outcome = _call(link, self.step, goto_ned_m)
            except SpirobError as exc:
                self.outcome = exc
            finally:
                self._done.set()

        self._thread = threading.Thread(target=work, name=f"drone-{self.step.action}", daemon=True)
        self._thread.start()

    def update(self, ctx: MissionContext) -> Status:
        if not self._done.is_set():
            return Status.RUNNING
        if isinstance(self.outcome, SpirobError):
            exc = self.outcome
            self.measured["error"] = type(exc).__name__
            result = getattr(exc, "result", None)
            if result is not None:
                self.measured["mav_result"] = result
            return self.fail(exc.message)
        return self.succeed(f"{self.step.action} done", **(self.outcome or {}))

    def resume(self, ctx: MissionContext) -> None:
        """After a pause (the engine held the drone, which cancelled a go-to, hold or yaw): start the
        action again from where the drone is."""
        if self.step.action in RESUMABLE and isinstance(self.outcome, Cancelled):
            self.start(ctx)

    def stop(self, ctx: MissionContext) -> None:
        """Interrupted (abort, timeout): end the call's wait, so no go-to thread outlives its step."""
        done = getattr(self, "_done", None)
        if done is None or done.is_set():
            return
        link = ctx.drones.get(self.step.device)
        if link is not None:
            link.cancel()
        self._thread.join(timeout=STOP_JOIN_S)
