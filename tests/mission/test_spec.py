"""Mission files: units, validation errors with file, line and field, the JSON Schema."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from spirob_fleet.errors import ConfigError
from spirob_fleet.mission.quantities import parse_quantity
from spirob_fleet.mission.spec import load_mission, mission_json_schema

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@pytest.mark.parametrize(
    ("value", "unit", "expected"),
    [
        (0.02, "m/s", 0.02),
        ("2 cm/s", "m/s", 0.02),
        ("20mm/s", "m/s", 0.02),
        ("300 ms", "s", 0.3),
        ("90 deg", "rad", 1.5707963),
        ("1.5 kN", "N", 1500.0),
        ("250 g", "kg", 0.25),
        ("-3", "m", -3.0),
    ],
)
def test_quantities_convert_to_the_fields_unit(value, unit, expected) -> None:
    assert parse_quantity(value, unit) == pytest.approx(expected)


@pytest.mark.parametrize(("value", "unit"), [("3 N", "m/s"), ("fast", "m/s"), (True, "s"), ("nan s", "s")])
def test_wrong_or_missing_units_are_refused(value, unit) -> None:
    with pytest.raises(ValueError):
        parse_quantity(value, unit)


def test_errors_name_the_file_the_line_and_the_field(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(
        "name: bad\n"
        "steps:\n"
        "  - type: activate\n"
        "    devices: [planar_arm]\n"
        "  - type: cables\n"
        "    device: planar_arm\n"
        "    set:\n"
        "      - {cable: 0, mode: speed, setpoint: 3 N}\n"
        "  - type: wait\n"
        "    duration_s: -1\n"
    )
    with pytest.raises(ConfigError) as err:
        load_mission(path)
    text = str(err.value)
    assert f"{path}:8: steps.1.cables.set.0" in text and "'N' is not a unit of m/s" in text
    assert f"{path}:10: steps.2.wait.duration_s" in text


def test_an_unknown_step_type_lists_the_known_ones(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\nsteps:\n  - type: jump\n")
    with pytest.raises(ConfigError, match=r"bad.yaml:3: steps.0.*'cables'"):
        load_mission(path)


def test_the_json_schema_knows_every_step_type() -> None:
    schema = json.dumps(mission_json_schema())
    for kind in ("cables", "wait", "octopus_grasp", "whip_curl", "array_pick", "drone", "repeat"):
        assert f'"{kind}"' in schema


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_mission_file_validates(path: Path) -> None:
    spec = load_mission(path)
    assert spec.devices()


def _drone_mission(tmp_path: Path, goto: str, waypoints: str = "") -> Path:
    path = tmp_path / "fly.yaml"
    path.write_text(f"name: fly\n{waypoints}steps:\n  - {{type: drone, action: goto, {goto}}}\n")
    return path


def test_a_goto_names_a_waypoint_of_the_mission(tmp_path: Path) -> None:
    waypoints = "waypoints:\n  hover: [3.0, 0, '-106 cm']\n"
    spec = load_mission(_drone_mission(tmp_path, "waypoint: hover", waypoints))
    assert spec.waypoints == {"hover": (3.0, 0.0, -1.06)}
    assert spec.steps[0].waypoint == "hover"


def test_a_waypoint_the_mission_lacks_is_refused_naming_the_known_ones(tmp_path: Path) -> None:
    expected = r"waypoint 'hoover' is not in the mission's `waypoints` \(known: hover\)"
    with pytest.raises(ConfigError, match=expected):
        load_mission(_drone_mission(tmp_path, "waypoint: hoover", "waypoints:\n  hover: [3.0, 0, -1]\n"))


@pytest.mark.parametrize("goto", ["tolerance_m: 0.1", "waypoint: a, position_ned_m: [1, 0, -1]"])
def test_a_goto_takes_exactly_one_of_a_position_or_a_waypoint(tmp_path: Path, goto: str) -> None:
    with pytest.raises(ConfigError, match="needs one of `position_ned_m` or `waypoint`"):
        load_mission(_drone_mission(tmp_path, goto, "waypoints:\n  a: [1, 0, -1]\n"))


def test_an_object_waypoint_is_an_offset_from_where_the_object_is_now() -> None:
    from spirob_fleet.mission.context import MissionContext, waypoint_ned_m
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import ObjectWaypoint

    devices = Path(__file__).resolve().parents[2] / "devices"
    with LocalFleet.from_files([devices / "planar_arm.yaml"], backend="sim") as fleet:
        name = fleet.add_object("planar_arm", {"kind": "cylinder", "name": "can", "fixed": True,
                                               "position_m": [0.2, 0.1, 0.05]})
        ctx = MissionContext(fleet=fleet, waypoints={
            "beside": ObjectWaypoint(device="planar_arm", object=name, offset_ned_m=(-0.14, 0.0, -1.0)),
            "fixed": (1.0, 2.0, -3.0)})
        # the scene is ENU (x east, y north, z up), the waypoint NED: north 0.1-0.14, east 0.2, down -0.05-1
        assert waypoint_ned_m(ctx, "beside") == pytest.approx((-0.04, 0.2, -1.05), abs=1e-3)
        assert waypoint_ned_m(ctx, "fixed") == (1.0, 2.0, -3.0)
