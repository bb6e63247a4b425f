"""The request model of every op the drone agent serves on `spirob/<fleet>/<drone>/cmd`.

The flight ops (`ACTION_OPS`) start one DroneLink action on the agent's action thread and are
acknowledged at once with its `action_id`; the action's end (done, or the typed DroneError with its
MAV_RESULT) is in the agent's state (`action`). `target` (a non-blocking position setpoint),
`hold_here` and `cancel` act at once. The fleet's own ops (`info`, `state`, `drive`, `release`,
`keepalive`, `estop`, `reset`) have the models of fleet/requests.py. Frozen, extra fields refused,
numbers finite and bounded, as every request of the fleet.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from spirob_fleet.errors import BadRequest
from spirob_fleet.fleet import requests as fleet_rq
from spirob_fleet.fleet.requests import Coord, Finite, RequestId, ShortText

Timeout = Annotated[Finite, Field(gt=0, le=600.0)]
Tolerance = Annotated[Finite, Field(gt=0, le=100.0)]
YawDeg = Annotated[Finite, Field(ge=-720.0, le=720.0)]


class _DroneRequest(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    id: RequestId = Field(None, description="echoed in the ack")
    lease: ShortText | None = Field(None, description="the lease token `drive` returned")


class ModeRequest(_DroneRequest):
    """Switch flight mode by name (guided, loiter, land, rtl, OFFBOARD, …)."""

    op: Literal["mode"]
    mode: Annotated[ShortText, Field(min_length=1)]
    action_timeout_s: Timeout = 5.0


class ArmRequest(_DroneRequest):
    """Arm the motors (in the mode the vehicle is in; the `drone` step switches to guided first)."""

    op: Literal["arm"]
    action_timeout_s: Timeout = 10.0


class DisarmRequest(_DroneRequest):
    """Disarm (refused in flight by the autopilot)."""

    op: Literal["disarm"]
    action_timeout_s: Timeout = 5.0


class TakeoffRequest(_DroneRequest):
    """Climb to `altitude_m` above home."""

    op: Literal["takeoff"]
    altitude_m: Annotated[Finite, Field(ge=0.5, le=120.0)]
    action_timeout_s: Timeout = 60.0


class GotoRequest(_DroneRequest):
    """Fly to a local NED point; done when within `tolerance_m`."""

    op: Literal["goto"]
    position_ned_m: tuple[Coord, Coord, Coord]
    tolerance_m: Tolerance = 0.3
    action_timeout_s: Timeout = 90.0
    yaw_deg: YawDeg | None = None
    speed_m_s: Annotated[Finite, Field(gt=0, le=20.0)] | None = None
    """The target moves to the point at this speed (default: the whole way at once)."""


class HoldRequest(_DroneRequest):
    """Hold the last go-to point (or here) for `duration_s`, within `tolerance_m`."""

    op: Literal["hold"]
    duration_s: Annotated[Finite, Field(ge=0, le=3600.0)] = 0.0
    tolerance_m: Tolerance = 0.5


class YawRequest(_DroneRequest):
    """Turn to a heading (degrees clockwise from north)."""

    op: Literal["yaw"]
    yaw_deg: YawDeg
    action_timeout_s: Timeout = 30.0


class LandRequest(_DroneRequest):
    """Land where it is; done when disarmed on the ground."""

    op: Literal["land"]
    action_timeout_s: Timeout = 120.0


class RtlRequest(_DroneRequest):
    """Return to launch; done when landed and disarmed (or when in RTL, without `wait_landed`)."""

    op: Literal["rtl"]
    action_timeout_s: Timeout = 240.0
    wait_landed: bool = True


class TargetRequest(_DroneRequest):
    """A position setpoint now, without waiting (behaviours poll the state themselves)."""

    op: Literal["target"]
    position_ned_m: tuple[Coord, Coord, Coord]
    yaw_deg: YawDeg | None = None


class HoldHereRequest(_DroneRequest):
    """Cancel the action in flight and hold where the vehicle is (open to every operator)."""

    op: Literal["hold_here"]


class CancelRequest(_DroneRequest):
    """End the action in flight (a go-to stops waiting; the vehicle keeps its last setpoint)."""

    op: Literal["cancel"]


ACTION_MODELS: tuple[type[_DroneRequest], ...] = (
    ModeRequest,
    ArmRequest,
    DisarmRequest,
    TakeoffRequest,
    GotoRequest,
    HoldRequest,
    YawRequest,
    LandRequest,
    RtlRequest,
)
NOW_MODELS: tuple[type[_DroneRequest], ...] = (TargetRequest, HoldHereRequest, CancelRequest)
DRONE_OPS: dict[str, type[_DroneRequest]] = {
    m.model_fields["op"].annotation.__args__[0]: m for m in (*ACTION_MODELS, *NOW_MODELS)
}
"""Drone request model by op name."""
ACTION_OPS = frozenset(m.model_fields["op"].annotation.__args__[0] for m in ACTION_MODELS)
"""Ops that run as an action on the agent's action thread (acknowledged with an `action_id`)."""
FLEET_OPS = ("info", "state", "drive", "release", "keepalive", "estop", "reset")
"""The fleet's common ops the drone agent serves too (their models are fleet/requests.py's)."""
OPEN_OPS = frozenset({"info", "state", "drive", "release", "estop", "hold_here", "cancel"})
"""Ops that need no lease: reading, taking the lease, and stopping the drone (any operator may)."""
_ADAPTERS: dict[str, TypeAdapter[Any]] = {op: TypeAdapter(m) for op, m in DRONE_OPS.items()}


def parse_drone_request(raw: bytes) -> Any:
    """The request model of one raw drone command; BadRequest saying what is wrong."""
    data = fleet_rq.decode_request(raw)
    op = data.get("op")
    if op in FLEET_OPS:
        return fleet_rq.validate_request(op, data)
    if not isinstance(op, str) or op not in DRONE_OPS:
        shown = repr(fleet_rq.cap_text(op, 60)) if isinstance(op, str) else type(op).__name__
        raise BadRequest(
            f"unknown drone op {shown}", hint="ops: " + ", ".join(sorted((*DRONE_OPS, *FLEET_OPS)))
        )
    try:
        return _ADAPTERS[op].validate_python(data)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or op}: {e['msg']}" for e in exc.errors()[:5])
        raise BadRequest(
            f"bad {op!r} request: {problems}",
            hint=f"fields of {op!r}: {', '.join(sorted(DRONE_OPS[op].model_fields))}",
        ) from None
