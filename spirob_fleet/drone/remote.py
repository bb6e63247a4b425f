"""`RemoteDrone`: the drone as the mission engine drives it, through the fleet client and its agent.

It answers what the mission's steps and strategies call on a drone (the calls of DroneLink:
`set_position_target_ned` without waiting, `state()`, `wait_for`, `cancel`, `hold_here`, and the
blocking actions `set_mode`, `arm`, `takeoff`, `goto_ned`, `hold`, `set_yaw`, `land`, `rtl`,
`disarm`), but opens no MAVLink link: each call is a command to the drone's agent (drone/agent.py),
the only holder of the vehicle's link. A blocking action is started by its command and waited for
on the agent's state, which says how it ended; its DroneError comes back as the same type, with its
MAV_RESULT. The commands carry this client's lease (FleetClient takes and renews it).
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from spirob_fleet.drone import errors as derr
from spirob_fleet.drone.actions import HoldReport
from spirob_fleet.drone.config import LinkLossAction
from spirob_fleet.drone.state import LinkLost, VehicleState
from spirob_fleet.errors import SpirobError
from spirob_fleet.fleet import codec
from spirob_fleet.fleet.keys import FleetKeys

ACK_TIMEOUT_S = 6.0
"""How long a command waits for its ack (a new action may first wait for the cancelled one to end)."""
ACTION_MARGIN_S = 10.0
"""An action's result is awaited this much longer than the action's own timeout."""
HOLD_SETTLE_S = 10.0
"""A hold first waits (in the agent's link) up to this long for the vehicle to settle."""
ERRORS: dict[str, type[derr.DroneError]] = {
    cls.__name__: cls
    for cls in (
        derr.DroneError,
        derr.CommandDenied,
        derr.NotConfirmed,
        derr.DroneTimeout,
        derr.WrongMode,
        derr.UnknownMode,
        derr.Cancelled,
        derr.LinkLostError,
        derr.LinkSetupError,
        derr.InvalidArgument,
    )
}
"""The DroneErrors an action's end can name, by class name (a static table, no import by name)."""
_FLOATS = {"battery_v", "relative_alt_m", "home_amsl_m", "stamp_s"}
_AGES = {"heartbeat_age_s", "position_age_s"}
_TRIPLES = {"position_ned_m", "velocity_ned_m_s", "attitude_rpy_rad"}


def vehicle_state(data: dict[str, Any]) -> VehicleState:
    """A VehicleState from its `as_dict()` form (null: unknown, NaN again; an unknown age: infinite)."""
    fields: dict[str, Any] = {}
    for name in VehicleState.__slots__:
        if name not in data:
            continue
        value = data[name]
        if name in _TRIPLES:
            value = tuple(math.nan if v is None else float(v) for v in value)
        elif name in _AGES:
            value = math.inf if value is None else float(value)
        elif name in _FLOATS:
            value = math.nan if value is None else float(value)
        fields[name] = value
    return VehicleState(**fields)


def _loss_action(value: Any) -> LinkLossAction:
    try:
        return LinkLossAction(value)
    except ValueError:
        return LinkLossAction.AUTOPILOT


def drone_error(ended: dict[str, Any]) -> derr.DroneError:
    """The DroneError an ended action reports, as its own type (message, call, MAV_RESULT, hint)."""
    cls = ERRORS.get(str(ended.get("error")), derr.DroneError)
    exc = cls.__new__(cls)
    SpirobError.__init__(exc, str(ended.get("message")), hint=ended.get("hint"))
    exc.call = str(ended.get("call") or "")
    exc.call_args = ()
    exc.result = ended.get("mav_result")
    return exc


class RemoteDrone:
    """One drone of the fleet, driven through `client` (its state heard on `session`)."""

    def __init__(self, client: Any, session: Any, name: str, *, keys: FleetKeys | None = None) -> None:
        self.client = client
        self.name = name
        self.keys = keys or client.keys
        self._cond = threading.Condition()
        self._state = VehicleState()
        self._action: dict[str, Any] | None = None
        self._received = 0
        self._last_state_mono = time.monotonic()
        self._lost_cbs: list[Callable[[LinkLost], None]] = []
        self._regained_cbs: list[Callable[[VehicleState], None]] = []
        self._sub = session.declare_subscriber(self.keys.state(name), self._on_state)
        client.on_event(self._on_event)

    def close(self) -> None:
        """Stop listening and give the drone's lease back."""
        self._lost_cbs.clear()
        self._regained_cbs.clear()
        with contextlib.suppress(Exception):  # the session may be closed already
            self._sub.undeclare()
        self.client.release(self.name)

    def __enter__(self) -> RemoteDrone:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- what the agent publishes -------------------------------------------------------------------------
    def _on_state(self, sample: Any) -> None:
        try:
            data = codec.decode_json(sample.payload.to_bytes())
            state = vehicle_state(data["drone"])
        except (ValueError, KeyError, TypeError):
            return  # not a drone agent's state: nothing to take from it
        with self._cond:
            self._state = state
            self._action = data.get("action")
            self._received += 1
            self._last_state_mono = time.monotonic()
            self._cond.notify_all()

    def _on_event(self, event: dict[str, Any]) -> None:
        if event.get("device") != self.name:
            return
        data = event.get("data") or {}
        if event["kind"] == "link_lost":
            lost = LinkLost(
                heartbeat_age_s=float(data.get("heartbeat_age_s") or 0.0),
                timeout_s=float(data.get("timeout_s") or 0.0),
                action=_loss_action(data.get("action")),
                stamp_s=float(event.get("stamp_s", 0.0)),
                last_state=self.state(),
            )
            for cb in list(self._lost_cbs):
                cb(lost)
        elif event["kind"] == "link_regained":
            for cb in list(self._regained_cbs):
                cb(self.state())

    def on_link_lost(self, callback: Callable[[LinkLost], None]) -> None:
        """Call `callback(LinkLost)` when the agent says the vehicle's heartbeat stopped."""
        self._lost_cbs.append(callback)

    def on_link_regained(self, callback: Callable[[VehicleState], None]) -> None:
        """Call `callback(state)` when the agent says heartbeats are back."""
        self._regained_cbs.append(callback)

    def wait_ready(self, timeout_s: float = 10.0) -> VehicleState:
        """Block until the agent's first state arrived (DroneTimeout naming the drone otherwise)."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._received > 0, timeout_s):
                raise derr.DroneTimeout(
                    f"no state from the drone agent {self.name!r} within {timeout_s:g} s",
                    call="wait_ready()",
                    hint="is `spirob-fleet up` (or `drone agent`) running in this fleet?",
                )
            return self._state

    def state(self) -> VehicleState:
        """The latest vehicle state the agent published."""
        with self._cond:
            return self._state

    def wait_for(
        self,
        predicate: Callable[[VehicleState], bool],
        timeout_s: float,
        raise_on_link_loss: bool = True,
        max_silence_s: float | None = None,
    ) -> VehicleState | None:
        """The first state satisfying `predicate`, or None after timeout_s (LinkLostError on link loss;
        AgentSilent when `max_silence_s` is given and no state came from the agent for that long)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                s = self._state
                if predicate(s):
                    return s
                if s.link_lost and raise_on_link_loss:
                    raise derr.LinkLostError(
                        "vehicle heartbeat lost (the drone agent says)", call="wait_for()"
                    )
                silent_s = time.monotonic() - self._last_state_mono
                if max_silence_s is not None and silent_s > max_silence_s:
                    raise derr.AgentSilent(
                        f"no state from the drone agent {self.name!r} for {silent_s:.1f} s",
                        call="wait_for()",
                        hint="is its agent (`spirob-fleet up`) still running?",
                    )
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(min(left, 0.1))

    # --- commands ------------------------------------------------------------------------------------------
    def _command(self, op: str, **args: Any) -> dict[str, Any]:
        return self.client.command(self.name, op, timeout_s=ACK_TIMEOUT_S, **args)

    def _action_call(self, op: str, wait_s: float, **args: Any) -> dict[str, Any]:
        """Start an action on the agent and wait for its end; its result, or its DroneError raised."""
        action_id = self._command(op, **args)["action_id"]
        deadline = time.monotonic() + wait_s + ACTION_MARGIN_S
        with self._cond:
            while True:
                action = self._action
                if action is not None and action.get("id") == action_id and action.get("status") != "running":
                    break
                if action is not None and isinstance(action.get("id"), int) and action["id"] > action_id:
                    raise derr.Cancelled(f"{op} was replaced by another action", call=op)
                if self.name not in self.client.devices():
                    raise derr.LinkLostError(
                        f"the drone agent {self.name!r} left the fleet",
                        call=op,
                        hint="its failsafes act on their own; see its log",
                    )
                left = deadline - time.monotonic()
                if left <= 0:
                    raise derr.DroneTimeout(
                        f"the agent did not report the end of {op} in {wait_s:g} s",
                        call=op,
                        hint="is the drone agent overloaded?",
                    )
                self._cond.wait(min(left, 0.2))
        if action["status"] == "done":
            return action.get("result") or {}
        raise drone_error(action)

    def _state_of(self, result: dict[str, Any]) -> VehicleState:
        s = self.state()
        position = result.get("position_ned_m")
        if position is None:
            return s
        from dataclasses import replace

        return replace(
            s,
            position_ned_m=tuple(math.nan if v is None else v for v in position),
            mode=result.get("mode", s.mode),
            armed=bool(result.get("armed", s.armed)),
        )

    def set_position_target_ned(
        self, north_m: float, east_m: float, down_m: float, yaw_deg: float | None = None
    ) -> tuple[float, float, float]:
        """Send a NED position target now, without waiting (the agent's link keeps streaming it)."""
        for v in (north_m, east_m, down_m, *(() if yaw_deg is None else (yaw_deg,))):
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise derr.InvalidArgument(
                    f"position target ({north_m}, {east_m}, {down_m}) is not finite",
                    call="set_position_target_ned()",
                    args=(north_m, east_m, down_m),
                )
        point = [float(north_m), float(east_m), float(down_m)]
        result = self._command("target", position_ned_m=point, yaw_deg=yaw_deg)
        return tuple(result["position_ned_m"])  # type: ignore[return-value]

    def cancel(self) -> None:
        """End the action in flight (its call raises Cancelled); the vehicle keeps its last setpoint."""
        self._command("cancel")

    def hold_here(self) -> VehicleState:
        """Cancel what is in flight and hold where the vehicle is now."""
        return vehicle_state(self._command("hold_here")["state"])

    def set_mode(self, name: str, timeout_s: float = 5.0) -> VehicleState:
        """Switch flight mode by name (guided, loiter, land, rtl, OFFBOARD, …)."""
        return self._state_of(self._action_call("mode", timeout_s, mode=name, action_timeout_s=timeout_s))

    def arm(self, timeout_s: float = 10.0) -> VehicleState:
        """Arm the motors."""
        return self._state_of(self._action_call("arm", timeout_s, action_timeout_s=timeout_s))

    def disarm(self, timeout_s: float = 5.0) -> VehicleState:
        """Disarm (refused in flight)."""
        return self._state_of(self._action_call("disarm", timeout_s, action_timeout_s=timeout_s))

    def takeoff(self, alt_m: float, timeout_s: float = 60.0) -> VehicleState:
        """Climb to alt_m above home."""
        return self._state_of(
            self._action_call("takeoff", timeout_s, altitude_m=alt_m, action_timeout_s=timeout_s)
        )

    def goto_ned(
        self,
        north_m: float,
        east_m: float,
        down_m: float,
        tolerance_m: float = 0.3,
        timeout_s: float = 90.0,
        yaw_deg: float | None = None,
        speed_m_s: float | None = None,
    ) -> VehicleState:
        """Fly to a local NED point; done when within tolerance_m (Cancelled if cancelled meanwhile).
        With `speed_m_s` the target moves there at that speed."""
        result = self._action_call(
            "goto",
            timeout_s,
            position_ned_m=[north_m, east_m, down_m],
            tolerance_m=tolerance_m,
            action_timeout_s=timeout_s,
            yaw_deg=yaw_deg,
            **({} if speed_m_s is None else {"speed_m_s": speed_m_s}),
        )
        return self._state_of(result)

    def hold(self, duration_s: float = 0.0, tolerance_m: float = 0.5) -> HoldReport:
        """Hold the last go-to point for duration_s within tolerance_m (NotConfirmed if it strays)."""
        r = self._action_call(
            "hold", duration_s + HOLD_SETTLE_S, duration_s=duration_s, tolerance_m=tolerance_m
        )
        return HoldReport(
            point_ned_m=tuple(r["point_ned_m"]),
            max_error_m=r["max_error_m"],
            samples=r["samples"],
            duration_s=r["held_s"],
        )

    def set_yaw(self, yaw_deg: float, timeout_s: float = 30.0) -> VehicleState:
        """Turn to a heading (degrees clockwise from north)."""
        return self._state_of(
            self._action_call("yaw", timeout_s, yaw_deg=yaw_deg, action_timeout_s=timeout_s)
        )

    def land(self, timeout_s: float = 120.0) -> VehicleState:
        """Land where it is; done when disarmed on the ground."""
        return self._state_of(self._action_call("land", timeout_s, action_timeout_s=timeout_s))

    def rtl(self, timeout_s: float = 240.0, wait_landed: bool = True) -> VehicleState:
        """Return to launch (done when landed and disarmed, or when in RTL without wait_landed)."""
        return self._state_of(
            self._action_call("rtl", timeout_s, action_timeout_s=timeout_s, wait_landed=wait_landed)
        )
