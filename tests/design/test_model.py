"""The design model: solving specs, the units' geometry, presets and typed errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spirob_fleet.design import PRESETS, DesignSpec, SpiralDesign, preset
from spirob_fleet.errors import DesignError


def test_taper_tip_length_spec_is_met() -> None:
    d = SpiralDesign.from_spec(taper_deg=15.0, tip_width_m=5.5e-3, length_m=0.25)
    # a whole number of units forces θ0 = nΔθ; the rest is met within the solver's 3 % agreement
    assert math.degrees(d.phi_rad) == pytest.approx(15.0, rel=0.03)
    assert d.tip_width_m == pytest.approx(5.5e-3, rel=0.03)
    assert d.length_m == pytest.approx(0.25, rel=0.03)
    assert d.n_units == round(d.theta0_rad / d.dtheta_rad)


def test_exact_spec_is_met_exactly() -> None:
    d = SpiralDesign.from_spec(b=0.22, a_m=0.002, n_units=20)
    assert (d.b, d.a_m, d.n_units) == (pytest.approx(0.22, rel=1e-9), pytest.approx(0.002, rel=1e-9), 20)
    assert d.gamma == pytest.approx(math.exp(2 * math.pi * 0.22))


def test_drone_arm_preset_has_42_units_as_the_paper() -> None:
    d = preset("drone_arm")
    assert abs(d.n_units - 42) <= 2
    assert d.n_cables == 3 and d.layer_fraction == 0.10
    assert d.tip_width_m == pytest.approx(5e-3, rel=0.03)
    assert d.base_width_m == pytest.approx(0.120, rel=0.03)


def test_every_preset_builds_with_its_paper_figures() -> None:
    fig3 = preset("fig3_planar")
    assert fig3.n_units == 24 and fig3.length_m == pytest.approx(0.45, rel=1e-6)
    micro = preset("micro_gripper")
    assert micro.n_units == 29 and micro.tip_width_m == pytest.approx(0.14e-3, rel=1e-6)
    assert 0.008 < micro.length_m < 0.012  # "about 1 cm"
    for phi in (5, 10, 15):
        d = preset(f"fig2d_taper{phi}")
        assert math.degrees(d.phi_rad) == pytest.approx(phi, rel=0.03)
    array = preset("array_arm")
    assert array.base_width_m == pytest.approx(0.030, rel=0.03)
    assert set(PRESETS) >= {"fig3_planar", "drone_arm", "array_arm", "micro_gripper"}


def test_mass_calibration_matches_the_paper_15deg_robot() -> None:
    # Figure 2G: the 15° robot (L = 25 cm, δ(0) = 5.5 mm) weighs 38.4 g. fill_fraction is calibrated on it.
    assert preset("fig2d_taper15").mass_kg == pytest.approx(0.0384, rel=0.05)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_adjacent_units_are_in_ratio_beta(name: str) -> None:
    d = preset(name)
    for u, v in zip(d.units, d.units[1:], strict=False):
        assert v.width_m / u.width_m == pytest.approx(d.beta, rel=1e-9)
        assert v.length_m / u.length_m == pytest.approx(d.beta, rel=1e-9)
        assert v.volume_m3 / u.volume_m3 == pytest.approx(d.beta**3, rel=1e-6)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_largest_bend_before_units_touch_is_dtheta(name: str) -> None:
    d = preset(name)
    for u in d.units:
        assert u.max_bend_rad == pytest.approx(d.dtheta_rad, abs=1e-9)


def test_bending_every_joint_by_its_max_packs_the_body_into_the_central_spiral() -> None:
    d = preset("fig3_planar")
    # fold the straight chain: each unit turned by the previous joints' bends
    joints = [np.zeros(2)]
    heading = 0.0
    for u in d.units:
        joints.append(joints[-1] + u.length_m * np.array([math.cos(heading), math.sin(heading)]))
        heading += u.max_bend_rad
    joints = np.array(joints)
    # the same points on the central spiral, ρc = a1 e^{bθ} at θ = iΔθ
    theta = np.arange(d.n_units + 1) * d.dtheta_rad
    spiral = np.column_stack([np.cos(theta), np.sin(theta)]) * (d.a1_m * np.exp(d.b * theta))[:, None]
    # compare up to a rigid motion: pairwise distances must agree
    folded = np.linalg.norm(joints[:, None] - joints[None], axis=2)
    target = np.linalg.norm(spiral[:, None] - spiral[None], axis=2)
    assert np.max(np.abs(folded - target)) < 1e-9 * d.length_m


def test_radius_of_curvature_along_the_packed_body_is_b_times_s() -> None:
    d = preset("fig3_planar")
    s0 = d.virtual_tip_length_m
    for u in d.units[:-1]:
        # the discrete packed body turns by Δθ per unit: radius ≈ unit length / Δθ (chord vs arc: < 2 %)
        s_mid = s0 + u.x_start_m + u.length_m / 2
        assert u.length_m / u.max_bend_rad == pytest.approx(d.radius_of_curvature_m(s_mid), rel=0.02)


def test_holes_lie_inside_their_units() -> None:
    for name in ("fig3_planar", "drone_arm"):
        d = preset(name)
        for u in d.units:
            assert u.hole_positions_m.shape == (d.n_cables, 3)
            radial = np.hypot(u.hole_positions_m[:, 1], u.hole_positions_m[:, 2])
            assert np.all(radial < u.half_outline_m[1:3, 1].min())
            assert np.all(radial > u.joint_thickness_m / 2)


@pytest.mark.parametrize(
    ("values", "named"),
    [
        ({"b": 0.0, "tip_width_m": 0.005, "n_units": 20}, "b=0"),
        ({"b": -0.2, "tip_width_m": 0.005, "n_units": 20}, "b=-0.2"),
        ({"tip_width_m": 0.05, "base_width_m": 0.01, "length_m": 0.3}, "tip_width_m=0.05"),
        ({"b": 0.2, "tip_width_m": 0.005, "n_units": 20, "dtheta_deg": 0.0}, "dtheta_deg=0"),
        ({"b": 0.2, "tip_width_m": 0.005, "n_units": 20, "dtheta_deg": 95.0}, "dtheta_deg=95"),
        ({"b": 0.22, "taper_deg": 10.0, "tip_width_m": 0.005, "n_units": 20}, "taper_deg"),
        ({"b": 0.2, "tip_width_m": 0.005}, "under-determined"),
        ({"b": 0.2, "taper_deg": 12.4, "tip_width_m": 0.005}, "under-determined"),
        ({"length_m": 0.01, "n_units": 29, "tip_width_m": 0.14e-3}, "ambiguous"),
        ({"length_m": -1.0, "n_units": 29, "tip_width_m": 0.14e-3}, "length_m=-1"),
    ],
)
def test_impossible_or_inconsistent_inputs_raise_a_design_error_naming_them(values, named) -> None:
    with pytest.raises(DesignError, match=named):
        SpiralDesign.from_spec(DesignSpec(**values))


def test_the_ambiguous_spec_is_resolved_by_branch() -> None:
    steep = SpiralDesign.from_spec(length_m=0.01, n_units=29, tip_width_m=0.14e-3, branch="steep")
    flat = SpiralDesign.from_spec(length_m=0.01, n_units=29, tip_width_m=0.14e-3, branch="flat")
    assert steep.b > 2 * flat.b
    for d in (steep, flat):
        assert d.length_m == pytest.approx(0.01, rel=1e-6)


def test_unknown_preset_names_the_known_ones() -> None:
    with pytest.raises(DesignError, match="fig3_planar"):
        preset("octopus")
