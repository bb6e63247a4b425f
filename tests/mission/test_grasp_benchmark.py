"""benchmarks/grasp_success.py's draws and refusals: trials over the mapped area, nothing picked by hand."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench() -> tuple[Any, Any, Any, dict[str, Any]]:
    """grasp_success.py, graspable_area.py, grasp_random.py (benchmarks/ is no package) and the map."""
    spec = importlib.util.spec_from_file_location("grasp_success", ROOT / "benchmarks" / "grasp_success.py")
    gs = importlib.util.module_from_spec(spec)
    sys.modules["grasp_success"] = gs  # as its own loader does: main() hands itself to its siblings
    spec.loader.exec_module(gs)
    ga, gr = gs._sibling("graspable_area"), gs._sibling("grasp_random")
    return gs, ga, gr, ga.load_map(ga.RESULT)


def test_random_trials_are_drawn_from_the_seed_over_the_mapped_area(bench) -> None:
    gs, ga, gr, area = bench
    draw = gr.draw_trials(gs, ga, area, 40, seed=7, fixed=True)
    again = gr.draw_trials(gs, ga, area, 40, seed=7, fixed=True)
    other = gr.draw_trials(gs, ga, area, 40, seed=8, fixed=True)
    assert draw == again and draw["jobs"] != other["jobs"]
    shapes = set()
    with gs.ArmAtRest() as rest:
        for job in draw["jobs"]:
            shape, size = job["name"].split(":")
            shapes.add(shape)
            size_m = float(size)
            assert 0.02 <= size_m <= 0.11
            x, y = job["p_m"] * math.cos(job["alpha_rad"]), job["p_m"] * math.sin(job["alpha_rad"])
            assert ga.in_area(area, size_m, x, y)
            assert not rest.overlaps(job["object"], x, y)
            gx, gy = job["given_xy_m"]
            assert abs(gx - x) <= 0.01 + 1e-4 and abs(gy - y) <= 0.01 + 1e-4
    assert shapes == {"cylinder", "sphere", "box", "egg"}


def test_an_intermediate_size_is_graspable_only_where_both_mapped_sizes_around_it_are(bench) -> None:
    _, ga, _, area = bench
    mid = set(ga.area_points(area, 0.07))
    assert mid == set(ga.area_points(area, 0.05)) & set(ga.area_points(area, 0.1))
    assert set(ga.area_points(area, 0.02)) == set(ga.area_points(area, 0.025))  # below the map: the smallest


def test_positions_outside_the_area_are_refused_before_the_run(bench) -> None:
    gs, ga, gr, area = bench
    objects = [("cylinder:0.05", gs.object_spec("cylinder:0.05", True))]
    bad = gr.refuse_outside(gs, ga, area, objects, [(0.25, 0.0), (0.30, math.radians(18)), (0.2, 1.2)])
    assert len(bad) == 2
    assert "overlaps the arm at rest" in bad[0] and "outside the mapped graspable area" in bad[1]
    with pytest.raises(SystemExit, match="refused before the run"):
        gs.main(["--objects", "cylinder:0.05", "--positions", "0.25,0", "--out", "/dev/null"])
