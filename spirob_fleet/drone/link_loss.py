"""Link-loss handling of DroneLink: detect a silent vehicle, tell the mission engine, apply the action."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from spirob_fleet.drone.config import LinkLossAction
from spirob_fleet.drone.modes import Autopilot, mode_request
from spirob_fleet.drone.state import LinkLost, VehicleState

if TYPE_CHECKING:
    from collections.abc import Callable

MAV_CMD_NAV_LAND, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_DO_SET_MODE = 21, 20, 176


class LinkLossHandling:
    """Mixed into DroneLink (uses its lock, state, options, callbacks and `_safe_send`)."""

    _lock: Any
    _changed: Any
    _state: VehicleState
    _last_hb_s: float | None
    _lost_cbs: list
    _regained_cbs: list
    options: Any
    target_system: int
    target_component: int
    clock: Callable[[], float]
    log: Callable[[str], None]
    state: Callable[[], VehicleState]
    set_setpoint: Callable[..., None]
    _safe_send: Callable[..., None]

    def _watch_link(self, now: float) -> None:
        """Declare the link lost once the heartbeat is older than the timeout: the action is sent and the
        callbacks run first, then waiting calls see `link_lost` and raise LinkLostError."""
        timeout = self.options.link_loss.timeout_s
        with self._lock:
            if self._last_hb_s is None or self._state.link_lost or now - self._last_hb_s <= timeout:
                return
            age = now - self._last_hb_s
            lost_state = replace(self.state(), link_lost=True)
        event = LinkLost(
            heartbeat_age_s=age,
            timeout_s=timeout,
            action=self.options.link_loss.action,
            stamp_s=now,
            last_state=lost_state,
        )
        self.log(f"link lost: no heartbeat for {age:.2f} s; action {event.action.value}")
        self._apply_link_loss_action()
        for cb in list(self._lost_cbs):
            try:
                cb(event)
            except Exception as exc:  # a failing callback must not stop the heartbeat thread
                self.log(f"on_link_lost callback failed: {exc!r}")
        with self._changed:
            if self._last_hb_s is not None and self.clock() - self._last_hb_s > timeout:
                self._state = replace(self._state, link_lost=True)
                self._changed.notify_all()
                return
        self._regained(self.state())  # the heartbeat came back while the callbacks ran

    def _apply_link_loss_action(self) -> None:
        action = self.options.link_loss.action
        p = (0.0,) * 7
        if action is LinkLossAction.LAND:
            self._safe_send(
                "command_long_send",
                self.target_system,
                self.target_component,
                MAV_CMD_NAV_LAND,
                0,
                *p,
            )
        elif action is LinkLossAction.RTL:
            self._safe_send(
                "command_long_send",
                self.target_system,
                self.target_component,
                MAV_CMD_NAV_RETURN_TO_LAUNCH,
                0,
                *p,
            )
        elif action is LinkLossAction.HOLD:
            s = self._state
            if s.mode == "guided" and all(math.isfinite(c) for c in s.position_ned_m):
                self.set_setpoint(0x0DF8, (*s.position_ned_m, 0.0))
            else:
                self.set_mode_nowait("loiter")

    def set_mode_nowait(self, name: str) -> None:
        """Send the mode change without waiting for its ack (used when the link is failing)."""
        req = mode_request(Autopilot(self._state.autopilot), name)
        if req is not None:
            self._safe_send(
                "command_long_send",
                self.target_system,
                self.target_component,
                MAV_CMD_DO_SET_MODE,
                0,
                req.base_mode,
                req.custom_mode,
                req.custom_sub_mode,
                0,
                0,
                0,
                0,
            )

    def _regained(self, state: VehicleState) -> None:
        self.log("link regained")
        action = self.options.link_loss.action
        wanted = {LinkLossAction.LAND: "land", LinkLossAction.RTL: "rtl"}.get(action)
        if wanted and state.armed and state.mode != wanted:
            self._apply_link_loss_action()  # the vehicle may never have heard it
        for cb in list(self._regained_cbs):
            try:
                cb(state)
            except Exception as exc:
                self.log(f"on_link_regained callback failed: {exc!r}")
