"""benchmarks/array_pick.py's trials: the grasp height each object gets for a number of arms."""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest

from tests.benchmark_script import load_benchmark


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    return load_benchmark("array_pick")


@pytest.mark.parametrize("arms", [3, 4, 5, 6, 7, 8])
def test_the_bottle_goes_into_the_circle_only_where_it_fits_inside_it(bench: ModuleType, arms: int) -> None:
    bottle = bench.OBJECTS["bottle"]
    [place, pick, _] = bench.trial_steps("bottle", 0, np.random.default_rng(0), arms)
    fits = bottle["diameter_m"] / 2 < bench.circle_radius_m(arms) - bench.ARM_BASE_M / 2
    expected = bottle["grasp_height_m"] if fits else bottle["wider_than_circle_grasp_height_m"]
    assert pick["grasp_height_m"] == expected
    assert fits == (arms >= 6)  # the 20 mm bottle fits the 6-arm circle's 25 mm inside, not 5 arms' 18 mm
    assert "wider_than_circle_grasp_height_m" not in place["add"][0]  # a benchmark field, not the scene's


@pytest.mark.parametrize("name", ["tree16", "tennis_ball", "pot", "box"])
def test_objects_without_a_wide_height_keep_theirs_for_any_arms(bench: ModuleType, name: str) -> None:
    heights = {bench.trial_steps(name, 0, np.random.default_rng(0), arms)[1]["grasp_height_m"]
               for arms in range(3, 9)}
    assert heights == {bench.OBJECTS[name]["grasp_height_m"]}


def test_a_set_override_wins_over_the_objects_own_fields(bench: ModuleType) -> None:
    pick = bench.trial_steps("tree8", 0, np.random.default_rng(0), 6,
                             {"grasp_height_m": 0.3, "curl_tension_n": 50.0})[1]
    assert (pick["grasp_height_m"], pick["curl_tension_n"]) == (0.3, 50.0)


@pytest.mark.parametrize("arms", [3, 6, 8])
def test_no_object_reaches_above_the_flange_at_its_grasp_height(bench: ModuleType, arms: int) -> None:
    """The sim's flange does not collide: an object whose top stood above it would sit among the arms'
    roots (the trees did, over their trunk's top, and were clamped there when the arms opened)."""
    from spirob_fleet.sim.objects import parse_object, top_m

    for name in bench.OBJECTS:
        [place, pick, _] = bench.trial_steps(name, 0, np.random.default_rng(0), arms)
        obj = {k: v for k, v in place["add"][0].items() if k != "quat_wxyz"}  # upright: top_m's frame
        assert pick["grasp_height_m"] >= top_m(parse_object(obj)) + 0.005, name
