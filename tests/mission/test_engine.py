"""The mission engine on a local ideal fleet: outcomes, timeouts, retries, on_failure, repeat, safety."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from spirob_fleet.cable.models import CableMode
from spirob_fleet.mission.context import MissionError
from spirob_fleet.mission.engine import RESULT_FILE, MissionEngine
from tests.mission.conftest import mission

ACTIVATE = {"type": "activate", "devices": ["planar_arm"]}


def _pull(speed: str = "-2 cm/s", hold: str = "0.2 s") -> dict:
    return {
        "type": "cables",
        "device": "planar_arm",
        "set": [{"cable": "left", "mode": "speed", "setpoint": speed}],
        "hold_s": hold,
    }


def test_a_mission_moves_the_cables_and_records_measured_values(ideal_fleet, tmp_path: Path) -> None:
    spec = mission(
        ACTIVATE,
        _pull(),
        {
            "type": "wait",
            "timeout_s": 3,
            "until": {"device": "planar_arm", "cable": "left", "field": "length_m", "below": -0.01},
        },
    )
    result = MissionEngine(spec, ideal_fleet, run_dir=tmp_path).run()
    assert result.outcome == "success"
    wait = result.records("wait")[0]
    assert wait.measured["length_m"] < -0.01
    assert ideal_fleet.state("planar_arm").cables[0].length_m < -0.01
    saved = json.loads((tmp_path / RESULT_FILE).read_text())
    assert saved["outcome"] == "success" and [s["type"] for s in saved["steps"]] == [
        "activate",
        "cables",
        "wait",
    ]


def test_a_timeout_fails_the_mission_and_makes_driven_devices_safe(ideal_fleet, tmp_path: Path) -> None:
    never = {
        "type": "wait",
        "timeout_s": 0.3,
        "until": {"device": "planar_arm", "cable": "left", "field": "length_m", "below": -5.0},
    }
    result = MissionEngine(
        spec := mission(ACTIVATE, _pull("-1 cm/s", "0"), never), ideal_fleet, run_dir=tmp_path
    ).run()
    assert spec.name == "t"
    assert result.outcome == "failure"
    assert result.records("wait")[0].status == "timeout"
    assert "planar_arm" in result.extra["made_safe"]
    ideal_fleet.sleep(0.01)
    state = ideal_fleet.state("planar_arm")
    assert state.modes[0] is CableMode.POSITION  # the device's safe action is hold
    held = state.cables[0].length_m
    ideal_fleet.sleep(0.5)
    assert ideal_fleet.state("planar_arm").cables[0].length_m == pytest.approx(held, abs=1e-3)


def test_retries_then_skip_lets_the_mission_go_on(ideal_fleet) -> None:
    flaky = {
        "type": "wait",
        "name": "flaky",
        "timeout_s": 0.1,
        "retries": 2,
        "on_failure": "skip",
        "until": {"device": "planar_arm", "field": "tension_n", "above": 1e6},
    }
    result = MissionEngine(mission(ACTIVATE, flaky, {"type": "wait", "duration_s": 0.05}), ideal_fleet).run()
    assert result.outcome == "success"
    rec = result.records("wait")[0]
    assert rec.attempts == 3 and rec.status == "timeout" and rec.measured["skipped"] is True


def test_a_recovery_sequence_runs_before_the_abort(ideal_fleet) -> None:
    failing = {
        "type": "wait",
        "timeout_s": 0.1,
        "until": {"device": "planar_arm", "field": "tension_n", "above": 1e6},
        "on_failure": {
            "recover": [{"type": "safe", "devices": ["planar_arm"], "action": "relax"}],
            "then": "abort",
        },
    }
    result = MissionEngine(
        mission(ACTIVATE, _pull(hold="0"), failing, {"type": "wait", "duration_s": 1}), ideal_fleet
    ).run()
    assert result.outcome == "failure"
    rec = result.records("wait")[0]
    assert rec.measured["recovered"] is True and rec.recovery.status == "success"
    assert [r.status for r in result.records("wait")][1:] in ([], ["pending"], ["aborted"])


def test_a_command_out_of_range_fails_its_step_with_the_typed_code(ideal_fleet) -> None:
    result = MissionEngine(mission(ACTIVATE, _pull("-5 m/s")), ideal_fleet).run()
    rec = result.records("cables")[0]
    assert result.outcome == "failure" and rec.measured["error_code"] == "out_of_range"
    assert "outside" in rec.message


def test_repeat_over_items_reports_a_success_rate_per_item(ideal_fleet) -> None:
    body = [{"type": "wait", "name": "w_${item}", "duration_s": 0.01}]
    result = MissionEngine(
        mission({"type": "repeat", "over": ["cup", "egg"], "times_each": 2, "steps": body}), ideal_fleet
    ).run()
    rep = result.records("repeat")[0]
    assert rep.measured["cycles"] == 4 and rep.measured["success_rate"] == {"cup": 1.0, "egg": 1.0}
    assert [c.name for c in rep.children] == ["cup", "cup#1", "egg", "egg#1"]
    assert {r.name for r in result.records("wait")} == {"w_cup", "w_egg"}


def _wait_on(cable: str) -> dict:
    """Holds at once on a planar_arm cable (tension above -1 N); on a cable it does not have it fails."""
    return {"type": "wait", "name": "on ${item}", "timeout_s": 0.2,
            "until": {"device": "planar_arm", "cable": cable, "field": "tension_n", "above": -1.0}}


def test_repeat_until_success_skips_past_a_failed_cycle_and_stops_at_the_first_success(ideal_fleet) -> None:
    rep_step = {"type": "repeat", "name": "try", "over": ["nowhere", "left", "elsewhere"],
                "until": "success", "steps": [_wait_on("${item}")]}
    result = MissionEngine(mission(ACTIVATE, rep_step), ideal_fleet).run()
    assert result.outcome == "success", result.reason
    rep = result.records("repeat")[0]
    assert [c.name for c in rep.children] == ["nowhere", "left"]  # "elsewhere" never ran
    assert [c.status for c in rep.children] == ["failure", "success"]
    assert rep.measured["succeeded_item"] == "left"
    assert "1 failed before it" in rep.message


def test_repeat_until_success_fails_when_no_cycle_succeeded(ideal_fleet) -> None:
    rep_step = {"type": "repeat", "name": "try", "over": ["nowhere", "elsewhere"], "until": "success",
                "steps": [_wait_on("${item}")]}
    result = MissionEngine(mission(ACTIVATE, rep_step), ideal_fleet).run()
    assert result.outcome == "failure"
    rep = result.records("repeat")[0]
    assert [c.status for c in rep.children] == ["failure", "failure"]
    assert rep.message == "no cycle succeeded (2 tried)"
    assert rep.measured["overall_success_rate"] == 0.0


def test_repeat_without_until_still_stops_at_a_failed_cycle(ideal_fleet) -> None:
    rep_step = {"type": "repeat", "name": "try", "over": ["nowhere", "left"],
                "steps": [_wait_on("${item}")]}
    result = MissionEngine(mission(ACTIVATE, rep_step), ideal_fleet).run()
    assert result.outcome == "failure"
    assert [c.name for c in result.records("repeat")[0].children] == ["nowhere"]


def test_parallel_fails_as_soon_as_one_branch_fails(ideal_fleet) -> None:
    slow = {"type": "wait", "name": "slow", "duration_s": 5}
    bad = {
        "type": "wait",
        "name": "bad",
        "timeout_s": 0.1,
        "until": {"device": "planar_arm", "field": "tension_n", "above": 1e6},
    }
    result = MissionEngine(mission({"type": "parallel", "steps": [slow, bad]}), ideal_fleet).run()
    assert result.outcome == "failure" and result.duration_s < 1.0
    assert {r.name: r.status for r in result.records("wait")} == {"slow": "aborted", "bad": "timeout"}


def test_a_mount_move_waits_until_it_is_there(ideal_fleet) -> None:
    spec = mission(
        {"type": "activate", "devices": ["rigid_arm"]},
        {"type": "move_mount", "device": "rigid_arm", "position_m": [0.3, 0.1, 0.4], "speed_m_s": 0.25},
    )
    result = MissionEngine(spec, ideal_fleet).run()
    assert result.outcome == "success"
    assert result.records("move_mount")[0].measured["position_error_m"] < 0.005
    assert ideal_fleet.state("rigid_arm").position_m == pytest.approx((0.3, 0.1, 0.4), abs=0.005)


def test_a_device_lost_mid_mission_ends_it_cleanly(ideal_fleet, tmp_path: Path) -> None:
    spec = mission(
        {"type": "activate", "devices": ["planar_arm", "rigid_arm"]},
        _pull(hold="0"),
        {"type": "move_mount", "device": "rigid_arm", "position_m": [0.2, 0.0, 0.5]},
        {"type": "wait", "duration_s": 10},
    )
    engine = MissionEngine(spec, ideal_fleet, run_dir=tmp_path)
    ideal_fleet.on_device_lost(lambda d: None)
    kill_at = {"t": 0.5}
    original_sleep = ideal_fleet.sleep

    def sleep(dt: float) -> None:  # the rigid arm's agent dies half a second into the mission
        original_sleep(dt)
        if "rigid_arm" in ideal_fleet.backends and ideal_fleet.now_s() >= kill_at["t"]:
            ideal_fleet.kill("rigid_arm")

    ideal_fleet.sleep = sleep
    result = engine.run()
    assert result.outcome == "aborted" and "rigid_arm lost" in result.reason
    assert result.duration_s < 1.0
    assert result.extra["made_safe"] == ["planar_arm"]
    saved = json.loads((tmp_path / RESULT_FILE).read_text())
    assert saved["lost_devices"] == ["rigid_arm"] and saved["outcome"] == "aborted"


def test_a_mission_naming_a_missing_device_does_not_start(ideal_fleet, tmp_path: Path) -> None:
    spec = mission({"type": "activate", "devices": ["drone_arm"]})
    with pytest.raises(MissionError, match="drone_arm"):
        MissionEngine(spec, ideal_fleet, run_dir=tmp_path, preflight_timeout_s=0.1).run()
    assert json.loads((tmp_path / RESULT_FILE).read_text())["outcome"] == "failure"


def test_pause_holds_the_devices_and_resume_goes_on(ideal_fleet) -> None:
    spec = mission(ACTIVATE, _pull("-2 cm/s", "1.0 s"))
    engine = MissionEngine(spec, ideal_fleet)
    original_sleep = ideal_fleet.sleep
    seen = {}

    def sleep(dt: float) -> None:
        original_sleep(dt)
        t = ideal_fleet.now_s()
        if 0.3 <= t < 0.31:
            engine.pause()
        if engine.state == "paused" and "paused_at" not in seen:
            seen["paused_at"] = ideal_fleet.state("planar_arm").cables[0].length_m
        if t >= 1.3 and engine.state == "paused":
            seen["after_pause"] = ideal_fleet.state("planar_arm").cables[0].length_m
            engine.resume()

    ideal_fleet.sleep = sleep
    result = engine.run()
    assert result.outcome == "success"
    assert seen["after_pause"] == pytest.approx(seen["paused_at"], abs=2e-3)  # held while paused
    assert ideal_fleet.state("planar_arm").cables[0].length_m < seen["after_pause"] - 0.005  # moved again


def test_a_wait_on_a_cable_the_device_lacks_fails_its_step_with_the_cables_it_has(ideal_fleet) -> None:
    result = MissionEngine(mission(ACTIVATE, _wait_on("thumb")), ideal_fleet).run()
    assert result.outcome == "failure"
    rec = result.records("wait")[0]
    assert rec.status == "failure" and "no cable 'thumb' (cables: left, right)" in rec.message


class _StopsTheArmAfterTheTrigger:
    """Observer: when the `trigger` wait ends, the arm's agent makes it safe (as its watchdog would)."""

    def __init__(self, fleet) -> None:
        self.fleet = fleet

    def step_started(self, record) -> None:
        pass

    def step_finished(self, record) -> None:
        if record.name == "trigger":
            self.fleet.backends["planar_arm"].deactivate()

    def message(self, text: str) -> None:
        pass


def test_a_device_stopped_under_a_step_fails_it_at_once_not_at_its_timeout(ideal_fleet) -> None:
    pull = {**_pull(hold="5 s"), "name": "pull", "timeout_s": 30}
    trigger = {"type": "wait", "name": "trigger", "duration_s": 0.3}
    spec = mission(ACTIVATE, {"type": "parallel", "steps": [pull, trigger]})
    result = MissionEngine(spec, ideal_fleet, observers=[_StopsTheArmAfterTheTrigger(ideal_fleet)]).run()
    assert result.outcome == "failure"
    rec = result.records("cables")[0]
    assert "planar_arm stopped under the step: it is inactive" in rec.message
    assert rec.duration_s < 1.0  # not the 5 s hold, nor the 30 s timeout


def test_every_step_type_a_mission_file_may_name_has_exactly_the_behaviour_build_names() -> None:
    """One list: the spec's step types (less the composites) are the keys of `build.leaves()`, and a
    new step type without a behaviour (or a behaviour for no step type) fails here, not in a run."""
    import typing

    from spirob_fleet.mission.build import leaves
    from spirob_fleet.mission.spec import Step

    union = typing.get_args(Step)[0]
    types = {model.model_fields["type"].default for model in typing.get_args(union)}
    assert types - {"sequence", "parallel", "repeat"} == set(leaves())
