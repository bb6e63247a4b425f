"""The F1⁰ rule read from the graspable-area map (mission/strategies/octopus_map.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from spirob_fleet.mission.strategies.octopus_map import BadF1Map, MapPoint, MapRule

ROOT = Path(__file__).resolve().parents[2]
AREA = ROOT / "benchmarks" / "results" / "graspable_area.json"


def _rule(*points: tuple[float, float, float, tuple[float, ...]]) -> MapRule:
    return MapRule(tuple(MapPoint(*p) for p in points), "test")


def test_the_f1_is_the_one_most_of_the_nearby_points_grasped_with() -> None:
    rule = _rule((0.05, 0.15, 0.10, (5.0,)), (0.05, 0.16, 0.10, (5.0, 15.0)),
                 (0.05, 0.30, 0.10, (15.0,)), (0.05, 0.31, 0.10, (15.0,)))
    assert rule.f1_n(math.hypot(0.155, 0.10), math.atan2(0.10, 0.155), 0.05) == 5.0
    assert rule.f1_n(math.hypot(0.30, 0.10), math.atan2(0.10, 0.30), 0.05) == 15.0


def test_a_miss_votes_against_its_f1_and_an_untried_f1_says_nothing() -> None:
    """The map's refined points try 15 N first and the rest only after a miss: a point grasped at 15 N
    alone has not shown that 5 N misses there."""
    x, y = 0.20, 0.10
    p, a = math.hypot(x, y), math.atan2(y, x)
    grasped_15_only_tried = MapPoint(0.05, x, y, (15.0,), (15.0,))
    missed_15_grasped_5 = MapPoint(0.05, x + 0.01, y, (5.0,), (5.0, 15.0))
    assert MapRule((grasped_15_only_tried, missed_15_grasped_5), "t").f1_n(p, a, 0.05) == 5.0
    missed_5_grasped_15 = MapPoint(0.05, x + 0.01, y, (15.0,), (5.0, 15.0))
    assert MapRule((grasped_15_only_tried, missed_5_grasped_15), "t").f1_n(p, a, 0.05) == 15.0


def test_an_object_takes_the_map_of_the_nearest_size_in_log_scale_and_the_middle_one_unknown() -> None:
    rule = _rule((0.025, 0.2, 0.1, (5.0,)), (0.05, 0.2, 0.1, (10.0,)), (0.1, 0.2, 0.1, (15.0,)))
    p, a = math.hypot(0.2, 0.1), math.atan2(0.1, 0.2)
    assert [rule.f1_n(p, a, s) for s in (0.02, 0.034, 0.036, 0.07, 0.11)] == [5.0, 5.0, 10.0, 10.0, 15.0]
    assert rule.f1_n(p, a, None) == 10.0


def test_the_calibration_form_round_trips_and_a_broken_one_is_a_typed_error() -> None:
    rule = MapRule((MapPoint(0.05, 0.2, 0.1, (5.0,), (5.0, 15.0)),), "test")
    assert MapRule.from_calibration(json.loads(json.dumps(rule.to_calibration()))) == rule
    old_form = {"points": [[0.05, 0.2, 0.1, [5.0, 15.0]]]}  # grasped F1⁰ only: those were the tried ones
    assert MapRule.from_calibration(old_form).points[0].tried_f1_n == (5.0, 15.0)
    with pytest.raises(BadF1Map, match="not a map"):
        MapRule.from_calibration({"points": [[0.05, 0.2]]})
    with pytest.raises(BadF1Map, match="no grasped point"):
        MapRule.from_calibration({"points": [[0.05, 0.2, 0.1, []]]})


def test_on_the_committed_map_the_rule_is_not_monotone_in_p_as_no_linear_rule_can_follow() -> None:
    """The reason for the map rule: 5 N near the base, 15 N in the middle band, 5 N again at the far edge."""
    area = json.loads(AREA.read_text())
    rule = MapRule.from_area_points(area["points"], "committed map")
    near, middle = rule.f1_n(0.16, math.radians(30), 0.05), rule.f1_n(0.29, math.radians(15), 0.05)
    far = rule.f1_n(0.405, math.radians(6), 0.025)
    assert (near, middle, far) == (5.0, 15.0, 5.0)


NEAR_BASE = ((0.16, 30.0), (0.18, 40.0), (0.15, 45.0))
"""(p m, α deg) in the committed map's near band, where only 5 N grasped a 50 mm cylinder."""


@pytest.fixture(scope="module")
def near_base_runs(tmp_path_factory) -> dict[str, list]:
    """A calibrated arm with the committed map in its calibration: each NEAR_BASE grasp with the map's
    F1⁰ rule, and with the linear rule's constant 15 N (the step's own c0..c2)."""
    from spirob_fleet.mission.calibration import CalibrationStore
    from spirob_fleet.mission.strategies.octopus_map import CALIBRATION_KEY
    from tests.mission.test_octopus import CALIBRATE, GRASP, cup, run

    store = CalibrationStore(tmp_path_factory.mktemp("calibration"))
    assert run([CALIBRATE], store=store)[0].outcome == "success"
    area = json.loads(AREA.read_text())
    rule = MapRule.from_area_points(area["points"], "map")
    store.update("planar_arm", {CALIBRATION_KEY: rule.to_calibration()})
    step = {k: v for k, v in GRASP.items() if k != "contact_current_a"}
    out: dict[str, list] = {"map": [], "linear": []}
    for p, a in NEAR_BASE:
        obj = {**cup(), "position_m": [p * math.cos(math.radians(a)), p * math.sin(math.radians(a)), 0.05]}
        for rule, extra in (("map", {"object_size_m": 0.05}), ("linear", {"c0": 15.0, "c1": 0.0, "c2": 0.0})):
            result, _ = run([{**step, **extra, "target": {"object": "cup"}}], [obj], store=store)
            out[rule].append(result)
    return out


def test_near_the_base_the_map_rule_grasps_where_the_linear_rules_15_n_reaches_past(near_base_runs) -> None:
    """A rate over three positions (each grasp is one contact history), not one trajectory."""
    by_map, by_line = near_base_runs["map"], near_base_runs["linear"]
    for result in by_map:
        m = result.records("octopus_grasp")[0].measured
        assert m["f1_rule"].startswith("map") and m["f1_n"] == 5.0
    assert sum(r.outcome == "success" for r in by_map) >= 2, [r.reason for r in by_map]
    assert sum(r.outcome == "success" for r in by_line) <= 1, [r.reason for r in by_line]
    for result in by_line:
        assert result.records("octopus_grasp")[0].measured["f1_rule"] == "linear (step)"
