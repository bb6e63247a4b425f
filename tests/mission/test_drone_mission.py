"""The drone hover-and-grasp mission (paper Fig. 5F): its flight live, its grasp on simulated time.

Live: a Zenoh router, the drone_arm agent (MuJoCo), the built-in vehicle sim and the drone's agent (the
one holder of its MAVLink link) run as separate processes on loopback ports, and run_mission_live flies
the mission file's flight steps (take-off to the hover point beside the barrel, hold, then land) in
real time, driving the drone through its agent, with the arm following the pose the agent publishes.
The whole mission does not pass live on this machine: the curled arm's simulation needs ~1.5 CPU-s
per simulated second, so the agent falls behind real time during the whip (see the report of this
work). Its grasp is therefore checked here on simulated time: the mission's own arm steps (retried
whip/curl, tighten) at its hover point, then the drone's climb replayed on the mount, and the barrel
must rise with it. Also: the barrel kind and the lift evidence.
"""

from __future__ import annotations

import collections
import json
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from spirob_fleet.drone.frames import tilt_deg
from spirob_fleet.errors import SceneError
from spirob_fleet.sim.objects import parse_object, volume_m3
from tests.benchmark_script import load_benchmark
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


def _mission_steps() -> dict:
    import yaml

    return yaml.safe_load(MISSION.read_text())


# --- the grasp (whip_grasp) on simulated time: the drone's dynamics and the arm on one clock ----------
def _grasp_step(**fields) -> dict:
    """The mission file's whip_grasp step, with `fields` changed."""
    step = next(s for s in _mission_steps()["steps"] if s.get("type") == "whip_grasp")
    return {**step, **fields}


def _set_down_step(**fields) -> dict:
    """The mission file's set_down step, with `fields` changed."""
    step = next(s for s in _mission_steps()["steps"] if s.get("type") == "set_down")
    return {**step, **fields}


def _put_down_steps(raw: dict) -> list[dict]:
    """The mission's put-down steps, as benchmarks/drone_grasp.py flies them."""
    return load_benchmark("drone_grasp")._put_down_steps(raw)


def _run_grasp(step: dict, south_m: float, gust_m_s: float = 0.0, seed: int = 0, climb_m: float = 0.0,
               put_down: dict | None = None, seen_moved_m: tuple[int, float] | None = None):
    """The step from a hover start `south_m` south of the handle (still air unless `gust_m_s`), then a
    climb of `climb_m`. Returns (result, the step's measured values, the barrel's rise in the climb).
    With `put_down` (filled in here), a held barrel is then flown back down by the climb and set down
    by the mission's set_down step: its record, and the barrel's height and tilt after it. With
    `seen_moved_m` (k, d), the barrel is read d m further east from its k-th reading on (as a camera
    sees a barrel a whip knocked away; the simulated barrel stays where it is)."""
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.drone.dynamics import Multirotor
    from spirob_fleet.drone.sim_time import SimTimeDrone
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import MissionSpec, WhipGraspStep

    raw = _mission_steps()
    parsed = WhipGraspStep.model_validate(step)
    barrel = next(o for o in raw["scene"]["drone_arm"] if o["kind"] == "barrel")
    start = (barrel["position_m"][1] - south_m, 0.0, -(parsed.above_m + parsed.clear_m))
    vehicle = Multirotor(seed=seed, gust_m_s=gust_m_s, position_noise_m=0.0 if gust_m_s == 0 else 0.02)
    drone = SimTimeDrone(vehicle, start)
    spec = MissionSpec.model_validate({**raw, "steps": [raw["steps"][0], step]})
    arm = load_device_file(ROOT / "devices" / "drone_arm.yaml")

    class Seen(LocalFleet):
        """The scene's poses, the barrel's moved east by seen_moved_m[1] from the seen_moved_m[0]-th read."""

        readings = 0

        def object_poses(self, device: str) -> dict:
            poses = super().object_poses(device)
            Seen.readings += 1
            if seen_moved_m is None or Seen.readings < seen_moved_m[0]:
                return poses
            (x, y, z), q = poses["barrel"]
            return {**poses, "barrel": ((x + seen_moved_m[1], y, z), q)}

    with Seen([arm], vehicles={"drone": drone}) as fleet:
        result = MissionEngine(spec, fleet, drones={"drone": drone}).run()
        measured = result.records("whip_grasp")[0].measured
        z0 = fleet.backends["drone_arm"].object_poses()["barrel"][0][2]
        rise = 0.0
        if climb_m > 0:
            n, e, d = drone.target.position_ned_m
            drone.set_position_target_ned(n, e, d - climb_m, 0.0)
            fleet.sleep(climb_m / 0.5 + 3.0)
            rise = fleet.backends["drone_arm"].object_poses()["barrel"][0][2] - z0
            if put_down is not None and result.outcome == "success":
                drone.set_position_target_ned(n, e, d, 0.0)  # back over where it was grasped
                fleet.sleep(climb_m / 0.5 + 3.0)
                put_down["carried_z_m"] = fleet.backends["drone_arm"].object_poses()["barrel"][0][2]
                # the mission's own put-down: its set_down, the release, the let-go
                down = MissionSpec.model_validate({"name": "put_down", "steps": _put_down_steps(raw)})
                ran = MissionEngine(down, fleet, drones={"drone": drone}).run()
                put_down["record"], put_down["outcome"] = ran.records("set_down")[0], ran.outcome
                put_down["held_down_m"] = drone.state().position_ned_m[2] - d
                position, quat = fleet.backends["drone_arm"].object_poses()["barrel"]
                put_down["z_m"], put_down["tilt_deg"] = float(position[2]), tilt_deg(quat)
    return result, measured, rise


def test_a_barrel_out_of_reach_is_a_miss_the_cables_tell_and_the_next_whip_steps_toward_it() -> None:
    """Invariant (not one trajectory): 0.40 m out the arm cannot touch the barrel; the cables must say
    so (the curl packs as tight as the empty one measured in the clear), and the next hover point is
    computed a step closer to the barrel's position."""
    step = _grasp_step(standoff_m="0.40 m", attempts=2)
    result, m, _ = _run_grasp(step, south_m=0.5)
    assert result.outcome == "failure" and "not held after 2 whips" in result.reason
    assert m["empty_curl_length_m"] == pytest.approx(EMPTY_CURL_M, abs=0.01)  # the whip in the clear
    first, second = m["attempts"]
    for attempt in (first, second):
        assert attempt["held"] is False and attempt["contact"] is False
        assert attempt["sim_peak_contact_n"] == 0.0  # the scene agrees: nothing was touched
        assert min(attempt["curl_length_m"]) < m["pack_length_m"]  # packed like the empty curl
    step_m = float(str(step["step_m"]).split()[0])
    assert second["offset_m"][0] == pytest.approx(first["offset_m"][0] - step_m)
    assert second["hover_ned_m"][0] == pytest.approx(first["hover_ned_m"][0] + step_m, abs=1e-3)  # closer
    assert first["target_readings"] >= 5  # the hover point came from the mean of several readings


@pytest.mark.parametrize("moved_m", [0.5, 1.2])
def test_a_barrel_seen_knocked_a_little_way_is_aimed_at_where_it_stands_and_far_away_ends_the_step(
        moved_m: float) -> None:
    """A whip that meets the barrel's body knocks it 0.35-0.40 m: the next whip is planned from where it
    is seen now (its readings' mean starts again there). Seen more than MOVED_M (1 m) from its first
    reading, it was knocked away (or the reading is wrong): the step ends and says so."""
    step = _grasp_step(standoff_m="0.40 m", attempts=2, empty_curl_length_m=EMPTY_CURL_M)
    result, m, _ = _run_grasp(step, south_m=0.5, seen_moved_m=(12, moved_m))
    if moved_m > 1.0:
        assert result.outcome == "failure", result.reason
        assert "moved 1.20 m since the first whip (knocked away?)" in result.reason, result.reason
        return
    assert result.outcome == "failure" and "not held after 2 whips" in result.reason, result.reason
    barrel = next(o for o in _mission_steps()["scene"]["drone_arm"] if o["kind"] == "barrel")
    first, second = m["attempts"]
    assert first["target_enu_m"][0] == pytest.approx(barrel["position_m"][0], abs=1e-3)  # before it moved
    # the next whip aimed at where it was seen after it moved
    assert second["target_enu_m"][0] == pytest.approx(barrel["position_m"][0] + moved_m, abs=1e-3)
    assert second["hover_ned_m"][1] == pytest.approx(barrel["position_m"][0] + moved_m, abs=1e-3)


SEEDED_STARTS = (0.22,)
"""A hover start in the middle of the benchmark's range (m south of the handle); still air. One start:
at 2 physics substeps a grasp and climb takes ~40 s of CPU (160 s wall on the loaded 2-core host)."""
EMPTY_CURL_M = -0.144
"""The empty curl's length (30 N throw, 2 physics substeps), as the whip in the clear measures it (the
out-of-reach test)."""


@pytest.mark.parametrize("south_m", SEEDED_STARTS)
def test_a_grasp_the_cables_call_held_lifts_the_barrel_with_the_drone(south_m: float) -> None:
    """Invariant over hover starts: whichever whip catches (chaotic), when the cables call the barrel
    held, it rises with the drone's climb (≥ 80 % of 0.5 m); when they call every whip a miss, the
    step fails and says so. The rate of holds is measured by benchmarks/drone_grasp.py, not here."""
    step = _grasp_step(attempts=2, empty_curl_length_m=EMPTY_CURL_M)
    put_down: dict = {}
    result, m, rise = _run_grasp(step, south_m=south_m, climb_m=0.5, put_down=put_down)
    assert m["attempts"], result.reason
    assert all(a["held"] is False for a in m["attempts"][:-1])  # it stops at the first hold
    if result.outcome == "success":
        assert m["attempts"][-1]["held"] is True
        assert m["attempts"][-1]["sim_contact_force_n"] > 0  # the scene: the arm presses on the barrel
        assert rise > 0.8 * 0.5
        # … and the put-down, lowering until the curl cables feel the pad take it and releasing it
        # back_off_m above that point, stands it on the pad
        record = put_down["record"]
        assert record.status == "success" and put_down["outcome"] == "success", record.message
        assert put_down["carried_z_m"] > 0.05  # back at the grasp's height it hung in the air
        assert abs(put_down["z_m"]) < 0.02 and put_down["tilt_deg"] < 10.0  # down, standing
        assert record.measured["set_down_tension_n"] < 0.9 * record.measured["carry_tension_n"]
        assert record.measured["descent_m"] < put_down["carried_z_m"] + 0.1  # it stopped at the pad
        back_off = record.measured["felt_descent_m"] - record.measured["descent_m"]
        assert back_off == pytest.approx(0.05, abs=1e-3)  # the mission's back_off_m
        assert put_down["held_down_m"] == pytest.approx(record.measured["descent_m"], abs=0.03)
    else:
        assert "not held" in result.reason or "moved" in result.reason


def _set_down_in_the_air(curl_tension_n: float | None, swing_n: float = 0.0, lag_s: float = 0.0,
                         trace: list | None = None, **fields):
    """The drone hovering 2 m up in still air with nothing under the arm; the curl cables relaxed, or
    curled at `curl_tension_n` and then locked at their lengths (as a grasp leaves them); then the
    mission's set_down step (with `fields`). Returns (its record, the drone's down before, after).
    With `lag_s`, the arm's telemetry reaches the step that late, as from a simulation behind real
    time, and `trace` gets (mission s, drone target down, the down of the drone's target when the
    reading the step then holds was taken) each time the step reads."""
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.drone.dynamics import Multirotor
    from spirob_fleet.drone.sim_time import SimTimeDrone
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import MissionSpec

    class Swinging(LocalFleet):
        """The load cables' readings swing ±swing_n at 10 Hz, as they do live (the mount follows the
        drone's published poses; measured 25–34 N about a 30 N carry)."""

        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self.readings: collections.deque = collections.deque()
            self.targets: list[tuple[float, float]] = []  # (mission s, down m) of each drone target

        def state(self, device: str):
            s = super().state(device)
            swing = swing_n if int(s.stamp_s * 20) % 2 else -swing_n
            cables = tuple(c._replace(tension_n=c.tension_n + (swing if i else 0.0))
                           for i, c in enumerate(s.cables))
            s = s._replace(cables=cables)
            if not lag_s or device != "drone_arm":
                return s
            self.readings.append(s)  # read late: the newest reading at least lag_s old
            while len(self.readings) > 1 and self.readings[1].stamp_s <= s.stamp_s - lag_s:
                self.readings.popleft()
            late = self.readings[0]
            if trace is not None and self.targets:
                then = [d for t, d in self.targets if t <= late.stamp_s]
                trace.append((self.now_s(), self.targets[-1][1], then[-1] if then else self.targets[0][1]))
            return late

        def device_clock_s(self, device: str):
            return super().state(device).stamp_s if lag_s and device == "drone_arm" else None

    drone = SimTimeDrone(Multirotor(seed=0, gust_m_s=0.0, position_noise_m=0.0), (0.0, 0.0, -2.0))
    arm = load_device_file(ROOT / "devices" / "drone_arm.yaml")
    with Swinging([arm], vehicles={"drone": drone}) as fleet:
        send = drone.set_position_target_ned

        def logged_send(north_m, east_m, down_m, yaw_deg=None):
            fleet.targets.append((fleet.now_s(), down_m))
            return send(north_m, east_m, down_m, yaw_deg)

        drone.set_position_target_ned = logged_send
        fleet.activate("drone_arm")
        if curl_tension_n is not None:
            fleet.set_cables("drone_arm", [{"cable": c, "mode": "force", "setpoint": curl_tension_n}
                                           for c in ("c2", "c3")])
            fleet.sleep(1.5)
            lengths = [c.length_m for c in fleet.state("drone_arm").cables]
            fleet.set_cables("drone_arm", [{"cable": c, "mode": "position", "setpoint": lengths[i]}
                                           for i, c in ((1, "c2"), (2, "c3"))])
        fleet.sleep(0.5)
        before = drone.state().position_ned_m[2]
        spec = MissionSpec.model_validate({"name": "t", "steps": [_set_down_step(**fields)]})
        record = MissionEngine(spec, fleet, drones={"drone": drone}).run().records("set_down")[0]
        fleet.sleep(1.0)
        return record, before, drone.state().position_ned_m[2]


def test_set_down_names_the_devices_cables_for_a_load_cable_it_does_not_have() -> None:
    record, before, after = _set_down_in_the_air(None, load_cables=["c2", "c9"])
    assert record.status == "failure"
    assert "no cable 'c9'" in record.message and "c1, c2, c3" in record.message, record.message
    assert abs(after - before) < 0.05  # refused before it moved the drone


def test_set_down_refuses_when_the_arm_holds_nothing() -> None:
    record, before, after = _set_down_in_the_air(None)
    assert record.status == "failure" and "nothing held to set down" in record.message
    assert abs(after - before) < 0.05  # it did not descend


def test_set_down_with_nothing_under_the_load_fails_after_its_longest_descent_and_holds() -> None:
    """The curled, locked arm pulls the same in the air all the way down: no surface took the load."""
    record, before, after = _set_down_in_the_air(15.0, max_descent_m="0.1 m")
    assert record.status == "failure" and "nothing took the load" in record.message, record.message
    assert record.measured["carry_tension_n"] > 5.0
    assert record.measured["target_descent_m"] == pytest.approx(0.1, abs=0.011)
    assert 0.03 < after - before < 0.12  # lowered (the drone lags its target), then held there
    assert after - before == pytest.approx(record.measured["descent_m"], abs=0.02)


def test_set_down_is_not_fooled_by_the_load_cables_swinging_as_they_do_live() -> None:
    """Readings swinging ±5 N about a 30 N carry dip 17 % below it every 0.1 s: their mean over 0.5 s
    does not, so nothing is set down in the air (judged reading by reading, it was, at once)."""
    record, _, _ = _set_down_in_the_air(30.0, swing_n=5.0, max_descent_m="0.1 m")
    assert record.status == "failure" and "nothing took the load" in record.message, record.message


def test_set_down_descends_no_further_ahead_of_late_readings_than_its_bound() -> None:
    """Live, a simulation slower than real time read 7-21 s late, and the drone went on down to its
    deepest before the readings of the touch came (pressing the barrel 12-23 cm onto the pad). With
    the readings 2 s late, the drone's target leads the target the newest reading saw by at most
    `max_unconfirmed_m` (plus one 1 cm step); at 0.05 m/s, 2 s is 10 cm unbounded."""
    trace: list = []
    record, _, _ = _set_down_in_the_air(15.0, lag_s=2.0, trace=trace, max_descent_m="0.15 m",
                                        max_unconfirmed_m="0.03 m")
    assert record.status == "failure" and "nothing took the load" in record.message, record.message
    assert record.measured["target_descent_m"] == pytest.approx(0.15, abs=0.011)  # it got there
    lead = max(target - seen for _, target, seen in trace)
    assert 0.02 < lead <= 0.03 + 0.011, f"the drone led the readings by {lead:.3f} m"


def test_whip_grasp_needs_a_drone_link_and_distinct_cables() -> None:
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import MissionSpec

    raw = _mission_steps()
    with LocalFleet([load_device_file(ROOT / "devices" / "drone_arm.yaml")]) as fleet:
        spec = MissionSpec.model_validate({**raw, "steps": [raw["steps"][0], _grasp_step()]})
        result = MissionEngine(spec, fleet).run()
    assert result.outcome == "failure" and "no link to the drone 'drone'" in result.reason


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
    """Router, drone_arm agent, vehicle sim and the drone's agent as processes, as `up` starts them;
    yields (endpoint, devices dir)."""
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
        start("drone", "drone", "agent", *drone_args)
        yield endpoint, devices
    finally:
        for proc in reversed(procs):
            _stop(proc)


FLIGHT = ("arm the drone", "take off", "approach high", "descend to the hover start", "hover at the start")
"""The mission's steps flown live here; its grasp is covered on simulated time above (see the module doc)."""


@pytest.mark.whole_machine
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
        client.wait_for_devices(["drone_arm", "drone"], timeout_s=30.0)  # both agents, with telemetry
        result = run_mission_live(spec, client, runs_dir=tmp_path / "runs", devices_dir=devices,
                                  preflight_timeout_s=30.0)
        # the arm's base unit, hovering: a simulation that lags real time (a loaded host) follows the
        # drone's poses late, so wait (bounded) for it to arrive under the hover point
        n, e, d = by_name["descend to the hover start"]["position_ned_m"]
        deadline, root = time.monotonic() + 30.0, None
        while root is None or (time.monotonic() < deadline
                               and not (abs(root[0] - e) < 0.3 and abs(root[1] - n) < 0.3)):
            if root is not None:
                time.sleep(0.2)
            root = client.command("drone_arm", "body_points")["value"][-1]
        barrel = client.command("drone_arm", "object_poses")["value"]["barrel"]
        land_spec = MissionSpec.model_validate({**raw, "scene": {}, "steps": [by_name["land"]]})
        land = run_mission_live(land_spec, client,
                                runs_dir=tmp_path / "runs", devices_dir=devices, preflight_timeout_s=30.0)
    assert result.outcome == "success", result.reason
    assert "mav-rx" not in [t.name for t in threading.enumerate()]  # the mission opened no MAVLink link
    saved = json.loads(result.result_file.read_text())
    assert [s["name"] for s in saved["steps"]][1:] == list(FLIGHT)
    assert all(s["duration_s"] is not None and s["duration_s"] > 0 for s in saved["steps"][1:])
    hover = result.records("drone")[-1].measured
    assert hover["max_error_m"] < 0.3  # held beside the barrel
    assert abs(root[0] - e) < 0.3 and abs(root[1] - n) < 0.3  # the arm hangs under the drone (ENU)
    assert abs(root[2] - (-d)) < 0.3
    assert abs(barrel[0][2]) < 0.01  # the approach left the barrel standing on the pad
    assert land.outcome == "success", land.reason


# --- check_lifted (its own step; the `drone` step is the DroneLink action alone) ---------------------------
def test_the_drone_step_type_is_registered_once_and_check_lifted_is_its_own_step() -> None:
    from spirob_fleet.mission.build import check_buildable, leaves
    from spirob_fleet.mission.drone_step import DroneBehaviour
    from spirob_fleet.mission.spec import load_mission

    check_buildable(load_mission(MISSION).steps)
    assert leaves()["drone"] is DroneBehaviour
    assert "check_lifted" in leaves()


def test_check_lifted_fails_when_nothing_was_grasped_or_the_barrel_stayed_behind() -> None:
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import MissionSpec

    raw = _mission_steps()
    check = {"type": "check_lifted", "device": "drone_arm", "object": "barrel"}
    with LocalFleet([load_device_file(ROOT / "devices" / "drone_arm.yaml")]) as fleet:
        fleet.backends["drone_arm"].set_mount_pose((0.0, 2.6, 1.41), (0.7071068, 0.0, 0.0, 0.7071068))
        spec = MissionSpec.model_validate({**raw, "steps": [raw["steps"][0], check]})
        engine = MissionEngine(spec, fleet)
        result = engine.run()
        assert result.outcome == "failure" and "is not held by drone_arm" in result.reason
        # a grasp that "held" the barrel (recorded), then the arm's base climbs 0.5 m without it
        from spirob_fleet.mission.strategies.lift_check import CheckLiftedBehaviour, held_reference

        fleet.activate("drone_arm")
        fleet.set_cables("drone_arm", [{"cable": "c2", "mode": "force", "setpoint": 5.0}])
        held_reference(engine.ctx, "drone_arm", "barrel")
        for k in range(50):
            fleet.backends["drone_arm"].set_mount_pose((0.0, 2.6, 1.41 + 0.01 * (k + 1)),
                                                       (0.7071068, 0.0, 0.0, 0.7071068))
            fleet.sleep(0.02)
        record = result.records("check_lifted")[0]
        behaviour = CheckLiftedBehaviour(spec.steps[1], record)
        behaviour.start(engine.ctx)
        assert behaviour.update(engine.ctx).value == "failure"
        assert "not lifted" in behaviour.message and record.measured["mount_rise_m"] > 0.4


@pytest.mark.parametrize("lying", [False, True])
def test_check_placed_passes_a_standing_barrel_and_fails_one_on_its_side(lying: bool) -> None:
    """The release is judged from the cables, which cannot see a barrel tip over; `check_placed`
    judges it in the scene: the mission's pad and barrel, standing or laid on its side."""
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import MissionSpec

    raw = _mission_steps()
    scene = json.loads(json.dumps(raw["scene"]))
    barrel = next(o for o in scene["drone_arm"] if o["kind"] == "barrel")
    if lying:  # on its side (90° about x), resting on the pad
        barrel.update(quat_wxyz=[0.7071068, 0.7071068, 0.0, 0.0], position_m=[0.0, 3.14, 0.25])
    steps = [raw["steps"][0], {"type": "wait", "duration_s": 1.0},
             {"type": "check_placed", "device": "drone_arm", "object": "barrel"}]
    with LocalFleet([load_device_file(ROOT / "devices" / "drone_arm.yaml")]) as fleet:
        fleet.backends["drone_arm"].set_mount_pose((0.0, 1.0, 2.5), (0.7071068, 0.0, 0.0, 0.7071068))
        spec = MissionSpec.model_validate({"name": "t", "scene": scene, "steps": steps})
        result = MissionEngine(spec, fleet).run()
    record = result.records("check_placed")[0]
    assert record.measured["judged"] is True
    if lying:
        assert result.outcome == "failure" and "did not stay standing" in result.reason, result.reason
        assert record.measured["tilt_deg"] > 60
    else:
        assert result.outcome == "success", result.reason
        assert record.measured["tilt_deg"] < 2
