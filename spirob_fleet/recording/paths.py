"""Every rerun entity path and timeline name of spirob-fleet, built (and parsed back) here only.

Layout of one run (all processes share one recording id, each writes its own .rrd):

    /devices/<dev>/telemetry/<field>        Scalars, one instance per cable (in GroupInfo order, named
                                            by a static SeriesLines), on both timelines; see CABLE_FIELDS
    /devices/<dev>                          static: kind, cables (comma-separated), read_only
    /devices/<dev>/events                   TextLog + kind/data_json (contact, limit, fault, lifecycle…)
    /devices/<dev>/body                     LineStrips3D centre line + Boxes3D units (m)
    /devices/<dev>/pose, …/trajectory       pose mounts: Transform3D, Points3D on both timelines
    /mission/log                            TextLog of the mission engine
    /mission/steps/<step>                   TextLog + event/step_kind/outcome/devices_json/measured_json
    /mission/step_index                     Scalars: index of the running step (a timeline of steps)
    /mission/steps/<step>/measured/<name>   Scalars: values a step measured
    /mission/scene/<object>                 Boxes3D / Ellipsoids3D / Capsules3D (static)
    /drone/<name>/pose                      Transform3D (translation m, quaternion xyzw)
    /drone/<name>/trajectory                Points3D, one per pose sample
    /drone/<name>/attitude/<roll|pitch|yaw>_deg, /drone/<name>/armed   Scalars
    /drone/<name>/events                    TextLog + kind/data_json (mode and arming changes)

Telemetry is one entity per field with one scalar per cable (not one entity per cable): the two
time columns are then stored once per field rather than once per cable, and a flush makes a third
of the send_columns calls (each costs about 0.3 ms of CPU in rerun 0.41, whatever its size).
"""

from __future__ import annotations

import re

from spirob_fleet.recording.errors import RecordingError

DEVICE_TIMELINE = "device_time"
"""Duration timeline: the device's own clock (GroupState.stamp_s), in seconds."""
WALL_TIMELINE = "wall_time"
"""Timestamp timeline: wall-clock time (seconds since the epoch) of the writing process."""

CABLE_FIELDS: tuple[str, ...] = (
    "length_m", "speed_m_s", "tension_n", "motor_current_a", "motor_temp_c", "setpoint",
)
"""Per-cable series the DeviceRecorder writes (setpoint is in the unit of the cable's mode)."""

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
_TELEMETRY = re.compile(r"^/devices/([^/]+)/telemetry/([^/]+)$")


def check_name(name: str, what: str = "name") -> str:
    """Return `name` if it is usable as one entity-path part; raise RecordingError otherwise."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise RecordingError(
            f"{what} {name!r} cannot be part of a rerun entity path",
            hint="use letters, digits, '_', '-' or '.', starting with a letter or digit",
        )
    return name


def device_root(device: str) -> str:
    """/devices/<dev>."""
    return f"/devices/{check_name(device, 'device')}"


def telemetry(device: str, field: str) -> str:
    """/devices/<dev>/telemetry/<field> for one field of CABLE_FIELDS (one scalar per cable)."""
    if field not in CABLE_FIELDS:
        raise RecordingError(f"unknown cable field {field!r}", hint=f"fields: {', '.join(CABLE_FIELDS)}")
    return f"{device_root(device)}/telemetry/{field}"


def parse_telemetry(path: str) -> tuple[str, str] | None:
    """(device, field) of a telemetry path, or None for any other path."""
    m = _TELEMETRY.match(path)
    return (m.group(1), m.group(2)) if m else None


def device_events(device: str) -> str:
    """/devices/<dev>/events."""
    return f"{device_root(device)}/events"


def device_body(device: str) -> str:
    """/devices/<dev>/body."""
    return f"{device_root(device)}/body"


def device_pose(device: str) -> str:
    """/devices/<dev>/pose (pose mounts: Transform3D)."""
    return f"{device_root(device)}/pose"


def device_trajectory(device: str) -> str:
    """/devices/<dev>/trajectory (pose mounts: Points3D, one per sample)."""
    return f"{device_root(device)}/trajectory"


def device_of(path: str) -> str | None:
    """The device a /devices/<dev>/… path belongs to, or None."""
    parts = path.split("/")
    return parts[2] if len(parts) > 2 and parts[1] == "devices" else None


MISSION_LOG = "/mission/log"
"""TextLog of the mission engine."""
MISSION_STEPS = "/mission/steps"
"""Parent of the per-step entities."""
MISSION_STEP_INDEX = "/mission/step_index"
"""Scalar: index of the running step, -1 between steps."""


def mission_step(step: str) -> str:
    """/mission/steps/<step>."""
    return f"{MISSION_STEPS}/{check_name(step, 'step')}"


def step_measured(step: str, name: str) -> str:
    """/mission/steps/<step>/measured/<name>."""
    return f"{mission_step(step)}/measured/{check_name(name, 'measured value')}"


def scene_object(name: str) -> str:
    """/mission/scene/<object>."""
    return f"/mission/scene/{check_name(name, 'scene object')}"


def drone_root(drone: str) -> str:
    """/drone/<name>."""
    return f"/drone/{check_name(drone, 'drone')}"


def drone_pose(drone: str) -> str:
    """/drone/<name>/pose."""
    return f"{drone_root(drone)}/pose"


def drone_trajectory(drone: str) -> str:
    """/drone/<name>/trajectory."""
    return f"{drone_root(drone)}/trajectory"


def drone_attitude(drone: str, axis: str) -> str:
    """/drone/<name>/attitude/<axis>_deg for axis roll, pitch or yaw."""
    if axis not in ("roll", "pitch", "yaw"):
        raise RecordingError(f"unknown attitude axis {axis!r}", hint="roll, pitch or yaw")
    return f"{drone_root(drone)}/attitude/{axis}_deg"


def drone_armed(drone: str) -> str:
    """/drone/<name>/armed."""
    return f"{drone_root(drone)}/armed"


def drone_events(drone: str) -> str:
    """/drone/<name>/events."""
    return f"{drone_root(drone)}/events"
