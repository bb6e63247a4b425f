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


def test_after_a_miss_the_next_f1_is_the_next_best_the_map_says_grasped_here() -> None:
    """The choices: the best vote first, then every other F1⁰ with a positive vote (one that grasped
    around here more than it missed), best first; an F1⁰ that only missed here is never tried."""
    x, y = 0.20, 0.10
    p, a = math.hypot(x, y), math.atan2(y, x)
    rule = MapRule((MapPoint(0.05, x, y, (20.0, 25.0), (15.0, 20.0, 25.0)),
                    MapPoint(0.05, x + 0.01, y, (25.0, 10.0), (10.0, 15.0, 20.0, 25.0))), "t")
    assert rule.choices_f1_n(p, a, 0.05) == (25.0, 10.0, 20.0)  # votes 25 N 1.85, 10 N 0.85, 20 N 0.15
    assert rule.f1_n(p, a, 0.05) == 25.0
    only_missed = MapRule((MapPoint(0.05, x, y, (), (5.0, 15.0)),), "t")
    assert only_missed.choices_f1_n(p, a, 0.05) == (15.0,)  # a best is still given (the step decides)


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


def test_on_the_committed_map_the_rule_rises_towards_the_base_and_falls_at_the_far_edge() -> None:
    """The reason for the map rule on the committed 5–30 N map: 15 N in the middle, 30 N near the base
    and high up (points a 5–15 N sweep never grasped), less at the far edge, where at 15 N the object
    slips out of the wrap: 5 N for 25 mm, 10 N for 50 and 100 mm: the paper's intuition, a larger F1⁰
    the nearer and the higher the object."""
    area = json.loads(AREA.read_text())
    rule = MapRule.from_area_points(area["points"], "committed map")
    near, middle = rule.f1_n(0.16, math.radians(30), 0.05), rule.f1_n(0.29, math.radians(15), 0.05)
    high = rule.f1_n(0.20, math.radians(45), 0.05)
    far_small = rule.f1_n(0.405, math.radians(6), 0.025)
    far_middle = rule.f1_n(0.3925, math.radians(9.16), 0.05)
    far_large = rule.f1_n(0.3558, math.radians(18.43), 0.1)
    assert (near, middle, high) == (30.0, 15.0, 30.0)
    assert (far_small, far_middle, far_large) == (5.0, 10.0, 10.0)
    assert rule.choices_f1_n(0.20, math.radians(45), 0.05)[1:] == (25.0, 20.0)  # the runners-up
