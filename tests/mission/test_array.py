"""Array pick cycles on the MuJoCo gripper under the simulated rigid arm (LocalFleet, simulated time)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from spirob_fleet.device_config import DeviceConfig, load_device_file
from spirob_fleet.mission.engine import MissionEngine
from spirob_fleet.mission.local import LocalFleet
from spirob_fleet.mission.spec import load_mission
from tests.mission.conftest import mission

STRICT_PICK = {"curl_time_s": 4.0, "lift_speed_m_s": 0.05}
"""The pick cycle of benchmarks/array_pick.py: the curl given 4 s to form its coils, a 5 cm/s lift."""

DEVICES = Path(__file__).resolve().parents[2] / "devices"
MISSIONS = DEVICES.parent / "missions"

def gripper_configs(arms: int = 6) -> list[DeviceConfig]:
    """The array gripper and the rigid arm, the flange's home orientation the sim's (arms down)."""
    gripper = load_device_file(DEVICES / "array_gripper.yaml")
    sim = {**gripper.backends.get("sim", {}), "arms": arms}
    gripper = gripper.model_copy(update={"backends": {**gripper.backends, "sim": sim}})
    arm = load_device_file(DEVICES / "rigid_arm.yaml")
    options = {**arm.backends["mount_sim"], "home_quat_wxyz": [1.0, 0.0, 0.0, 0.0]}
    arm = arm.model_copy(update={"backends": {**arm.backends, "mount_sim": options}})
    return [gripper, arm]


def gripper_fleet(arms: int = 6) -> LocalFleet:
    """A local fleet of gripper_configs(arms)."""
    return LocalFleet(gripper_configs(arms))


@pytest.fixture
def fleet() -> Iterator[LocalFleet]:
    with gripper_fleet() as f:
        yield f


def _demo_pick() -> object:
    """The pick step of missions/array_pick_demo.yaml (an 8-branch tree)."""
    [(_, step)] = _mission_picks(MISSIONS / "array_pick_demo.yaml")
    return step


def pick(**fields) -> dict:
    """An array pick of the object "tree": an 8-branch tree at the demo mission's height and pull."""
    demo = _demo_pick()
    step = {"type": "array_pick", "gripper": "array_gripper", "mount": "rigid_arm", "object": "tree",
            "approach_height_m": 0.45, "grasp_height_m": demo.grasp_height_m, "lift_height_m": 0.45,
            "settle_s": 0.5, "curl_tension_n": demo.curl_tension_n}
    return {**step, **fields}


def run(fleet: LocalFleet, *steps: dict, scene: list[dict]) -> object:
    spec = mission({"type": "activate", "devices": ["array_gripper", "rigid_arm"]}, *steps,
                   scene={"array_gripper": scene})
    return MissionEngine(spec, fleet).run()


STRICT_SEED = 101
"""The jittered pose of the one strict pick checked here (its rate over seeds and objects is
benchmarks/array_pick.py's: a rate over two 6-arm picks cost the suite 183 s and said nothing more)."""
RESTING_RISE_M = 0.005
"""The object counts as off the table once it is this far above where it stood."""


class WatchedFleet(LocalFleet):
    """The local fleet, sampling after every tick the object's position, the mount's and the arms' contact
    force on the object: what the invariants of the strict pick are checked on."""

    def __init__(self, *args, watch: str, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.watch, self.samples = watch, []

    def sleep(self, duration_s: float) -> None:
        super().sleep(duration_s)
        poses = self.object_poses("array_gripper")
        if self.watch in poses:
            self.samples.append((*poses[self.watch][0], *self.state("rigid_arm").position_m,
                                 self.contact_force_n("array_gripper", self.watch)))


def _jittered_tree(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    dx, dy = rng.uniform(-0.01, 0.01, 2)
    yaw = rng.uniform(0, 2 * math.pi)
    return {"kind": "tree", "name": "tree", "branches": 8, "position_m": [0.3 + dx, dy, 0.0],
            "quat_wxyz": [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]}


def test_a_strict_pick_of_a_tree_keeps_its_invariants_whatever_its_outcome() -> None:
    """One strict 6-arm pick (lift, 0.3 m carry, 2 s hover, release) of an 8-branch tree. Its outcome is
    chaotic, so the test asserts what must hold either way: the object rises with the mount only while
    the arms touch it (no weld, no adhesion); a success is one by the strict rule, measured (≥ 90 % of
    the lift, carried, still in the hover, dropped on release); a failure names the phase it was lost in
    and its evidence says so."""
    with WatchedFleet(gripper_configs(), watch="tree") as fleet:
        result = run(fleet, pick(**STRICT_PICK, on_failure="skip"), scene=[_jittered_tree(STRICT_SEED)])
        [record] = result.records("array_pick")
        m = record.measured
        final_z = fleet.object_poses("array_gripper")["tree"][0][2]
    samples = np.array(fleet.samples)
    z, mount_xy, mount_z, contact_n = samples[:, 2], samples[:, 3:5], samples[:, 5], samples[:, 6]
    rest_z = z[0]
    rising = (np.diff(z) > 1e-4) & (np.diff(mount_z) > 1e-4) & (z[1:] > rest_z + RESTING_RISE_M)
    untouched = rising & (contact_n[1:] == 0) & (contact_n[:-1] == 0)
    assert not untouched.any(), f"it rose with the mount untouched at ticks {np.flatnonzero(untouched)}"
    assert record.status in ("success", "failure"), record.message
    if record.status == "success":
        assert m["lost_in"] is None and m["held"] is True and rising.any()
        assert m["object_lift_m"] >= 0.9 * m["mount_lift_m"] > 0.1  # the strict rule, on a real lift
        assert np.linalg.norm(mount_xy - mount_xy[0], axis=1).max() > 0.29  # the mount carried 0.3 m …
        assert m["max_drift_m"] <= 0.03  # … and the tree stayed where it sat in the gripper
        assert {"lift", "carry", "hover", "release"} <= set(m["phase_s"]) and m["phase_s"]["hover"] >= 2.0
        assert m["object_drop_m"] > 0.05 and final_z < 0.1  # released: back down towards the table
        assert "picked" in record.message
    else:
        assert m["held"] is False
        assert m["lost_in"] in ("lift", "carry", "hover", "release")
        assert f"lost in the {m['lost_in']}" in record.message or m["lost_in"] == "release"
        if m["lost_in"] == "lift":
            assert m["object_lift_m"] < 0.9 * m["mount_lift_m"] or m["hold_tension_n"] < 2.0
        elif m["lost_in"] in ("carry", "hover"):
            assert m["max_drift_m"] > 0.03
        else:
            assert "not released" in record.message


def test_a_pick_of_nothing_graspable_fails_the_hold_check() -> None:
    ball = {"kind": "sphere", "name": "tree", "diameter_m": 0.03, "position_m": [0.3, 0.0, 0.015]}
    with gripper_fleet(arms=1) as fleet:  # one arm: a quick simulation, and still nothing to hold
        result = run(fleet, pick(grasp_height_m=0.12, on_failure="skip"), scene=[ball])
    [record] = result.records("array_pick")
    assert record.status == "failure"
    assert record.measured["held"] is False
    assert record.measured["object_lift_m"] < 0.01
    assert "not held" in record.message


def test_an_unknown_object_is_a_clear_failure(fleet: LocalFleet) -> None:
    result = run(fleet, pick(object="nothing_here"), scene=[])
    assert result.outcome == "failure"
    [record] = result.records("array_pick")
    assert "not in array_gripper's scene" in record.message


def test_the_cycle_follows_its_timing_and_lift_fields() -> None:
    """The pick's tuning is in the mission file: a shorter curl, open and lift take effect."""
    ball = {"kind": "sphere", "name": "tree", "diameter_m": 0.03, "position_m": [0.3, 0.0, 0.015]}
    fields = {"grasp_height_m": 0.12, "on_failure": "skip", "curl_ramp_s": 0.3, "curl_time_s": 0.4,
              "release_s": 0.3, "max_lift_m": 0.05, "lift_speed_m_s": 0.2, "settle_s": 0.2}
    with gripper_fleet(arms=1) as fleet:
        result = run(fleet, pick(**fields), scene=[ball])
    [record] = result.records("array_pick")
    phase_s = record.measured["phase_s"]
    assert 0.38 <= phase_s["curl"] <= 0.45  # curl_time_s, not the 1.5 s default
    assert 0.28 <= phase_s["release"] <= 0.35  # release_s
    assert abs(record.measured["mount_lift_m"] - 0.05) < 0.006  # max_lift_m caps the lift
    assert phase_s["lift"] < 0.5  # 5 cm at 0.2 m/s, not 15 cm at 0.1 m/s


@pytest.mark.parametrize(("hold_grasp", "mode"), [("length", "position"), ("tension", "force")])
def test_the_grasping_cable_holds_as_the_step_says_through_the_lift(hold_grasp: str, mode: str) -> None:
    """`hold_grasp: length` puts the grasping motor in position mode at the length the curl reached, so
    the lift cannot pay cable out; `tension` (the default) keeps it pulling with curl_tension_n."""
    ball = {"kind": "sphere", "name": "tree", "diameter_m": 0.03, "position_m": [0.3, 0.0, 0.015]}
    fields = {"grasp_height_m": 0.12, "on_failure": "skip", "curl_ramp_s": 0.3, "curl_time_s": 0.4,
              "release_s": 0.3, "max_lift_m": 0.05, "lift_speed_m_s": 0.2, "settle_s": 0.2}
    if hold_grasp != "tension":
        fields["hold_grasp"] = hold_grasp
    with gripper_fleet(arms=1) as fleet:
        result = run(fleet, pick(**fields), scene=[ball])
    [record] = result.records("array_pick")
    assert record.measured["hold_grasp_mode"] == mode  # the device's own report during the check
    if hold_grasp == "length":
        assert abs(record.measured["lift_grasp_payout_m"]) < 0.002


def test_a_curl_shorter_than_its_ramp_is_refused() -> None:
    from pydantic import ValidationError

    from spirob_fleet.mission.spec import ArrayPickStep

    with pytest.raises(ValidationError, match=r"curl_time_s .* shorter than curl_ramp_s"):
        ArrayPickStep.model_validate(pick(curl_ramp_s=2.0, curl_time_s=1.0))


def _mission_picks(path: Path) -> list[tuple[dict, object]]:
    """Every array pick of a mission file with its object's scene entry (a repeat's `${item}` resolved)."""
    mission_ = load_mission(path)
    scene = {o["name"]: o for o in mission_.scene["array_gripper"]}
    out = []
    for top in mission_.steps:
        for step in getattr(top, "steps", [top]):
            if step.type == "array_pick":
                names = top.over if step.object == "${item}" else [step.object]
                out += [(scene[name], step) for name in names]
    return out


@pytest.mark.parametrize("path", ["array_pick_cycles.yaml", "array_pick_demo.yaml"])
def test_no_object_of_a_mission_reaches_above_the_flange_at_its_grasp_height(path: str) -> None:
    """The sim's flange does not collide (a real one does): at the grasp height an object's highest point
    must stay below it. Over a tree's trunk alone (0.21 m), its upper branches (up to 0.239 m) stood among
    the arms' roots, and the opening arms clamped them there (benchmarks/array_release_probe.py)."""
    from spirob_fleet.sim.objects import parse_object, top_m

    picks = _mission_picks(MISSIONS / path)
    assert picks
    for obj, step in picks:
        assert step.grasp_height_m >= top_m(parse_object(obj)) + 0.005, obj["name"]


def _missions_pot_pick() -> tuple[dict, object]:
    """The pot of missions/array_pick_cycles.yaml (its scene) and its pick step (the `pot` repeat's)."""
    picks = _mission_picks(MISSIONS / "array_pick_cycles.yaml")
    [pick_] = [(o, step) for o, step in picks if o["name"] == "pot"]
    return pick_


@pytest.mark.parametrize("height", ["mission's", "old 20 mm over the rim"])
def test_the_open_gripper_descends_onto_a_pot_only_below_the_missions_grasp_height(height: str) -> None:
    """A pot wider than the gripper: descending open (the outer group pulled, as the pick's approach) to
    the mission's grasp height, the open arms stay clear of its rim; to 20 mm over the rim (the height
    before) they press on it — what made the pot's lift lag, and a collision on a real arm."""
    pot, step = _missions_pot_pick()
    rim_m = pot["height_m"]
    flange_m = step.grasp_height_m if height == "mission's" else rim_m + 0.02
    pot = {**pot, "position_m": [0.3, 0.0, 0.0]}
    opened = [{"cable": "inner", "mode": "relaxed", "setpoint": 0.0},
              {"cable": "outer", "mode": "force", "setpoint": step.open_tension_n}]
    steps = [{"type": "cables", "device": "array_gripper", "set": opened, "hold_s": 0.3},
             {"type": "move_mount", "device": "rigid_arm", "position_m": [0.3, 0.0, 0.45], "speed_m_s": 0.25},
             {"type": "move_mount", "device": "rigid_arm", "position_m": [0.3, 0.0, flange_m],
              "speed_m_s": 0.25},
             {"type": "wait", "duration_s": 0.2}]
    with WatchedFleet(gripper_configs(), watch="pot") as fleet:
        result = run(fleet, *steps, scene=[pot])
    assert result.outcome == "success", result.reason
    samples = np.array(fleet.samples)
    assert samples[-1, 5] == pytest.approx(flange_m, abs=0.005)  # the mount got there
    peak_contact_n = samples[:, 6].max()
    if height == "mission's":
        assert flange_m >= rim_m + 0.05  # the rim, and the open arms' 50-59 mm below the flange
        assert peak_contact_n == 0.0
    else:
        assert peak_contact_n > 10.0
