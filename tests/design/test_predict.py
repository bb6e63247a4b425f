"""Predictions of the design model: Figure 2's trends, the envelope's spiral, and bad input refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spirob_fleet.commands.design_predict import stiffness_nm_rad
from spirob_fleet.design import SpiralDesign, preset
from spirob_fleet.design.chain import forward_points_m, joint_chain
from spirob_fleet.design.grasp import best_hold, grasp_range, wraps
from spirob_fleet.design.predict import predict_chain
from spirob_fleet.design.reach import envelope_m, tip_points_m
from spirob_fleet.errors import DesignError
from spirob_fleet.sim.spiral_fit import fit_log_spiral

CELLS = 50  # coarse grid: the trends, not the last cm², are under test
TAPERS = ("fig2d_taper5", "fig2d_taper10", "fig2d_taper15")


def _chain(name: str, variant: str = "spirob"):
    design = preset(name)
    return joint_chain(design, stiffness_nm_rad(design), variant)


@pytest.fixture(scope="module")
def taper_predictions():
    return {name: predict_chain(_chain(name), cells_per_length=CELLS)[0] for name in TAPERS}


def test_workspace_shrinks_and_grasp_improves_with_taper(taper_predictions) -> None:
    p5, p10, p15 = (taper_predictions[n] for n in TAPERS)
    assert p5.tip_workspace_area_m2 > p10.tip_workspace_area_m2 > p15.tip_workspace_area_m2
    assert p5.objects[0].area_m2 > p10.objects[0].area_m2 > p15.objects[0].area_m2
    assert p5.smallest_diameter_m > p10.smallest_diameter_m > p15.smallest_diameter_m
    assert p5.max_load_kg < p10.max_load_kg < p15.max_load_kg
    # for a fixed diameter the steeper taper holds more (Figure 2F)
    d = 0.05
    loads = [best_hold(_chain(n), d, 100.0).load_kg for n in TAPERS]
    assert loads[0] < loads[1] < loads[2]


def test_load_falls_with_size_and_grows_with_tension(taper_predictions) -> None:
    curve = taper_predictions["fig2d_taper15"].load_curve
    assert curve[0].load_kg > curve[-1].load_kg
    chain = _chain("fig2d_taper15")
    low, high = (best_hold(chain, 0.03, t).load_n for t in (50.0, 100.0))
    # the cable's moment is linear in tension; the layer's, a fixed cost, makes doubling it more than double
    assert 2.0 < high / low < 3.0


def test_envelope_is_a_log_spiral_and_bounds_the_reachable_set() -> None:
    chain = _chain("fig2d_taper10")
    env = envelope_m(chain)
    fit = fit_log_spiral(env)
    assert fit.rms_log_residual < 0.15 and fit.turns > 1.0
    circle = np.hypot(*(env - env.mean(axis=0)).T)
    assert np.std(np.log(circle)) > 2 * fit.rms_log_residual  # a spiral, far better than a circle
    cell = chain.length_m / CELLS
    tips = tip_points_m(chain, cell)
    assert np.hypot(tips[:, 0], tips[:, 1]).max() <= np.hypot(env[:, 0], env[:, 1]).max() + 2 * cell


def test_every_random_configuration_lands_in_the_reachable_set() -> None:
    chain = _chain("fig2d_taper15")
    cell = chain.length_m / CELLS
    tips = tip_points_m(chain, cell)
    rng = np.random.default_rng(20)
    limits = chain.bend_limit_rad
    for _ in range(200):
        q = rng.uniform(-limits, limits)
        tip = forward_points_m(chain, q)[-1]
        assert np.hypot(*(tips - tip).T).min() < 1.5 * cell


def test_figure_2b_order_of_smallest_objects() -> None:
    smallest = [grasp_range(_chain("fig2d_taper10", v)).smallest_m for v in ("spirob", "sr_l", "cc_t")]
    assert smallest[0] < smallest[1] < smallest[2]


def test_largest_object_is_bounded_by_the_length() -> None:
    chain = _chain("fig2d_taper15")
    largest = grasp_range(chain).largest_m
    assert largest < 2 * chain.length_m / math.pi
    assert not wraps(chain, 1.1 * largest)
    assert wraps(chain, 0.9 * largest)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda c: best_hold(c, 0.02, -5.0), "tension"),
        (lambda c: best_hold(c, 0.02, math.nan), "tension"),
        (lambda c: wraps(c, -0.01), "diameter"),
        (lambda c: predict_chain(c, tension_n=0.0), "tension"),
        (lambda c: predict_chain(c, diameters_m=[0.0]), "diameter"),
        (lambda c: predict_chain(c, cells_per_length=3), "coarse"),
    ],
)
def test_impossible_input_is_a_design_error(call, match) -> None:
    with pytest.raises(DesignError, match=match):
        call(_chain("fig2d_taper15"))


def test_bad_chain_input_is_a_design_error() -> None:
    design = preset("fig2d_taper10")
    with pytest.raises(DesignError, match="variant"):
        joint_chain(design, stiffness_nm_rad(design), "spring")  # type: ignore[arg-type]
    with pytest.raises(DesignError, match="stiffness"):
        joint_chain(design, [1.0, 2.0])
    fine = SpiralDesign.from_spec(taper_deg=10, tip_width_m=5.5e-3, n_units=60, dtheta_deg=8.0)
    with pytest.raises(DesignError, match="10°"):
        joint_chain(fine, [0.1] * 59, "sr_l")


def test_the_fast_graspable_check_agrees_with_the_wrap_list() -> None:
    from spirob_fleet.design.grasp import _graspable

    for variant in ("spirob", "cc_t"):
        chain = _chain("fig2d_taper15", variant)
        for d in np.geomspace(0.003, 0.2, 60):
            assert _graspable(chain, float(d)) == bool(wraps(chain, float(d)))


def test_inverse_design_meets_its_target_and_refuses_an_impossible_one() -> None:
    from spirob_fleet.design.inverse import SearchGrid, Target, search

    grid = SearchGrid(tapers_deg=(5.0, 15.0), tip_widths_m=(5.5e-3,), dthetas_deg=(30.0,),
                      layer_fractions=(0.05,), checks=4)
    target = Target(length_m=0.25, smallest_m=0.015, largest_m=0.08, load_kg=1.0)
    found = search(target, stiffness_nm_rad, grid)
    assert found and all(c.smallest_m <= 0.015 and c.largest_m >= 0.08 for c in found)
    assert all(kg >= 1.0 for c in found for _, kg in c.loads_kg)
    # each result is a real design: its own prediction agrees with what the search reported
    best = found[0]
    design = SpiralDesign.from_spec(best.spec)
    chain = joint_chain(design, stiffness_nm_rad(design))
    assert best_hold(chain, 0.08, 100.0).load_kg == pytest.approx(best.loads_kg[-1][1], rel=1e-6)
    with pytest.raises(DesignError, match="largest object"):
        search(target.model_copy(update={"largest_m": 0.5}), stiffness_nm_rad, grid)
    with pytest.raises(DesignError, match="best holds"):
        search(target.model_copy(update={"load_kg": 50.0}), stiffness_nm_rad, grid)
    with pytest.raises(DesignError, match="empty"):
        search(target.model_copy(update={"largest_m": 0.01}), stiffness_nm_rad, grid)
