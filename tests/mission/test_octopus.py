"""The octopus grasp and the contact calibration on the MuJoCo planar arm (LocalFleet, simulated time)."""

from __future__ import annotations

import json
import math
import re
import threading
from pathlib import Path
from typing import Any

import pytest

from spirob_fleet.mission.calibration import CalibrationError, CalibrationStore
from spirob_fleet.mission.engine import MissionEngine
from spirob_fleet.mission.local import LocalFleet
from spirob_fleet.mission.strategies.octopus_map import CALIBRATION_KEY as F1_MAP_KEY
from spirob_fleet.mission.strategies.octopus_rule import (
    RISE_FLOOR_A,
    RISE_GAP_S,
    RISE_WINDOW_S,
    Coefficients,
    RiseTracker,
    Threshold,
    fit_coefficients,
    fit_coefficients_to_sweep,
    fit_threshold_line,
)
from tests.mission.conftest import DEVICES, LoggingFleet, mission

ARM = "planar_arm"
CUP_XY = (0.32 * math.cos(math.radians(20)), 0.32 * math.sin(math.radians(20)))  # a benchmark position
GRASP = {"type": "octopus_grasp", "device": ARM, "contact_current_a": 0.35, "timeout_s": 40}


def run(
    steps: list[dict],
    scene: list[dict] | None = None,
    store: CalibrationStore | None = None,
    fleet_cls: type = LocalFleet,
) -> tuple[Any, Any]:
    spec = mission(
        {"type": "activate", "devices": [ARM]}, *steps, **({"scene": {ARM: scene}} if scene else {})
    )
    fleet = fleet_cls.from_files([DEVICES / "planar_arm.yaml"])
    try:
        result = MissionEngine(spec, fleet, calibration=store.get if store else None).run()
    finally:
        fleet.close()
    return result, fleet


def cup(fixed: bool = True) -> dict:
    return {
        "kind": "cylinder",
        "name": "cup",
        "diameter_m": 0.05,
        "height_m": 0.1,
        "position_m": [*CUP_XY, 0.05],
        "fixed": fixed,
    }


CALIBRATE = {
    "type": "calibrate_contact",
    "device": ARM,
    "runs": 5,
    "margin": 1.02,
    "target": {"p_m": 0.3, "alpha_rad": 0.3},
}  # as missions/calibrate_contact.yaml


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory) -> tuple[Any, CalibrationStore]:
    """The calibrate_contact step run once (3 no-contact reaches) into a fresh calibration store."""
    store = CalibrationStore(tmp_path_factory.mktemp("calibration"))
    result, _ = run([CALIBRATE], store=store)
    return result, store


CUP_POSITIONS = ((0.32, 20.0), (0.26, 14.0), (0.29, 22.0), (0.34, 12.0), (0.24, 18.0))
"""(p m, α deg) inside the mapped graspable area of a 50 mm cylinder (benchmarks/graspable_area.py)."""
MIN_HELD = 4
"""A grasp is one chaotic contact history: the tests ask for a rate, at least 4 of the 5 held."""


@pytest.fixture(scope="module")
def grasp_runs(calibrated) -> list[tuple[Any, LoggingFleet]]:
    """Grasps of a 50 mm cylinder held in place at CUP_POSITIONS (calibrated threshold), commands logged."""
    step = {k: v for k, v in GRASP.items() if k != "contact_current_a"}
    runs = []
    for p, a in CUP_POSITIONS:
        obj = {**cup(), "position_m": [p * math.cos(math.radians(a)), p * math.sin(math.radians(a)), 0.05]}
        runs.append(
            run([{**step, "target": {"object": "cup"}}], [obj], store=calibrated[1], fleet_cls=LoggingFleet)
        )
    return runs


@pytest.fixture(scope="module")
def grasp_run(grasp_runs) -> tuple[Any, LoggingFleet]:
    """The first of grasp_runs that held (there is one when the rate test passes)."""
    held = [r for r in grasp_runs if r[0].outcome == "success"]
    assert held, [r[0].reason for r in grasp_runs]
    return held[0]


def phase_times(measured: dict) -> dict[str, float]:
    return {p["phase"]: p["t_s"] for p in measured["phases"]}


def test_grasps_of_a_50mm_cylinder_hold_in_at_least_4_of_5_positions(grasp_runs) -> None:
    held = [r for r, _ in grasp_runs if r.outcome == "success"]
    assert len(held) >= MIN_HELD, [r.reason for r, _ in grasp_runs]
    for result in held:  # what every held grasp shows: contact through the hold, at the grasp tension
        m = result.records("octopus_grasp")[0].measured
        assert m["grasp_held"] is True and m["hold_contact_fraction"] >= 0.9 and m["held_by"] == "scene: held"
        assert m["hold_contact_force_n"] > 1.0
        assert m["hold_mean_tension_n"] == pytest.approx(30.0, abs=1.5)
        assert m["peak_tension_n"]["reach"] >= 29.0


def test_contact_is_detected_after_the_real_touch_and_within_1s_in_4_of_5(grasp_runs) -> None:
    lags = []
    for result, _ in grasp_runs:
        m = result.records("octopus_grasp")[0].measured
        assert m["threshold_from"] == "calibration" and "contact_time_s" in m, result.reason
        assert m["contact_current_a"] > m["contact_threshold_at_contact_a"] > 0.05
        # the scene's ground truth: never before the arm touched (no false contact) …
        assert m["scene_first_touch_s"] <= m["contact_time_s"]
        lags.append(m["contact_time_s"] - m["scene_first_touch_s"])
    # … and mostly within a second (2 cm of pull); a grazing first touch can take longer
    assert sum(lag <= 1.0 for lag in lags) >= MIN_HELD, lags


def test_no_contact_is_detected_without_an_object(calibrated) -> None:
    p = math.hypot(*CUP_XY)
    target = {"p_m": p, "alpha_rad": math.atan2(CUP_XY[1], CUP_XY[0])}
    step = {k: v for k, v in GRASP.items() if k != "contact_current_a"}
    result, _ = run([{**step, "target": target}], store=calibrated[1])
    rec = result.records("octopus_grasp")[0]
    assert result.outcome == "failure" and rec.status == "failure"
    assert "no contact after pulling the reaching cable 16.0 cm" in rec.message
    assert rec.measured["threshold_from"] == "calibration"
    assert "contact_current_a" not in rec.measured and rec.measured["final_phase"] == "reaching"


FREE_POSITIONS = ((0.316, 14.5), (0.281, 25.7), (0.293, 22.0))
"""(p m, α deg) in the mapped area of a 90 mm cylinder, where a free one is dragged towards the base."""


def test_a_free_object_dragged_towards_the_base_is_held_once_it_settles_in_2_of_3(calibrated) -> None:
    """A free 90 mm cylinder (0.32 kg at 500 kg/m³) is pulled along the table towards the base while
    the grasp closes on it: the hold check waits for the reaching cable to stop creeping, then judges."""
    step = {k: v for k, v in GRASP.items() if k != "contact_current_a"}
    measured = []
    for p, a in FREE_POSITIONS:
        xy = [p * math.cos(math.radians(a)), p * math.sin(math.radians(a)), 0.05]
        obj = {**cup(fixed=False), "diameter_m": 0.09, "position_m": xy}
        result, _ = run([{**step, "target": {"object": "cup"}}], [obj], store=calibrated[1])
        rec = result.records("octopus_grasp")[0]
        measured.append((rec.status, rec.measured))
    held = [m for status, m in measured if status == "success"]
    assert len(held) >= 2, [(s, m.get("final_phase")) for s, m in measured]
    for m in held:
        assert m["grasp_held"] is True and m["hold_drift_m"] <= 0.01
        assert m["object_towards_base_m"] > 0.05  # the transfer dragged it in
        assert 0.0 <= m["hold_settle_s"] <= 4.0 + 0.05


FALSE_TOUCH = {**GRASP, "contact_current_a": 0.001, "grasp_tension_n": 20.0}
"""A threshold under the sensor's noise: "contact" at once, then wrap and grasp on nothing."""


def test_a_grasp_the_cables_accept_and_the_scene_does_not_hold_is_a_failure(tmp_path: Path) -> None:
    far = {**cup(), "position_m": [0.42 * math.cos(0.7), 0.42 * math.sin(0.7), 0.05]}  # beyond the arm
    result, _ = run([{**FALSE_TOUCH, "target": {"object": "cup"}}], [far], store=CalibrationStore(tmp_path))
    rec = result.records("octopus_grasp")[0]
    m = rec.measured
    # the cables alone would pass it (tension held, no creep, no empty-grasp calibration to compare)
    assert m["hold_mean_tension_n"] >= 0.8 * 20.0 and m["hold_drift_m"] <= 0.01
    assert m["grasp_held"] is False and m["hold_contact_fraction"] == 0.0
    assert result.outcome == "failure" and rec.status == "failure"
    assert "the scene says nothing is held" in rec.message


def test_without_a_scene_the_cables_alone_refuse_a_grasp_on_nothing(calibrated) -> None:
    """As on hardware: no scene to ask; the grasping cable curls the arm on itself, which the cables see
    (no grasp tension within MAX_GRASP_PULL_M, or a length as curled as the calibrated empty grasp)."""
    step = {**FALSE_TOUCH, "grasp_tension_n": 30.0}  # the calibrated empty grasp's tension
    result, _ = run([{**step, "target": {"p_m": 0.3, "alpha_rad": 0.3}}], store=calibrated[1])
    rec = result.records("octopus_grasp")[0]
    assert result.outcome == "failure" and "grasp_held" not in rec.measured
    assert re.search("nothing (is )?in the grasp", rec.message), rec.message


def test_phases_happen_in_order_with_the_right_cable_modes(grasp_run) -> None:
    result, fleet = grasp_run
    m = result.records("octopus_grasp")[0].measured
    times = phase_times(m)
    assert list(times) == ["packing", "reaching", "wrapping", "grasping", "holding"]
    assert list(times.values()) == sorted(times.values())
    t0 = result.records("octopus_grasp")[0].started_s
    assert times["wrapping"] == pytest.approx(m["contact_time_s"], abs=1e-9)

    def sent_in(phase: str, cable: int) -> list[dict]:
        names = list(times)
        start = t0 + times[phase]
        end = t0 + times[names[names.index(phase) + 1]] if phase != names[-1] else math.inf
        return [c for t, c in fleet.sent if start - 1e-9 <= t < end - 1e-9 and c["cable"] == cable]

    hold, reach = 0, 1
    assert {(c["mode"], c["setpoint"]) for c in sent_in("packing", hold)} == {("force", 15.0)}
    assert {c["mode"] for c in sent_in("packing", reach)} == {"force"}
    assert {(c["mode"], c["setpoint"]) for c in sent_in("reaching", hold)} == {("force", m["f1_n"])}
    assert {(c["mode"], c["setpoint"]) for c in sent_in("reaching", reach)} == {("speed", -0.02)}
    wrap_hold = [c["setpoint"] for c in sent_in("wrapping", hold)]
    assert wrap_hold[0] == pytest.approx(m["f1_n"]) and wrap_hold == sorted(wrap_hold, reverse=True)
    assert wrap_hold[-1] < 0.1 * m["f1_n"]  # ramped down to (nearly) zero torque
    assert {c["mode"] for c in sent_in("wrapping", reach)} == {"force"}
    assert {c["mode"] for c in sent_in("grasping", hold)} == {"relaxed"}
    assert {(c["mode"], c["setpoint"]) for c in sent_in("grasping", reach)} == {("speed", -0.02)}
    assert {(c["mode"], c["setpoint"]) for c in sent_in("holding", reach)} == {("force", 30.0)}


def test_a_wrap_speed_wraps_with_the_reaching_cable_pulled_at_that_speed(calibrated) -> None:
    """`wrap_speed_m_s` swaps the paper's wrap (reaching cable held at its contact tension) for a pull at
    that speed; every other phase keeps its commands."""
    step = {k: v for k, v in GRASP.items() if k != "contact_current_a"}
    result, fleet = run(
        [{**step, "wrap_speed_m_s": 0.01, "target": {"object": "cup"}}],
        [cup()],
        store=calibrated[1],
        fleet_cls=LoggingFleet,
    )
    rec = result.records("octopus_grasp")[0]
    times = phase_times(rec.measured)
    assert "wrapping" in times, rec.message
    start = rec.started_s + times["wrapping"]
    later = [t for t in times.values() if t > times["wrapping"]]
    end = rec.started_s + min(later) if later else math.inf
    wrap_reach = {(c["mode"], c["setpoint"]) for t, c in fleet.sent if start - 1e-9 <= t < end - 1e-9
                  and c["cable"] == 1}
    assert wrap_reach == {("speed", -0.01)}


def test_f1_follows_the_rule_and_the_holding_cable_holds_it() -> None:
    c0, c1, c2 = 12.0, 10.0, 4.0
    p, alpha = 0.3, 0.35
    step = {
        **GRASP,
        "c0": c0,
        "c1": c1,
        "c2": c2,
        "target": {"p_m": p, "alpha_rad": alpha},
        "max_reach_length_m": 0.05,
    }
    result, fleet = run([step], fleet_cls=LoggingFleet)
    m = result.records("octopus_grasp")[0].measured
    assert m["f1_n"] == pytest.approx(-c1 * p + c2 * alpha + c0) and m["coefficients_from"] == "step"
    assert ("force", m["f1_n"]) in {(c["mode"], c["setpoint"]) for _, c in fleet.sent if c["cable"] == 0}
    assert [a["f1_n"] for a in m["attempts"]] == [m["f1_n"]]
    # the rule itself: coefficients from the calibration when the step has none, floored at 2 N
    assert Coefficients(14.0, 13.0, 5.0, "paper").f1_n(0.3, 0.5) == pytest.approx(12.6)
    assert Coefficients(1.0, 13.0, 0.0, "x").f1_n(0.4, 0.0) == 2.0
    assert fit_coefficients(
        [(0.2, 0.0, 11.4), (0.3, 0.2, 11.1), (0.4, 0.5, 11.3), (0.3, 0.0, 10.1)]
    ) == pytest.approx((14.0, 13.0, 5.0))


def test_a_grasp_the_cables_say_missed_is_tried_again_with_the_next_f1_the_map_says_grasped(
    tmp_path: Path,
) -> None:
    """No contact (nothing to touch, a threshold no reach crosses): the map's best F1⁰ misses, the arm
    packs and reaches again with the next F1⁰ that grasped around the object on the map (15 N missed
    there: never tried); each attempt is recorded with its own outcome and figures, and the step fails
    naming every F1⁰ it tried. The linear rule tries once."""
    store = CalibrationStore(tmp_path)
    points = [[0.05, 0.28, 0.10, [20.0, 10.0, 5.0], [5.0, 10.0, 15.0, 20.0]],
              [0.05, 0.30, 0.10, [20.0, 10.0], [10.0, 15.0, 20.0]]]
    store.update(ARM, {F1_MAP_KEY: {"source": "test", "points": points}})
    step = {**GRASP, "contact_current_a": 5.0, "target": {"p_m": 0.3, "alpha_rad": 0.35},
            "object_size_m": 0.05, "attempts": 4, "timeout_s": 90}
    result, fleet = run([step], store=store, fleet_cls=LoggingFleet)
    rec = result.records("octopus_grasp")[0]
    m = rec.measured
    assert rec.status == "failure" and rec.attempts == 1  # one step attempt; the retries are the grasp's
    assert [a["f1_n"] for a in m["attempts"]] == [20.0, 10.0, 5.0] == m["f1_candidates_n"]
    assert all(a["outcome"].startswith("no contact") and a["reach_length_m"] > 0.15 for a in m["attempts"])
    assert "3 grasps missed (F1⁰ = 20, 10, 5 N)" in rec.message
    holding = [c["setpoint"] for _, c in fleet.sent if c["cable"] == 0 and c["mode"] == "force"]
    assert [f for f in dict.fromkeys(holding) if f in (5.0, 10.0, 20.0)] == [20.0, 10.0, 5.0]  # 15: packing
    assert [ph["attempt"] for ph in m["phases"] if ph["phase"] == "packing"] == [1, 2, 3]

    linear = {**step, "c0": 12.0, "c1": 0.0, "c2": 0.0}
    result, _ = run([linear], store=store)
    m = result.records("octopus_grasp")[0].measured
    assert [a["f1_n"] for a in m["attempts"]] == [12.0] == m["f1_candidates_n"]


class PauseDuring:
    """Pauses the engine when the grasp enters `phase` and resumes it shortly after (from a thread)."""

    def __init__(self, phase: str) -> None:
        self.phase, self.engine, self.paused, self.messages = phase, None, False, []

    def step_started(self, record: Any) -> None:
        pass

    def step_finished(self, record: Any) -> None:
        pass

    def message(self, text: str) -> None:
        self.messages.append(text)
        if text.endswith(f"octopus_grasp: {self.phase}") and not self.paused:
            self.paused = True
            self.engine.pause()
            threading.Timer(0.3, self.engine.resume).start()


@pytest.mark.parametrize("phase", ["reaching", "grasping"])
def test_a_pause_resumes_the_grasp(calibrated, phase: str) -> None:
    step = {k: v for k, v in GRASP.items() if k != "contact_current_a"}
    spec = mission(
        {"type": "activate", "devices": [ARM]}, {**step, "target": {"object": "cup"}}, scene={ARM: [cup()]}
    )
    pauser = PauseDuring(phase)
    with LocalFleet.from_files([DEVICES / "planar_arm.yaml"]) as fleet:
        engine = MissionEngine(spec, fleet, observers=[pauser], calibration=calibrated[1].get)
        pauser.engine = engine
        result = engine.run()
        paused_s = engine.ctx.paused_total_s
    m = result.records("octopus_grasp")[0].measured
    assert pauser.paused and paused_s > 0.0 and "resumed" in pauser.messages
    assert result.outcome == "success", result.reason
    assert m["grasp_held"] is True
    assert [p["phase"] for p in m["phases"]] == ["packing", "reaching", "wrapping", "grasping", "holding"]
    assert m["wrapping_s"] == pytest.approx(1.5, abs=0.05)  # paused time is not part of any phase


def test_profile_threshold_follows_the_pull_and_the_holding_tension() -> None:
    t = Threshold(
        0.5, 0.0, 10.0, "calibration", 1.1, (0.0, 0.05, 0.1), (8.0, 12.0), ((0.1, 0.2, 0.3), (0.2, 0.3, 0.5))
    )
    assert t.at(8.0, 0.05) == pytest.approx(1.1 * 0.2 + 0.02)
    assert t.at(10.0, 0.1) == pytest.approx(1.1 * 0.4 + 0.02)  # halfway between the two runs
    assert t.at(14.0, 0.0) == pytest.approx(1.1 * 0.25 + 0.02)  # extrapolated above the calibrated F1⁰
    assert t.at(10.0) == 0.5  # without a pull: the single threshold
    # below the calibrated F1⁰: the lowest run's profile, never extrapolated down (it went under zero)
    assert t.at(2.0, 0.05) == t.at(8.0, 0.05) > 0
    assert Threshold(0.3, 0.01, 10.0, "x").at(12.0, 0.07) == pytest.approx(0.32)


def test_calibration_runs_at_the_same_f1_count_as_one_with_their_largest_current() -> None:
    """The calibration goes round the map's F1⁰ more than once: two runs at 10 N make one profile row,
    the larger current at each pull (each run's current differs where the unloaded arm jumps)."""
    t = fit_threshold_line([5.0, 10.0, 10.0], [0.2, 0.4, 0.5], 1.0,
                           [(0.1, 0.2), (0.3, 0.5), (0.4, 0.3)])
    assert t.profile_f1_n == (5.0, 10.0) and t.profile_current_a == ((0.1, 0.2), (0.4, 0.5))
    assert t.at(10.0, 0.0) == pytest.approx(0.4 + 0.02) and t.at(10.0, 0.005) == pytest.approx(0.5 + 0.02)
    assert t.at(7.5, 0.0) == pytest.approx(0.25 + 0.02)  # halfway, between distinct F1⁰ only


def test_the_coverage_fit_puts_f1_inside_each_successful_range() -> None:
    tried = [4.0, 8.0, 12.0, 16.0]
    rows = [(0.3, 0.1, tried, [4.0, 8.0]), (0.3, 0.5, tried, [12.0, 16.0]), (0.3, 0.3, tried, [8.0, 12.0])]
    (c0, c1, c2), covered = fit_coefficients_to_sweep(rows)
    assert covered == 3 and c2 > 0  # a larger α needs a larger F1⁰ here, as in the paper
    for p, alpha, _, good in rows:
        assert min(good) <= Coefficients(c0, c1, c2, "fit").f1_n(p, alpha) <= max(good)


def test_a_missing_threshold_is_a_clear_error(tmp_path: Path) -> None:
    step = {k: v for k, v in GRASP.items() if k != "contact_current_a"}
    result, _ = run([{**step, "target": {"object": "cup"}}], [cup()], store=CalibrationStore(tmp_path))
    rec = result.records("octopus_grasp")[0]
    assert result.outcome == "failure" and rec.measured["error"] == "ThresholdMissing"
    assert "no contact-current threshold" in rec.message and rec.duration_s < 0.1


def test_calibration_stores_a_threshold_over_the_no_contact_current(calibrated) -> None:
    result, store = calibrated
    assert result.outcome == "success", result.reason
    cal = json.loads(store.path(ARM).read_text())
    peaks, f1s = cal["contact_runs_peak_current_a"], cal["contact_runs_f1_n"]
    assert len(peaks) == 5 and all(0.05 < p < 2.0 for p in peaks)
    assert f1s == sorted(f1s) and f1s[-1] - f1s[0] == pytest.approx(8.0)
    assert peaks[-1] > peaks[0]  # more holding tension, more reaching current
    assert cal["contact_current_a"] >= 1.1 * max(peaks) - 1e-9 or cal["contact_current_slope_a_per_n"] > 0
    threshold = Threshold.from_calibration(cal)
    for k, f1 in enumerate(f1s):  # every run's no-contact current stays under its threshold
        for i, current in enumerate(cal["contact_profile_current_a"][k]):
            assert current < threshold.at(f1, i * 0.005)
    assert cal["empty_grasp_length_m"] < -0.05  # with nothing in it the arm curls on itself
    assert rec_message(result).startswith("threshold ")
    rises = cal["contact_rise_profile_a"]  # each run's largest no-contact rise, bin by bin over the pull
    assert cal["contact_rise_profile_f1_n"] == f1s and len(rises) == len(f1s)
    for row in rises:
        assert len(row) == len(cal["contact_profile_current_a"][0]) and all(0.0 <= r < 0.5 for r in row)
    assert threshold.rise_at(0.05) >= RISE_FLOOR_A


def test_the_rise_is_the_current_over_its_own_recent_course() -> None:
    tracker, dt = RiseTracker(), 0.01
    n_fill = round((RISE_WINDOW_S + RISE_GAP_S) / dt)
    rises = [tracker.rise_a(k * dt, 0.2 + 0.5 * k * dt) for k in range(n_fill + 20)]
    assert rises[0] is None and all(r is not None for r in rises[n_fill + 1 :])
    assert max(abs(r) for r in rises[n_fill + 1 :]) < 1e-6  # a steadily climbing current is no touch
    t = (n_fill + 20) * dt
    assert tracker.rise_a(t, 0.2 + 0.5 * t + 0.03) == pytest.approx(0.03, abs=1e-6)  # a step is


def test_the_rise_threshold_follows_the_pull_and_is_off_without_a_profile() -> None:
    t = Threshold(0.5, 0.0, 10.0, "calibration", 1.1, rise_profile_a=(0.1, 0.0, 0.02))
    assert t.rise_at(0.0) == pytest.approx(1.1 * 0.1 + RISE_FLOOR_A)
    assert t.rise_at(0.0075) == pytest.approx(1.1 * 0.01 + RISE_FLOOR_A)
    assert Threshold.from_calibration(t.to_calibration()).rise_at(0.01) == t.rise_at(0.01)
    assert Threshold(0.5, 0.0, 10.0, "step").rise_at(0.05) is None


def test_the_rise_threshold_is_the_largest_rise_of_every_run_at_that_pull() -> None:
    rows = ((0.10, 0.01), (0.01, 0.01), (0.02, 0.03))  # runs at 5, 10 and 15 N (rises per 5 mm bin)
    t = Threshold(0.5, 0.0, 10.0, "calibration", 1.0, rise_profile_a=rows,
                  rise_profile_f1_n=(5.0, 10.0, 15.0))
    assert t.rise_at(0.0) == pytest.approx(0.10 + RISE_FLOOR_A)
    assert t.rise_at(0.005) == pytest.approx(0.03 + RISE_FLOOR_A)
    again = Threshold.from_calibration(t.to_calibration())
    assert again.rise_at(0.0025) == t.rise_at(0.0025) and again.rise_profile_f1_n == (5.0, 10.0, 15.0)
    flat = Threshold.from_calibration({"contact_current_a": 0.5, "contact_rise_profile_a": [0.1, 0.0]})
    assert flat.rise_at(0.0) == pytest.approx(0.1 + RISE_FLOOR_A)  # the older form: one row


def test_calibrated_over_the_maps_f1_a_low_f1_reach_sees_no_touch_in_thin_air(tmp_path: Path) -> None:
    """Calibrated at 11–19 N only, a 5 N reach "touched" 6.5 cm into its pull with nothing there (the
    unloaded arm's current jumps once, 3–6.5 cm in, at a pull that differs from run to run; issue #13).
    The runs now cover what the device's F1⁰ map can choose, so a 5 N reach with nothing to touch goes
    its whole length."""
    store = CalibrationStore(tmp_path)
    points = [[0.05, 0.25, 0.05, [5.0], [5.0, 15.0]], [0.05, 0.30, 0.10, [15.0], [5.0, 15.0]]]
    store.update(ARM, {F1_MAP_KEY: {"source": "test", "points": points}})
    result, _ = run([{**CALIBRATE, "runs": 3}], store=store)
    assert result.outcome == "success", result.reason
    rec = result.records("calibrate_contact")[0]
    assert rec.measured["f1_n"] == [5.0, 15.0, 5.0] and "map" in rec.measured["f1_from"]  # each, then again
    step = {k: v for k, v in GRASP.items() if k != "contact_current_a"}
    reach = {**step, "target": {"p_m": 0.25, "alpha_rad": 0.2}, "c0": 5.0, "c1": 0.0, "c2": 0.0}
    result, _ = run([reach], store=store)
    grasp = result.records("octopus_grasp")[0]
    assert grasp.measured["f1_n"] == 5.0
    assert "no contact after pulling the reaching cable 16.0 cm" in grasp.message, grasp.message


def test_the_calibration_runs_hold_the_given_f1_each_at_least_once_else_spread_over_the_range() -> None:
    from types import SimpleNamespace

    from spirob_fleet.mission.strategies.octopus_calibrate import run_f1s

    coeffs = Coefficients(12.0, 0.0, 0.0, "x")
    step = SimpleNamespace(runs=4, f1_values_n=[30.0, 10.0, 20.0], f1_range_n=None)
    assert run_f1s(step, None, coeffs, 0.3, 0.3)[0] == [10.0, 20.0, 30.0, 10.0]
    step = SimpleNamespace(runs=2, f1_values_n=[30.0, 10.0, 20.0], f1_range_n=None)
    assert run_f1s(step, None, coeffs, 0.3, 0.3)[0] == [10.0, 20.0, 30.0]  # never fewer than the values
    step = SimpleNamespace(runs=3, f1_values_n=None, f1_range_n=(5.0, 15.0))
    assert run_f1s(step, None, coeffs, 0.3, 0.3) == ([5.0, 10.0, 15.0], "the step's f1_range_n")
    step = SimpleNamespace(runs=3, f1_values_n=None, f1_range_n=None)
    assert run_f1s(step, None, coeffs, 0.3, 0.3)[0] == [8.0, 12.0, 16.0]  # the target's F1⁰ ± 4 N


def test_a_calibration_range_given_in_the_step_is_checked() -> None:
    with pytest.raises(ValueError, match="f1_range_n"):
        mission({**CALIBRATE, "f1_range_n": [15.0, 5.0]})
    with pytest.raises(ValueError, match="not both"):
        mission({**CALIBRATE, "f1_range_n": [5.0, 15.0], "f1_values_n": [5.0, 20.0]})
    with pytest.raises(ValueError, match="above 0 N"):
        mission({**CALIBRATE, "f1_values_n": [0.0, 20.0]})


def rec_message(result: Any) -> str:
    return result.records("calibrate_contact")[0].message


def test_calibration_store_writes_atomically_and_rejects_bad_files(tmp_path: Path) -> None:
    store = CalibrationStore(tmp_path)
    assert store.get("planar_arm") == {} and store.devices() == []
    store.update("planar_arm", {"contact_current_a": 0.3})
    merged = store.update("planar_arm", {"c0": 12.0})
    assert merged == {"contact_current_a": 0.3, "c0": 12.0} == store.get("planar_arm")
    assert store.devices() == ["planar_arm"] and not list(tmp_path.glob(".*.tmp"))
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(CalibrationError, match="not valid JSON"):
        store.get("broken")
    (tmp_path / "listy.json").write_text("[1, 2]")
    with pytest.raises(CalibrationError, match="expected a JSON object"):
        store.get("listy")
    with pytest.raises(CalibrationError, match="bad device name"):
        store.get("../etc")
