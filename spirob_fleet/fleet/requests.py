"""The request model of every op an agent serves on `…/cmd`: what a command may contain, bounded.

A request is a JSON object of at most MAX_REQUEST_BYTES, nested at most MAX_DEPTH deep, with an
`op` naming one of the models below. Each model is frozen and forbids unknown fields; numbers are
finite and bounded, booleans are never taken for numbers (`"cable": true` is refused), strings are
capped at MAX_TEXT_BYTES of UTF-8, lists have a maximum length. `parse_request` turns raw bytes into
one of these models or raises `BadRequest` saying what is wrong: it never lets a RecursionError,
an OverflowError or a huge integer through.
"""

from __future__ import annotations

import json
import math
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    StrictInt,
    StrictStr,
    TypeAdapter,
    ValidationError,
    field_validator,
)

from spirob_fleet.cable.models import CableCommand, CableRef, SafeAction
from spirob_fleet.errors import BadRequest

MAX_REQUEST_BYTES = 64 * 1024
"""Largest request accepted (an add_object spec is a few hundred bytes)."""
MAX_DEPTH = 8
"""Deepest nesting of objects and lists in a request (add_object's spec is 3 deep)."""
MAX_TEXT_BYTES = 256
"""Longest string in a request, and longest e-stop reason kept (UTF-8 bytes)."""
MAX_CABLES_PER_COMMAND = 64
"""Most cable commands in one `cables` request (the array gripper has 12 cables)."""
MAX_COORD_M = 1000.0
"""Largest coordinate of a `move` target (m): far outside every workspace, still finite physics."""


def _short(text: str) -> str:
    if len(text.encode("utf-8", errors="surrogatepass")) > MAX_TEXT_BYTES:
        raise ValueError(f"at most {MAX_TEXT_BYTES} bytes of UTF-8")
    return text


def cap_text(text: str, limit: int = MAX_TEXT_BYTES) -> str:
    """`text` cut to at most `limit` UTF-8 bytes (on a character boundary), marked with '…' if cut."""
    raw = text.encode("utf-8", errors="replace")
    if len(raw) <= limit:
        return text
    return raw[: limit - 3].decode("utf-8", errors="ignore") + "…"


ShortText = Annotated[StrictStr, AfterValidator(_short)]
Finite = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Coord = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=-MAX_COORD_M, le=MAX_COORD_M)]
QuatPart = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=-1e3, le=1e3)]
RequestId = Annotated[StrictInt, Field(ge=-(2**63), le=2**63 - 1)] | ShortText | None


class _Request(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    id: RequestId = Field(None, description="echoed in the ack")
    lease: ShortText | None = Field(None, description="the lease token `drive` returned (driving ops)")


class ActivateRequest(_Request):
    """configured/inactive → active."""

    op: Literal["activate"]


class DeactivateRequest(_Request):
    """active → inactive (safe state)."""

    op: Literal["deactivate"]


class ResetRequest(_Request):
    """Clear a fault (a simulation blow-up included) or a latched emergency stop."""

    op: Literal["reset"]


class SafeRequest(_Request):
    """Safe state now: the device's own, or the one named."""

    op: Literal["safe"]
    action: SafeAction | None = None


class CablesRequest(_Request):
    """Set several cables at once (all or none)."""

    op: Literal["cables"]
    commands: list[CableCommand] = Field(min_length=1, max_length=MAX_CABLES_PER_COMMAND)


class KeepaliveRequest(_Request):
    """Feed the watchdog (and renew the lease, when `lease` is given)."""

    op: Literal["keepalive"]


class InfoRequest(_Request):
    """The device's description."""

    op: Literal["info"]


class StateRequest(_Request):
    """The latest state."""

    op: Literal["state"]


class ContactThresholdRequest(_Request):
    """Contact events above a motor current (None: off), for one cable or all."""

    op: Literal["contact_threshold"]
    current_a: Annotated[Finite, Field(gt=0, le=1000.0)] | None = None
    cable: CableRef | None = None


class MoveRequest(_Request):
    """Move a pose mount to a position (and orientation) at a speed."""

    op: Literal["move"]
    position_m: tuple[Coord, Coord, Coord]
    quat_wxyz: tuple[QuatPart, QuatPart, QuatPart, QuatPart] | None = None
    speed_m_s: Annotated[Finite, Field(gt=0, le=100.0)] | None = None


class RecordRequest(_Request):
    """Record into a run folder under the agent's runs folder."""

    op: Literal["record"]
    run_dir: Annotated[StrictStr, Field(min_length=1, max_length=1024)]
    recording_id: Annotated[StrictStr, Field(min_length=1, max_length=128, pattern=r"^[A-Za-z0-9_.:-]+$")]


class RecordStopRequest(_Request):
    """Stop recording (only the recording of that id, when given: `logs pull` never closes a newer one)."""

    op: Literal["record_stop"]
    recording_id: Annotated[StrictStr, Field(min_length=1, max_length=128,
                                             pattern=r"^[A-Za-z0-9_.:-]+$")] | None = None


class AddObjectRequest(_Request):
    """Add an object to a simulated scene (the spec is checked by spirob_fleet.sim.objects)."""

    op: Literal["add_object"]
    spec: dict[StrictStr, Any]


class RemoveObjectRequest(_Request):
    """Take an object out of a simulated scene."""

    op: Literal["remove_object"]
    name: ShortText


class ContactForceRequest(_Request):
    """Total normal contact force between an object and the arm(s)."""

    op: Literal["contact_force"]
    name: ShortText


class ObjectPosesRequest(_Request):
    """World pose of every object."""

    op: Literal["object_poses"]


class BodyPointsRequest(_Request):
    """World positions of the arm's units."""

    op: Literal["body_points"]


class CatchUpRequest(_Request):
    """Drop a lagging simulation's lag."""

    op: Literal["catch_up"]


class DriveRequest(_Request):
    """Take or renew the device's lease for `lease_s` seconds (refused while another holds it)."""

    op: Literal["drive"]
    holder: Annotated[ShortText, Field(min_length=1)]
    lease_s: Annotated[Finite, Field(gt=0, le=60.0)] = 3.0


class ReleaseRequest(_Request):
    """Give the lease back (the `lease` token names it)."""

    op: Literal["release"]


class EstopRequest(_Request):
    """The acknowledged emergency stop (open to every operator, like the fleet-wide put on `…/estop`)."""

    op: Literal["estop"]
    reason: ShortText | None = None


class HomeRequest(_Request):
    """Home the cables by the device file's method (an operator-confirmed one needs confirm_straight)."""

    op: Literal["home"]
    confirm_straight: StrictBool = False
    status_only: StrictBool = False


REQUEST_MODELS: tuple[type[_Request], ...] = (
    ActivateRequest, DeactivateRequest, ResetRequest, SafeRequest, CablesRequest, KeepaliveRequest,
    InfoRequest, StateRequest, ContactThresholdRequest, MoveRequest, RecordRequest, RecordStopRequest,
    AddObjectRequest, RemoveObjectRequest, ContactForceRequest, ObjectPosesRequest, BodyPointsRequest,
    CatchUpRequest, DriveRequest, ReleaseRequest, EstopRequest, HomeRequest,
)
OPS: dict[str, type[_Request]] = {m.model_fields["op"].annotation.__args__[0]: m for m in REQUEST_MODELS}
"""Request model by op name."""
_ADAPTERS: dict[str, TypeAdapter[Any]] = {op: TypeAdapter(m) for op, m in OPS.items()}


def _depth(value: Any, limit: int) -> int:
    """Nesting depth of a decoded JSON value, stopping once it passes `limit`."""
    if isinstance(value, dict):
        children: Any = value.values()
    elif isinstance(value, list):
        children = value
    else:
        return 0
    deepest = 0
    for child in children:
        deepest = max(deepest, 1 + _depth(child, limit))
        if deepest > limit:
            break
    return deepest


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object, refused if it names a key twice (`{"op": "info", "op": "reset"}` would mean
    one thing to this parser and another to the next)."""
    data = dict(pairs)
    if len(data) != len(pairs):
        seen: set[str] = set()
        twice = next(k for k, _ in pairs if k in seen or seen.add(k))
        raise ValueError(f"key {cap_text(twice, 40)!r} given twice")
    return data


def decode_request(raw: bytes) -> dict[str, Any]:
    """The request's JSON object, bounded in size and depth; BadRequest otherwise."""
    if len(raw) > MAX_REQUEST_BYTES:
        raise BadRequest(f"a request is at most {MAX_REQUEST_BYTES} bytes, got {len(raw)}",
                         hint="split it, or send the data another way")
    try:
        data = json.loads(raw, object_pairs_hook=_no_duplicates)
    except RecursionError:
        raise BadRequest(f"request nested deeper than {MAX_DEPTH} levels",
                         hint="flatten the request") from None
    except (ValueError, OverflowError) as exc:
        raise BadRequest(f"a command is a JSON object, got {bytes(raw[:60])!r} ({str(exc)[:120]})",
                         hint='send {"op": "info"} to see the ops') from None
    if not isinstance(data, dict):
        raise BadRequest(f"a command is a JSON object, got {type(data).__name__}",
                         hint='send {"op": "info"} to see the ops')
    if _depth(data, MAX_DEPTH) > MAX_DEPTH:
        raise BadRequest(f"request nested deeper than {MAX_DEPTH} levels", hint="flatten the request")
    return data


def request_op(data: dict[str, Any]) -> str:
    """The op a decoded request names; BadRequest if it names none we know."""
    op = data.get("op")
    if not isinstance(op, str) or op not in OPS:
        shown = repr(cap_text(op, 60)) if isinstance(op, str) else type(op).__name__
        raise BadRequest(f"unknown op {shown}", hint="ops: " + ", ".join(sorted(OPS)))
    return op


def validate_request(op: str, data: dict[str, Any]) -> Any:
    """The op's request model from a decoded request; BadRequest naming every bad field."""
    try:
        return _ADAPTERS[op].validate_python(data)
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(map(str, e['loc'])) or op}: {e['msg']}" for e in exc.errors()[:5]
        )
        raise BadRequest(f"bad {op!r} request: {problems}",
                         hint=f"fields of {op!r}: {', '.join(sorted(OPS[op].model_fields))}") from None


class MountPose(BaseModel):
    """A mount's pose as a carried device takes it from `…/<mount>/pose`: finite, bounded numbers
    (other fields a mount adds, such as the drone's mode and battery, are ignored here)."""

    model_config = ConfigDict(frozen=True, extra="ignore")

    position_m: tuple[Coord, Coord, Coord]
    quat_wxyz: tuple[QuatPart, QuatPart, QuatPart, QuatPart]
    velocity_m_s: tuple[Coord, Coord, Coord] | None = None
    stamp_s: Annotated[float, Strict(), Field(allow_inf_nan=False, ge=-1e9, le=1e12)] | None = None

    @field_validator("velocity_m_s", mode="before")
    @classmethod
    def _unknown_velocity(cls, value: Any) -> Any:
        """A velocity the mount does not know (NaN) is no velocity, not a reason to drop the pose."""
        if isinstance(value, list | tuple) and any(
            isinstance(v, float) and not math.isfinite(v) for v in value
        ):
            return None
        return value

    @classmethod
    def from_payload(cls, raw: bytes) -> MountPose:
        """The pose in a raw payload; ValueError saying what is wrong (a NaN, a short list, not JSON)."""
        try:
            pose = cls.model_validate(decode_request(raw))
        except BadRequest as exc:
            raise ValueError(exc.message) from None
        except ValidationError as exc:
            raise ValueError("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}"
                                       for e in exc.errors()[:3])) from None
        if sum(q * q for q in pose.quat_wxyz) < 1e-12:
            raise ValueError(f"quat_wxyz {pose.quat_wxyz} has no direction")
        return pose
