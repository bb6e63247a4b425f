"""Bridge the drone's state to Zenoh: pose (ENU), velocity, mode, armed, battery on
`spirob/<fleet>/<drone>/pose`, and link-loss events on `…/event`, so the arm it carries follows it.
"""

from __future__ import annotations

import json
import math
import threading
import time
from typing import Any

from spirob_fleet.drone.frames import attitude_enu_quat, ned_to_enu
from spirob_fleet.drone.state import LinkLost, VehicleState
from spirob_fleet.fleet.codec import JSON_ENCODING
from spirob_fleet.fleet.keys import FleetKeys


def pose_message(state: VehicleState) -> dict[str, Any]:
    """The pose JSON for one state: ENU position and FLU→ENU quaternion, velocity, mode, armed, battery."""
    roll, pitch, yaw = state.attitude_rpy_rad
    return {
        "frame": "enu",
        "position_m": ned_to_enu(state.position_ned_m),
        "quat_wxyz": attitude_enu_quat(roll, pitch, yaw),
        "stamp_s": state.stamp_s,
        "velocity_m_s": ned_to_enu(state.velocity_ned_m_s),
        "mode": state.mode,
        "armed": state.armed,
        "battery_v": None if math.isnan(state.battery_v) else state.battery_v,
        "landed_state": state.landed_state,
        "link_lost": state.link_lost,
    }


class DroneBridge:
    """Publishes a DroneLink's state on Zenoh at `rate_hz` from its own thread; `close()` stops it."""

    def __init__(self, link: Any, session: Any, keys: FleetKeys, drone: str, rate_hz: float = 30.0) -> None:
        if not 0 < rate_hz <= 500:
            raise ValueError(f"rate_hz {rate_hz} must be within (0, 500]")
        self.link = link
        self.keys = keys
        self.drone = drone
        self.period_s = 1.0 / rate_hz
        self._pose_pub = session.declare_publisher(keys.pose(drone), encoding=JSON_ENCODING)
        self._event_pub = session.declare_publisher(keys.event(drone), encoding=JSON_ENCODING)
        self._stop = threading.Event()
        self.published = 0
        link.on_link_lost(self._on_lost)
        link.on_link_regained(self._on_regained)
        self._thread = threading.Thread(target=self._run, name="drone-bridge", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            s = self.link.state()
            if not all(math.isfinite(c) for c in s.position_ned_m):
                continue  # no position yet
            self._pose_pub.put(json.dumps(pose_message(s)))
            self.published += 1

    def _on_lost(self, event: LinkLost) -> None:
        self._event(
            "link_lost",
            f"no heartbeat for {event.heartbeat_age_s:.1f} s; action {event.action.value}",
            event.stamp_s,
            heartbeat_age_s=event.heartbeat_age_s,
            timeout_s=event.timeout_s,
            action=event.action.value,
        )

    def _on_regained(self, state: VehicleState) -> None:
        self._event("link_regained", f"heartbeats back (mode {state.mode})", state.stamp_s,
                    mode=state.mode, armed=state.armed)

    def _event(self, kind: str, message: str, stamp_s: float, **data: Any) -> None:
        """An event in the fleet's event format (the same fields the agents' events have)."""
        if not self._stop.is_set():
            payload = {"device": self.drone, "kind": kind, "message": message, "stamp_s": stamp_s,
                       "wall_s": time.time(), "data": data}
            self._event_pub.put(json.dumps(payload))

    def __enter__(self) -> DroneBridge:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop publishing and undeclare the publishers (the session stays the caller's to close)."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._pose_pub.undeclare()
        self._event_pub.undeclare()
