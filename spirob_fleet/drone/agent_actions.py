"""The flight actions the drone agent runs on its action thread: request → DroneLink call → result.

Each ended action is reported as strict JSON (what it measured, or its DroneError's type, message,
call and MAV_RESULT), so a RemoteDrone raises the same error type on the mission's side.
"""

from __future__ import annotations

import math
from typing import Any

from spirob_fleet.drone.errors import DroneError
from spirob_fleet.errors import AgentFailure


def json_safe(value: Any) -> Any:
    """A result as strict JSON: a number not known (NaN, infinite) is None, tuples are lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


def action_result(op: str, value: Any) -> dict[str, Any]:
    """What an ended action measured: a hold's report, otherwise the vehicle's position, mode, armed."""
    if op == "hold":
        return {
            "max_error_m": value.max_error_m,
            "samples": value.samples,
            "point_ned_m": list(value.point_ned_m),
            "held_s": value.duration_s,
        }
    return {"position_ned_m": list(value.position_ned_m), "mode": value.mode, "armed": value.armed}


def run_on_link(link: Any, req: Any) -> Any:
    """The blocking DroneLink call a flight request names."""
    op = req.op
    if op == "mode":
        return link.set_mode(req.mode, timeout_s=req.action_timeout_s)
    if op == "arm":
        return link.arm(timeout_s=req.action_timeout_s)
    if op == "disarm":
        return link.disarm(timeout_s=req.action_timeout_s)
    if op == "takeoff":
        return link.takeoff(req.altitude_m, timeout_s=req.action_timeout_s)
    if op == "goto":
        n, e, d = req.position_ned_m
        return link.goto_ned(
            n, e, d, tolerance_m=req.tolerance_m, timeout_s=req.action_timeout_s, yaw_deg=req.yaw_deg,
            speed_m_s=req.speed_m_s,
        )
    if op == "hold":
        return link.hold(req.duration_s, tolerance_m=req.tolerance_m)
    if op == "yaw":
        return link.set_yaw(req.yaw_deg, timeout_s=req.action_timeout_s)
    if op == "land":
        return link.land(timeout_s=req.action_timeout_s)
    if op == "rtl":
        return link.rtl(timeout_s=req.action_timeout_s, wait_landed=req.wait_landed)
    raise AgentFailure(f"no action for op {op!r}")  # ACTION_OPS and this table are one list


def error_fields(exc: DroneError) -> dict[str, Any]:
    return {
        "error": type(exc).__name__,
        "message": exc.message,
        "hint": exc.hint,
        "call": exc.call,
        "mav_result": exc.result,
    }
