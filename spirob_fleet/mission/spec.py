"""Mission files as typed models: `MissionSpec` and its steps.

A mission is a list of steps. Every step has an optional `name`, a `timeout_s`, `retries` and an
`on_failure` (abort the mission, skip the step, or run a recovery sequence first). Steps are told apart
by `type`. Quantities take a plain number in the unit of the field's name or a string with a unit
("2 cm/s"). Strings `${var}` inside a `repeat` are replaced by the current item.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from spirob_fleet.cable.models import CableMode, SafeAction
from spirob_fleet.mission.quantities import Angle, Current, Duration, Force, Length, Speed, parse_quantity
from spirob_fleet.yamlio import load_yaml_model

DEVICE = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$|^\$\{[a-z_]+\}$")]
STEP_DEVICE_FIELDS = ("device", "gripper", "mount")
"""The fields by which a step names one device it drives (`devices` names several)."""


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Recovery(_Frozen):
    """Run `recover` when the step fails, then `then` (abort the mission or skip the step)."""

    recover: list[Step]
    then: Literal["abort", "skip"] = "abort"


class StepBase(_Frozen):
    """Fields every step has."""

    name: str | None = None
    timeout_s: Duration | None = Field(None, gt=0)
    retries: int = Field(0, ge=0, le=100)
    on_failure: Literal["abort", "skip"] | Recovery = "abort"

    def label(self) -> str:
        """The step's name, or its type."""
        return self.name or getattr(self, "type", "step")


# --- device steps ---------------------------------------------------------------------------------
class CableSetting(_Frozen):
    """One cable's mode and setpoint; the setpoint's unit follows the mode (m, m/s or N)."""

    cable: str | int
    mode: CableMode
    setpoint: float | str = 0.0

    @model_validator(mode="after")
    def _setpoint_unit(self) -> CableSetting:
        unit = {CableMode.POSITION: "m", CableMode.SPEED: "m/s", CableMode.FORCE: "N"}.get(self.mode)
        if unit is not None:
            object.__setattr__(self, "setpoint", parse_quantity(self.setpoint, unit))
        return self


class CablesStep(StepBase):
    """Set cable modes and setpoints on a device; optionally hold for a while."""

    type: Literal["cables"] = "cables"
    device: DEVICE
    set: list[CableSetting] = Field(min_length=1)
    hold_s: Duration = Field(0.0, ge=0, description="then hold this long on the device's clock")
    sync: bool = Field(True, description="a simulation slower than real time first catches up with "
                                         "the moment the step starts (false: send at once, to the "
                                         "simulation's present)")


class Condition(_Frozen):
    """A condition on one telemetry field of one cable: `above` and/or `below` a value."""

    device: DEVICE
    cable: str | int = 0
    field: Literal["length_m", "speed_m_s", "tension_n", "motor_current_a"]
    above: float | None = None
    below: float | None = None

    @model_validator(mode="after")
    def _bound(self) -> Condition:
        if self.above is None and self.below is None:
            raise ValueError("a condition needs `above` or `below`")
        return self


class WaitStep(StepBase):
    """Wait a time, or until a telemetry condition holds."""

    type: Literal["wait"] = "wait"
    duration_s: Duration | None = Field(None, ge=0)
    until: Condition | None = None

    @model_validator(mode="after")
    def _one(self) -> WaitStep:
        if (self.duration_s is None) == (self.until is None):
            raise ValueError("a wait step takes exactly one of `duration_s` or `until`")
        if self.until is not None and self.timeout_s is None:
            raise ValueError("a wait `until` needs a `timeout_s`")
        return self


class ActivateStep(StepBase):
    """Activate devices (they then accept commands)."""

    type: Literal["activate"] = "activate"
    devices: list[DEVICE] = Field(min_length=1)


class SafeStep(StepBase):
    """Put devices in their safe state (or the one given)."""

    type: Literal["safe"] = "safe"
    devices: list[DEVICE] = Field(min_length=1)
    action: SafeAction | None = None


class MoveMountStep(StepBase):
    """Move a rigid-arm mount to a pose and wait until it is there."""

    type: Literal["move_mount"] = "move_mount"
    device: DEVICE
    position_m: tuple[Length, Length, Length]
    speed_m_s: Speed | None = Field(None, gt=0)


class SceneStep(StepBase):
    """Add or remove objects in a device's simulation (ignored on hardware)."""

    type: Literal["scene"] = "scene"
    device: DEVICE
    add: list[dict[str, Any]] = []
    remove: list[str] = []

    @model_validator(mode="after")
    def _objects(self) -> SceneStep:
        check_objects(self.add, "add")
        return self


class DroneStep(StepBase):
    """One drone action over MAVLink, confirmed by the autopilot and by telemetry."""

    type: Literal["drone"] = "drone"
    device: DEVICE = "drone"
    action: Literal["arm", "mode", "takeoff", "goto", "hold", "yaw", "land", "rtl", "disarm"]
    mode: str | None = Field(None, description="mode: the flight mode by name (`guided` is ArduPilot GUIDED "
                                               "and PX4 OFFBOARD; `loiter`, `land`, `rtl`, …)")
    altitude_m: Length | None = Field(None, gt=0)
    position_ned_m: tuple[Length, Length, Length] | None = None
    waypoint: str | None = Field(None, description="goto: a name from the mission's `waypoints` (or `${var}` "
                                                   "in a repeat over their names), not position_ned_m")
    tolerance_m: Length = Field(0.5, gt=0)
    speed_m_s: Speed | None = Field(None, gt=0, le=20.0, description="goto: the target moves to the point "
                                                                     "at this speed (default: all at once)")
    duration_s: Duration | None = Field(None, ge=0)
    yaw_rad: Angle | None = None

    @model_validator(mode="after")
    def _arguments(self) -> DroneStep:
        if self.action == "goto":
            if (self.position_ned_m is None) == (self.waypoint is None):
                raise ValueError("drone action 'goto' needs one of `position_ned_m` or `waypoint`")
        elif self.waypoint is not None:
            raise ValueError(f"`waypoint` is for a goto, not for drone action {self.action!r}")
        if self.speed_m_s is not None and self.action != "goto":
            raise ValueError(f"`speed_m_s` is for a goto, not for drone action {self.action!r}")
        needs = {"takeoff": "altitude_m", "yaw": "yaw_rad", "mode": "mode"}.get(self.action)
        if needs and getattr(self, needs) is None:
            raise ValueError(f"drone action {self.action!r} needs `{needs}`")
        return self


class CheckLiftedStep(StepBase):
    """After a climb: the object a grasp found held rose with the arm (judged in its simulation)."""

    type: Literal["check_lifted"] = "check_lifted"
    device: DEVICE
    object: str


class CheckPlacedStep(StepBase):
    """After a put-down and release: the object stands where it was put (judged in its simulation)."""

    type: Literal["check_placed"] = "check_placed"
    device: DEVICE
    object: str
    max_tilt_deg: float = Field(15.0, gt=0, le=90.0, description="fail when it leans more than this (deg)")


# --- strategies (the paper's Figures 3, 5 and 6) ------------------------------------------------------
class Target(_Frozen):
    """Where the object is: a scene object by name, a position, or polar (p, α) in the arm's plane."""

    object: str | None = None
    position_m: tuple[Length, Length, Length] | None = None
    p_m: Length | None = None
    alpha_rad: Angle | None = None

    @model_validator(mode="after")
    def _one(self) -> Target:
        given = [self.object is not None, self.position_m is not None, self.p_m is not None]
        if sum(given) != 1 or (self.p_m is None) != (self.alpha_rad is None):
            raise ValueError("a target is one of: `object`, `position_m`, or `p_m` with `alpha_rad`")
        return self


class OctopusGraspStep(StepBase):
    """Packing → Reaching (F1⁰ = −c1·p + c2·α + c0 on the holding cable) → contact by motor current →
    Wrapping (holding torque ramped to zero) → Grasping (pull) → transfer toward the base."""

    type: Literal["octopus_grasp"] = "octopus_grasp"
    device: DEVICE
    target: Target
    hold_cable: str | int = 0
    reach_cable: str | int = 1
    pack_tension_n: Force | None = Field(None, gt=0)
    pack_time_s: Duration = Field(1.5, gt=0)
    reach_speed_m_s: Speed | None = Field(None, gt=0)
    c0: float | None = None
    c1: float | None = None
    c2: float | None = None
    object_size_m: Length | None = Field(
        None, gt=0, description="the object's approximate size (a camera's); read by a map F1⁰ rule"
    )
    contact_current_a: Current | None = Field(None, gt=0, description="default: the device's calibration")
    wrap_time_s: Duration = Field(1.5, gt=0)
    wrap_speed_m_s: Speed | None = Field(
        None, gt=0, description="wrap with the reaching cable pulled at this speed; default: held at its "
        "tension at contact (the paper's)"
    )
    grasp_tension_n: Force | None = Field(None, gt=0)
    transfer_length_m: Length = Field(0.0, ge=0)
    max_reach_length_m: Length | None = Field(None, gt=0)
    attempts: int = Field(
        2, ge=1, le=5, description="grasps tried with a map F1⁰ rule: after one the cables say missed, the "
        "arm packs and reaches again with the next F1⁰ the map says grasped there (timeout_s covers them all)"
    )


class SweepGraspStep(StepBase):
    """An object resting free beside the 2-cable arm: the straight arm curled tip first at constant
    speed sweeps it into the curl against its base (strategies/sweep.py); the calibrated empty grasp
    tells a grasp from a sweep of nothing."""

    type: Literal["sweep_grasp"] = "sweep_grasp"
    device: DEVICE
    target: Target
    hold_cable: str | int = 0
    reach_cable: str | int = 1


class CalibrateContactStep(StepBase):
    """Reach repeatedly with nothing to touch; the contact threshold is margin × the largest current."""

    type: Literal["calibrate_contact"] = "calibrate_contact"
    device: DEVICE
    runs: int = Field(3, ge=1, le=50)
    margin: float = Field(1.25, gt=1.0)
    target: Target = Target(p_m=0.2, alpha_rad=0.5)
    f1_range_n: tuple[Force, Force] | None = None
    """The lowest and highest F1⁰ the runs hold (spread evenly); None: those the device's F1⁰ rule
    can choose (its map's, else the target's F1⁰ ± 4 N)."""
    f1_values_n: list[Force] | None = Field(None, min_length=1)
    """The F1⁰ the runs hold, each at least once (the grasps' own: between two of them the no-contact
    current is not the interpolation of theirs); instead of f1_range_n. None: the map's, if any."""
    hold_cable: str | int = 0
    reach_cable: str | int = 1

    @model_validator(mode="after")
    def _range_in_order(self) -> CalibrateContactStep:
        if self.f1_range_n is not None and not 0 < self.f1_range_n[0] <= self.f1_range_n[1]:
            raise ValueError(f"f1_range_n {list(self.f1_range_n)}: give [low, high] with 0 < low <= high")
        if self.f1_range_n is not None and self.f1_values_n is not None:
            raise ValueError("give f1_range_n (spread evenly) or f1_values_n (these F1⁰), not both")
        if self.f1_values_n is not None and min(self.f1_values_n) <= 0:
            raise ValueError(f"f1_values_n {self.f1_values_n}: every F1⁰ must be above 0 N")
        return self


class WhipCurlStep(StepBase):
    """3-cable arm: a sawtooth on one cable whips the arm out, an open-loop curl of the others grasps."""

    type: Literal["whip_curl"] = "whip_curl"
    device: DEVICE
    whip_cable: str | int = 0
    curl_cables: list[str | int] = [1, 2]
    whip_pull_m: Length = Field(0.08, gt=0)
    whip_time_s: Duration = Field(0.35, gt=0)
    curl_tension_n: Force = Field(30.0, gt=0)
    curl_time_s: Duration = Field(1.0, gt=0)
    target: Target | None = None


class WhipGraspStep(StepBase):
    """Drone + 3-cable arm, closed loop: hover points computed from the target's position, whip, curl
    tightened on contact (sensed on the curl cables), a miss told from the cables, the next attempt
    planned from what was seen (no contact: a step toward the target; a touch that slipped: back)."""

    type: Literal["whip_grasp"] = "whip_grasp"
    device: DEVICE
    drone: DEVICE = "drone"
    target: Target
    target_error_m: Length = Field(0.02, ge=0, description="1σ error of the target's position source (scene: "
                                                             "0; a camera: its error); sizes the sweep")
    standoff_m: Length = Field(0.14, gt=0, description="hover this far before the target along the "
                                                             "whip (north at yaw 0)")
    above_m: Length = Field(1.06, gt=0, description="the arm's mount this high above the target's position")
    min_standoff_m: Length = Field(0.12, gt=0, description="closer, the hanging arm would touch the target")
    step_m: Length = Field(0.02, gt=0, description="the re-plan's step")
    clear_m: Length = Field(0.35, gt=0, description="rise this much above the hover point between attempts")
    attempts: int = Field(6, ge=1, le=50)
    tolerance_m: Length = Field(0.03, gt=0, description="the drone within this of the hover point to whip")
    settle_s: Duration = Field(1.5, ge=0, description="the arm hangs limp this long (device time) "
                                                              "before a whip")
    whip_cable: str | int = 0
    curl_cables: list[str | int] = [1, 2]
    whip_pull_m: Length = Field(0.08, gt=0)
    whip_time_s: Duration = Field(0.35, gt=0)
    release_s: Duration = Field(0.35, gt=0, description="from the whip's release to the throw (device time)")
    throw_tension_n: Force = Field(30.0, gt=0, description="the curl that throws the arm round the target")
    grip_tension_n: Force = Field(55.0, gt=0, description="the curl on contact, held through the climb")
    curl_time_s: Duration = Field(1.0, gt=0, description="the throw's longest time without contact")
    wrap_s: Duration = Field(0.6, gt=0, description="device time the throw's pull goes on after contact")
    grip_s: Duration = Field(1.0, gt=0, description="device time the grip pulls before the verdict")
    pack_fraction: float = Field(0.75, gt=0, lt=1, description="missed when the curl packs tighter than "
                                                               "this fraction of an empty curl")
    empty_curl_length_m: Length | None = Field(None, lt=0, description="default: measured by one whip in "
                                                                       "the clear before the first attempt")


class SetDownStep(StepBase):
    """Drone + arm: lower what the arm holds until its cables feel the surface take the weight, then
    hold there. The load cables (locked round the load after a grasp) pull less once it rests on
    something; the descent stops when their mean tension (over 0.5 s of readings) has fallen
    `unload_fraction` below what it was in the air. Measured (issue #14): a 0.5 kg barrel held at
    30 N, the tension fell to 24.6 N within 1 cm of touching down. A fixed put-down height left it
    0.1–0.27 m in the air, and the release dropped it over."""

    type: Literal["set_down"] = "set_down"
    device: DEVICE
    drone: DEVICE = "drone"
    load_cables: list[str | int] = Field(default_factory=lambda: [1, 2], min_length=1,
                                         description="the cables that carry the load (the curl cables)")
    speed_m_s: Speed = Field(0.05, gt=0, le=0.5, description="the descent's speed")
    max_descent_m: Length = Field(0.6, gt=0, description="fail when nothing took the load this far down")
    max_unconfirmed_m: Length = Field(0.05, gt=0, le=0.2, description="descend at most this far below "
                                      "the target the drone had when the newest reading was taken (a "
                                      "simulation slower than real time reads late: the drone waits)")
    unload_fraction: float = Field(0.15, gt=0, lt=1, description="set down: the load cables' mean tension "
                                                                   "fell this fraction below the carry's")
    baseline_s: Duration = Field(1.0, gt=0, description="device time the carry's tension is measured")
    back_off_m: Length = Field(0.0, ge=0, le=0.2, description="hold this far above where the load "
                                                              "cables felt the surface (felt late)")


class ArrayPickStep(StepBase):
    """Array gripper on a rigid arm (Figure 6B): approach open, descend, curl round the object, lift, check
    the hold, carry sideways, hover, release. Heights are of the mount's flange above the object's position.
    The pick is strict: it succeeds only if the object rose `hold_rise_fraction` of the mount's lift,
    followed the mount through the carry and the hover (drifting at most `hold_drift_m` from where it sat
    in the gripper), and dropped when released; the result names the phase where it was lost."""

    type: Literal["array_pick"] = "array_pick"
    gripper: DEVICE
    mount: DEVICE
    object: str
    approach_height_m: Length = Field(0.30, gt=0)
    grasp_height_m: Length = Field(0.12, gt=0)
    lift_height_m: Length = Field(0.35, gt=0)
    max_lift_m: Length = Field(0.15, gt=0, description="the lift rises at most this far above grasp height")
    carry_to_m: tuple[Length, Length, Length] | None = Field(
        None, description="where the carry goes (world m); default: carry_offset_m sideways from the lift")
    carry_offset_m: tuple[Length, Length] = Field(
        (0.0, 0.3), description="the carry's sideways move (x, y m) from the lift's top, unless carry_to_m")
    hover_s: Duration = Field(2.0, ge=0, description="the gripper stands still this long after the carry")
    hold_drift_m: Length = Field(0.03, gt=0, description="lost: the object moved this far from where it sat "
                                                         "in the gripper after the lift (carry, hover)")
    open_tension_n: Force = Field(10.0, gt=0, description="opening group's pull during approach and descent")
    curl_pull_m: Length = Field(0.03, gt=0, le=0.15,
                                description="the grasping cable is pulled in to this far from its zero …")
    curl_tension_n: Force = Field(45.0, gt=0, description="… unless its tension reaches this; at the cap, "
                                  "or once the ramp is done, the cable pulls with this tension")
    curl_ramp_s: Duration = Field(1.0, gt=0, description="the grasping cable's setpoint ramps over this time")
    curl_time_s: Duration = Field(1.5, gt=0, description="time the curl is given before the lift (with ramp)")
    hold_grasp: Literal["tension", "length"] = Field(
        "tension", description="from the lift on, the grasping cable keeps pulling with curl_tension_n, or "
                               "keeps the length the curl left (the motor holds position)")
    lift_speed_m_s: Speed = Field(0.1, gt=0, description="mount speed while lifting (≤ mount_speed_m_s)")
    hold_rise_fraction: float = Field(0.9, gt=0, le=1.0,
                                      description="held: the object rose this fraction of the mount's lift …")
    hold_min_tension_n: Force = Field(2.0, ge=0, description="… and the grasping cable carries this tension")
    release_tension_n: Force = Field(20.0, gt=0)
    release_drop_fraction: float = Field(0.5, gt=0, le=1.0, description="released: the object fell this "
                                         "fraction of its height above where it was picked")
    release_s: Duration = Field(1.5, gt=0, description="time the open is given to let the object go")
    mount_speed_m_s: Speed = Field(0.25, gt=0)
    settle_s: Duration = Field(1.0, ge=0)

    @model_validator(mode="after")
    def _curl_covers_ramp(self) -> ArrayPickStep:
        if self.curl_time_s < self.curl_ramp_s:
            raise ValueError(f"curl_time_s ({self.curl_time_s} s) is shorter than curl_ramp_s "
                             f"({self.curl_ramp_s} s): the lift would start before the curl is pulled in")
        return self


# --- composition --------------------------------------------------------------------------------
class SequenceStep(StepBase):
    """Run steps one after another."""

    type: Literal["sequence"] = "sequence"
    steps: list[Step] = Field(min_length=1)


class ParallelStep(StepBase):
    """Run steps at the same time; succeeds when all do, fails as soon as one fails."""

    type: Literal["parallel"] = "parallel"
    steps: list[Step] = Field(min_length=1)


class RepeatStep(StepBase):
    """Run steps `count` times, or once per item of `over` (as `${var}` in the steps); with
    `until: success`, only until a cycle succeeds."""

    type: Literal["repeat"] = "repeat"
    count: int | None = Field(None, ge=1, le=100000)
    over: list[str] | None = None
    var: str = Field("item", pattern=r"^[a-z_]+$")
    times_each: int = Field(1, ge=1, le=1000, description="with `over`: cycles per item")
    until: Literal["all", "success"] = Field(
        "all", description="all: run every cycle, a failed one fails the repeat (unless it is skipped); "
                           "success: stop at the first cycle that succeeds, a failed one moves on to the "
                           "next (e.g. the next hover point), the repeat fails when none succeeded")
    steps: list[Step] = Field(min_length=1)

    @model_validator(mode="after")
    def _one(self) -> RepeatStep:
        if (self.count is None) == (self.over is None):
            raise ValueError("a repeat takes exactly one of `count` or `over`")
        return self


Step = Annotated[
    CablesStep
    | WaitStep
    | ActivateStep
    | SafeStep
    | MoveMountStep
    | SceneStep
    | DroneStep
    | CheckLiftedStep
    | CheckPlacedStep
    | OctopusGraspStep
    | SweepGraspStep
    | CalibrateContactStep
    | WhipCurlStep
    | WhipGraspStep
    | SetDownStep
    | ArrayPickStep
    | SequenceStep
    | ParallelStep
    | RepeatStep,
    Field(discriminator="type"),
]

for _model in (Recovery, SequenceStep, ParallelStep, RepeatStep):
    _model.model_rebuild()


DroneSafe = Literal["hold", "land", "rtl"]
"""A drone's safe action: hold where it is (guided position hold, else loiter), land there, or RTL."""


class ObjectWaypoint(_Frozen):
    """A waypoint `offset_ned_m` from where an object is when the go-to starts (its position from the
    device's scene, or a perception source), e.g. a hover point beside a barrel that a missed whip pushed."""

    device: DEVICE
    object: str
    offset_ned_m: tuple[Length, Length, Length]


class MissionSpec(_Frozen):
    """A mission file."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    description: str = ""
    fleet: str = Field("default", pattern=r"^[a-z][a-z0-9_]*$")
    scene: dict[str, list[dict[str, Any]]] = Field(
        default_factory=dict, description="device → objects placed in its simulation (ignored on hardware)"
    )
    waypoints: dict[str, tuple[Length, Length, Length] | ObjectWaypoint] = Field(
        default_factory=dict, description="named local-NED positions (north, east, down; m) that drone "
                                          "go-tos name: fixed, or offset from a scene object"
    )
    on_abort: DroneSafe = Field("hold", description="what the mission's drones do when it is aborted "
                                                    "(every in-flight go-to is cancelled first)")
    on_failure: DroneSafe = Field("hold", description="what the mission's drones do when it fails or a "
                                                      "step times out")
    steps: list[Step] = Field(min_length=1)

    @model_validator(mode="after")
    def _scene_objects(self) -> MissionSpec:
        for device, objects in self.scene.items():
            check_objects(objects, f"scene.{device}")
        return self

    @model_validator(mode="after")
    def _known_waypoints(self) -> MissionSpec:
        known = ", ".join(sorted(self.waypoints)) or "none"
        for step in _every_step(self.steps):
            name = getattr(step, "waypoint", None)
            if isinstance(name, str) and "${" not in name and name not in self.waypoints:
                raise ValueError(f"step {step.label()!r}: waypoint {name!r} is not in the mission's "
                                 f"`waypoints` (known: {known})")
        return self

    def devices(self) -> list[str]:
        """Every device the mission names (in its steps and its scene)."""
        found: set[str] = set(self.scene)
        for step in _every_step(self.steps):
            for field in STEP_DEVICE_FIELDS:
                value = getattr(step, field, None)
                if isinstance(value, str) and not value.startswith("${"):
                    found.add(value)
            for value in getattr(step, "devices", None) or []:
                found.add(value)
            until = step.until if isinstance(step, WaitStep) else None
            if until is not None and not until.device.startswith("${"):  # a `${var}` is filled in later
                found.add(until.device)
        return sorted(found)


def check_objects(objects: list[dict[str, Any]], where: str) -> None:
    """ValueError for the first object spec the simulation would refuse (unknown kind, NaN position,
    negative size …); specs with a `${var}` are checked when the repeat fills them in."""
    from spirob_fleet.errors import SceneError
    from spirob_fleet.sim.objects import parse_object

    for i, obj in enumerate(objects):
        if "${" in json.dumps(obj, default=str):
            continue
        try:
            parse_object(obj)
        except SceneError as exc:
            hint = f" ({exc.hint})" if exc.hint else ""
            raise ValueError(f"{where}[{i}]: {exc.message}{hint}") from None


def every_step(steps: list[Any]) -> Iterator[Any]:
    """Each step and, depth first, the steps inside it (a composite's and a recovery's)."""
    return _every_step(steps)


def _every_step(steps: list[Any]) -> Iterator[Any]:
    """Each step and, depth first, the steps inside it (a composite's and a recovery's)."""
    for step in steps:
        yield step
        yield from _every_step(getattr(step, "steps", None) or [])
        if isinstance(step.on_failure, Recovery):
            yield from _every_step(step.on_failure.recover)


def load_mission(path: str | Path) -> MissionSpec:
    """Read and validate a mission file; errors name the file, line and field."""
    return load_yaml_model(path, MissionSpec, what="mission file")


def mission_json_schema() -> dict[str, Any]:
    """The JSON Schema of mission files (for editors' completion)."""
    schema = MissionSpec.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "spirob-fleet mission"
    return schema


def write_json_schema(path: str | Path) -> Path:
    """Write the mission JSON Schema to `path`."""
    path = Path(path)
    path.write_text(json.dumps(mission_json_schema(), indent=2) + "\n")
    return path
