"""The drone hover-and-grasp mission (paper Fig. 5F): its flight live, its grasp on simulated time.

Live: a Zenoh router, the drone_arm agent (MuJoCo), the built-in vehicle sim and the MAVLink → Zenoh
bridge run as separate processes on loopback ports, and run_mission_live flies the mission file's
flight steps (take-off to the hover point beside the barrel, hold, then land) in real time, with the
arm following the drone. The whole mission does not pass live on this machine: the curled arm's
simulation needs ~1.5 CPU-s per simulated second, so the agent falls behind real time during the
whip (see the report of this work). Its grasp is therefore checked here on simulated time: the
mission's own arm steps (retried whip/curl, tighten) at its hover point, then the drone's climb
replayed on the mount, and the barrel must rise with it. Also: the barrel kind and the lift evidence.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from spirob_fleet.errors import SceneError
from spirob_fleet.mission.strategies.lift_check import lift_evidence
from spirob_fleet.sim.objects import parse_object, volume_m3
from tests.readiness import tcp_listening, wait_for

ROOT = Path(__file__).resolve().parents[2]
MISSION = ROOT / "missions" / "drone_hover_grasp.yaml"
CLI = [sys.executable, "-m", "spirob_fleet.cli"]


# --- the barrel ---------------------------------------------------------------------------------------
def test_barrel_is_a_light_plastic_shell_with_a_handle_above_its_lid() -> None:
    barrel = parse_object({"kind": "barrel"})
    mass_kg = 500.0 * volume_m3(barrel)
    assert 0.3 <= mass_kg <= 1.0  # a plastic barrel the 1 m arm can carry
    assert barrel.handle_clearance_m > barrel.handle_diameter_m  # a gap to wrap the arm through


def test_barrel_in_a_simulation_stands_and_its_handle_is_on_top() -> None:
    from spirob_fleet.sim.objects import _barrel_geoms

    barrel = parse_object({"kind": "barrel", "height_m": 0.3, "handle_clearance_m": 0.1})
    geoms = list(_barrel_geoms(barrel))
    bar = geoms[-1][2]["fromto"]
    assert bar[2] == pytest.approx(0.3 + 0.1 + barrel.handle_diameter_m / 2)  # above the lid
    assert bar[1] == pytest.approx(-bar[4])  # across the top, along local y


def test_bad_barrel_spec_is_a_scene_error() -> None:
    with pytest.raises(SceneError, match="barrel"):
        parse_object({"kind": "barrel", "diameter_m": -0.2})


# --- lift evidence --------------------------------------------------------------------------------------
def test_lift_evidence_says_lifted_only_when_the_object_rose_with_the_drone() -> None:
    z0 = {"arm/barrel": 0.0, "arm/ground": -0.025}
    z1 = {"arm/barrel": 1.1, "arm/ground": -0.025}
    out = lift_evidence(z0, z1, 1.0, 2.2)
    assert out["drone_rise_m"] == pytest.approx(1.2)
    assert out["lifted"] == {"arm/barrel": True, "arm/ground": False}
    assert out["objects_rise_m"]["arm/barrel"] == pytest.approx(1.1)
    assert "lifted" not in lift_evidence(z0, z1, 1.0, 1.05)  # no climb: nothing to judge
    assert lift_evidence(z0, {"arm/barrel": 0.3}, 1.0, 2.2)["lifted"] == {"arm/barrel": False}


# --- the grasp on the mission's hover geometry, simulated time ----------------------------------------
class DroneMountFleet:
    """A LocalFleet of drone_arm whose mount holds the mission's hover point, then climbs like the drone."""

    def __init__(self, hover_enu_m: tuple[float, float, float], climb_m: float) -> None:
        from spirob_fleet.device_config import load_device_file
        from spirob_fleet.mission.local import LocalFleet

        outer = self
        self.hover, self.climb_m, self.climb_from_s = hover_enu_m, climb_m, None
        self.barrel_z: list[float] = []

        class Fleet(LocalFleet):
            def sleep(self, duration_s: float) -> None:
                super().sleep(duration_s)
                outer._follow(self)

        self.fleet = Fleet([load_device_file(ROOT / "devices" / "drone_arm.yaml")])
        self.fleet.backends["drone_arm"].set_mount_pose(self.hover, YAW_NORTH)

    def _follow(self, fleet) -> None:
        x, y, z = self.hover
        if self.climb_from_s is not None:  # the drone's climb at ~0.4 m/s
            z += min(self.climb_m, 0.4 * (fleet.now_s() - self.climb_from_s))
        backend = fleet.backends["drone_arm"]
        backend.set_mount_pose((x, y, z), YAW_NORTH)
        self.barrel_z.append(backend.object_poses()["barrel"][0][2])


YAW_NORTH = (0.7071068, 0.0, 0.0, 0.7071068)
"""The drone's attitude at yaw 0 (facing north) as the bridge publishes it (FLU → ENU)."""


def _mission_steps() -> dict:
    import yaml

    return yaml.safe_load(MISSION.read_text())


def test_the_missions_whip_and_curl_grasp_the_barrel_and_it_rises_with_the_drone() -> None:
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.spec import MissionSpec

    raw = _mission_steps()
    by_name = {s.get("name"): s for s in raw["steps"]}
    n, e, d = by_name["creep to the hover point"]["position_ned_m"]
    climb_m = d - min(s["position_ned_m"][2] for name, s in by_name.items()
                      if name and name.startswith("climb with the barrel"))
    # the arm's steps: the first activate and the grasp sequence without its drone steps (the mount
    # holds the hover point here), which ends with the tightening
    grasp = next(s for s in raw["steps"] if s.get("name") == "grasp the handle")  # a repeat over hover points
    grasp = {**grasp, "steps": [s for s in grasp["steps"] if s["type"] != "drone"]}
    assert grasp["steps"][-1]["name"] == "tighten the grasp"
    arm_steps = [raw["steps"][0], grasp]
    spec = MissionSpec.model_validate({**raw, "steps": arm_steps})
    world = DroneMountFleet((e, n, -d), climb_m)
    with world.fleet as fleet:
        result = MissionEngine(spec, fleet).run()
        assert result.outcome == "success", result.reason
        grasp = result.records("whip_curl")[-1].measured
        assert grasp["held"] is True and grasp["contact_force_n"] > 0
        on_ground = world.barrel_z[-1]
        world.climb_from_s = fleet.now_s()
        fleet.sleep(0.0)
        for _ in range(int((climb_m / 0.4 + 1.0) / 0.01)):
            fleet.sleep(0.01)
    rise = world.barrel_z[-1] - on_ground
    assert rise > 0.8 * climb_m  # the barrel went up with the drone, still in the arm


# --- live: the flight ---------------------------------------------------------------------------------------
def _free_port(kind: str) -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM if kind == "tcp" else socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def live_fleet(tmp_path: Path, tcp_port: int, udp_port: int) -> Iterator[tuple[str, Path]]:
    """Router, drone_arm agent, vehicle sim and bridge as processes; yields (endpoint, devices dir)."""
    endpoint = f"tcp/127.0.0.1:{tcp_port}"
    devices = tmp_path / "devices"
    devices.mkdir()
    (devices / "drone_arm.yaml").write_text((ROOT / "devices" / "drone_arm.yaml").read_text())
    drone = (ROOT / "devices" / "drone.yaml").read_text().replace("127.0.0.1:14560", f"127.0.0.1:{udp_port}")
    (devices / "drone.yaml").write_text(drone)
    logs = tmp_path / "logs"
    logs.mkdir()
    procs: list[subprocess.Popen] = []

    def start(name: str, *args: str) -> subprocess.Popen:
        out = (logs / f"{name}.log").open("w")
        procs.append(subprocess.Popen([*CLI, *args], stdout=out, stderr=subprocess.STDOUT, cwd=ROOT))
        return procs[-1]

    try:
        # an open lab bench (the secured fleet is proved in tests/security and tests/fleet/test_cli.py)
        router = start("router", "router", "--listen", endpoint, "--insecure")
        wait_for(tcp_listening(endpoint), f"the router on {endpoint}", proc=router,
                 log_path=logs / "router.log")
        start("agent", "agent", str(devices / "drone_arm.yaml"), "--connect", endpoint, "--insecure")
        drone_args = ("--device", str(devices / "drone.yaml"), "--zenoh-connect", endpoint, "--insecure")
        start("vehicle", "drone", "sim", *drone_args)
        start("bridge", "drone", "bridge", *drone_args)
        yield endpoint, devices
    finally:
        for proc in reversed(procs):
            _stop(proc)


FLIGHT = ("arm the drone", "take off", "approach high", "descend beside the barrel",
          "creep to the hover point", "hover")
"""The mission's steps flown live here; its grasp is covered on simulated time above (see the module doc)."""


def test_the_missions_flight_to_the_hover_point_live_with_the_arm_following(
        live_fleet: tuple[str, Path], tmp_path: Path) -> None:
    from spirob_fleet.fleet.client import FleetClient
    from spirob_fleet.fleet.network import FleetNetwork
    from spirob_fleet.mission.live import run_mission_live
    from spirob_fleet.mission.spec import MissionSpec

    endpoint, devices = live_fleet
    raw = _mission_steps()
    by_name = {s.get("name"): s for s in raw["steps"]}
    steps = [raw["steps"][0], *(by_name[n] for n in FLIGHT)]
    spec = MissionSpec.model_validate({**raw, "steps": steps})
    with FleetClient.connect(FleetNetwork(connect=(endpoint,))) as client:
        client.wait_for_devices(["drone_arm"], timeout_s=30.0)
        client.wait_until(lambda: "drone_arm" in client.latest, 10.0, "drone_arm telemetry")
        time.sleep(1.0)  # the bridge's first poses (the drone on the ground) reach the arm
        result = run_mission_live(spec, client, runs_dir=tmp_path / "runs", devices_dir=devices,
                                  preflight_timeout_s=30.0)
        root = client.command("drone_arm", "body_points")["value"][-1]  # the arm's base unit, hovering
        land_spec = MissionSpec.model_validate({**raw, "scene": {}, "steps": [by_name["land"]]})
        land = run_mission_live(land_spec, client,
                                runs_dir=tmp_path / "runs", devices_dir=devices, preflight_timeout_s=30.0)
    assert result.outcome == "success", result.reason
    saved = json.loads(result.result_file.read_text())
    assert [s["name"] for s in saved["steps"]][1:] == list(FLIGHT)
    assert all(s["duration_s"] is not None and s["duration_s"] > 0 for s in saved["steps"][1:])
    hover = result.records("drone")[-1].measured
    assert hover["max_error_m"] < 0.3  # held beside the barrel
    n, e, d = by_name["creep to the hover point"]["position_ned_m"]
    assert abs(root[0] - e) < 0.3 and abs(root[1] - n) < 0.3  # the arm hangs under the drone (ENU)
    assert abs(root[2] - (-d)) < 0.3
    for record in result.records("drone"):
        z0, z1 = record.measured["objects_z_m"]["drone_arm/barrel"]
        assert abs(z0) < 0.01 and abs(z1) < 0.01  # the approach left the barrel standing
    assert land.outcome == "success", land.reason
